//! Levels 1 and 2 of a multilevel fit: coarse simulations on a grid of d_sigma, the
//! surrogate's minimum confirmed by simulations, and the vertex profile at the optimum.

use super::coords::{d_sigma_range, to_pa};
use super::surrogate::{minimise, rms_diff, Surrogate};
use super::{Level, LevelPoint, MultilevelSpec, Shape, Step, CHI2_1_95};
use crate::calibrate::objective::Objective;
use crate::calibrate::FitError;
use crate::sph::Real;

/// One level's objective with the vertex and strain limit that map d_sigma to (a, b).
pub(super) struct Lvl<'o, 'a> {
    pub(super) obj: &'o Objective<'a>,
    pub(super) gamma_f: Real,
}

impl Lvl<'_, '_> {
    pub(super) fn points(&self, dv: &[(Real, Real)]) -> Result<Vec<LevelPoint>, FitError> {
        let pa: Vec<[Real; 2]> = dv.iter().map(|&(d, v)| to_pa(d, v, self.gamma_f)).collect();
        let evals = self.obj.simulate_batch(&pa)?;
        Ok(dv
            .iter()
            .zip(evals)
            .map(|(&(d, v), e)| LevelPoint {
                d_sigma_pa: d,
                vertex: v,
                cost_kg: self.obj.cost_of(&e),
                masses: e.outcome.as_ref().map(|o| {
                    let r = self.obj.residuals(o);
                    r.iter()
                        .zip(&self.obj.data.mass.value)
                        .map(|(r, m)| r + m)
                        .collect()
                }),
            })
            .collect())
    }
}

/// The coarse stage at vertex v: grid, surrogate minimum, confirmations.
fn coarse_stage(
    lvl: &Lvl<'_, '_>,
    spec: &MultilevelSpec,
    v: Real,
    range: (Real, Real),
    points: &mut Vec<LevelPoint>,
    report: &mut dyn FnMut(&[LevelPoint]),
) -> Result<(Real, Surrogate), FitError> {
    let data = &lvl.obj.data.mass.value;
    let n = spec.grid_points.max(3);
    let grid: Vec<(Real, Real)> = (0..n)
        .map(|k| {
            (
                range.0 + (range.1 - range.0) * k as Real / (n - 1) as Real,
                v,
            )
        })
        .collect();
    points.extend(lvl.points(&grid)?);
    report(points);
    let mut last = Real::NAN;
    for _ in 0..4 {
        let here: Vec<LevelPoint> = points.iter().filter(|p| p.vertex == v).cloned().collect();
        let s = Surrogate::new(&here);
        if s.d.len() < 2 {
            return Err(FitError::Optimiser(format!(
                "the coarse level: {} of {} simulations diverged",
                here.len() - s.d.len(),
                here.len()
            )));
        }
        let (lo, hi) = s.range();
        let d = minimise(&|d| rms_diff(&s.at(d), data), lo, hi)?;
        let tol = spec.tolerance_pa.max(1e-3 * (hi - lo));
        if (d - last).abs() <= tol || here.iter().any(|p| (p.d_sigma_pa - d).abs() <= 0.5 * tol) {
            return Ok((d, s));
        }
        points.extend(lvl.points(&[(d, v)])?);
        report(points);
        last = d;
    }
    let here: Vec<LevelPoint> = points.iter().filter(|p| p.vertex == v).cloned().collect();
    let s = Surrogate::new(&here);
    Ok((last, s))
}

/// Reports the best point of `pts` as a step of `level` (`simulations` so far).
pub(super) fn report_best(
    pts: &[LevelPoint],
    level: &str,
    simulations: u64,
    gamma_f: Real,
    progress: &mut dyn FnMut(&Step<'_>),
) {
    if let Some(p) = pts.iter().min_by(|a, b| a.cost_kg.total_cmp(&b.cost_kg)) {
        progress(&Step {
            level,
            simulations,
            best_d_sigma_pa: p.d_sigma_pa,
            best_cost_kg: p.cost_kg,
            best_pa: to_pa(p.d_sigma_pa, p.vertex, gamma_f),
        });
    }
}

/// What the coarse level leaves for the fine one.
pub(super) struct CoarseAnswer {
    /// The vertex of the answer and the level's d_sigma, Pa.
    pub(super) v: Real,
    pub(super) d_c: Real,
    pub(super) surrogate: Surrogate,
    pub(super) shape: Shape,
    pub(super) level: Level,
}

/// Levels 1 and 2: coarse d_sigma at the start vertex, the shape profile at its optimum and,
/// when the vertex is adopted, d_sigma again at the new one.
pub(super) fn coarse_level(
    cl: &Lvl<'_, '_>,
    spec: &MultilevelSpec,
    name: &str,
    progress: &mut dyn FnMut(&Step<'_>),
) -> Result<CoarseAnswer, FitError> {
    let (coarse, gamma_f) = (cl.obj, cl.gamma_f);
    let bounds = cl.obj.bounds;
    let misses0 = coarse.cache.misses();
    let mut best_seen = |pts: &[LevelPoint]| {
        report_best(
            pts,
            name,
            coarse.cache.misses() - misses0,
            gamma_f,
            progress,
        )
    };
    let mut v = spec.vertex;
    let range = d_sigma_range(&bounds, v, gamma_f).ok_or_else(|| {
        FitError::BadJob(format!(
            "no d_sigma > 0 at vertex {v} lies inside the bounds a={}:{},b={}:{}",
            bounds.a_pa.0, bounds.a_pa.1, bounds.b_pa.0, bounds.b_pa.1
        ))
    })?;
    let mut cpoints: Vec<LevelPoint> = Vec::new();
    let (mut d_c, mut surrogate) = coarse_stage(cl, spec, v, range, &mut cpoints, &mut best_seen)?;
    let shape = shape_stage(cl, spec, v, d_c, &mut cpoints, &mut best_seen)?;
    if shape.fitted {
        v = shape.vertex;
        let range = d_sigma_range(&bounds, v, gamma_f).ok_or_else(|| {
            FitError::Optimiser(format!("vertex {v}: no d_sigma range in the bounds"))
        })?;
        (d_c, surrogate) = coarse_stage(cl, spec, v, range, &mut cpoints, &mut best_seen)?;
    }
    let coarse_best = cpoints
        .iter()
        .filter(|p| p.vertex == v)
        .min_by(|a, b| a.cost_kg.total_cmp(&b.cost_kg))
        .cloned()
        .expect("the coarse level has points");
    let level = Level {
        name: name.to_string(),
        dx_m: coarse.base.dx_m,
        simulations_run: coarse.cache.misses() - misses0,
        points: cpoints,
        d_sigma_pa: d_c,
        cost_kg: coarse_best.cost_kg,
    };
    Ok(CoarseAnswer {
        v,
        d_c,
        surrogate,
        shape,
        level,
    })
}

/// Level 2: the curve at a profile of vertices at the coarse optimum `d_c` (vertex `v`), and
/// whether some vertex lowers the sum of squares by more than the chi-square threshold; the
/// shape's vertex is the adopted one when [`MultilevelSpec::fit_vertex`] adopts it.
fn shape_stage(
    cl: &Lvl<'_, '_>,
    spec: &MultilevelSpec,
    v: Real,
    d_c: Real,
    cpoints: &mut Vec<LevelPoint>,
    report: &mut dyn FnMut(&[LevelPoint]),
) -> Result<Shape, FitError> {
    let (gamma_f, bounds) = (cl.gamma_f, cl.obj.bounds);
    let n_data = cl.obj.data.mass.value.len();
    let c_at = |pts: &[LevelPoint], d: Real, v: Real| {
        pts.iter()
            .filter(|p| p.vertex == v)
            .min_by(|a, b| {
                (a.d_sigma_pa - d)
                    .abs()
                    .total_cmp(&(b.d_sigma_pa - d).abs())
            })
            .cloned()
    };
    let base_pt = match c_at(cpoints, d_c, v) {
        Some(p) if (p.d_sigma_pa - d_c).abs() <= spec.tolerance_pa.max(1e-3 * d_c) => p,
        _ => {
            let p = cl.points(&[(d_c, v)])?.remove(0);
            cpoints.push(p.clone());
            p
        }
    };
    let profile_v: Vec<(Real, Real)> = spec
        .vertex_profile
        .iter()
        .copied()
        .filter(|&pv| {
            pv > 0.5 && pv != v && {
                let p = to_pa(d_c, pv, gamma_f);
                bounds.contains(p)
            }
        })
        .map(|pv| (d_c, pv))
        .collect();
    let prof = cl.points(&profile_v)?;
    cpoints.extend(prof.iter().cloned());
    report(cpoints);
    let ssr = |c: Real| n_data as Real * c * c;
    let s2_c = ssr(base_pt.cost_kg) / (n_data.max(2) - 1) as Real;
    let threshold = CHI2_1_95 * s2_c;
    let mut profile: Vec<(Real, Real)> = prof.iter().map(|p| (p.vertex, p.cost_kg)).collect();
    profile.push((v, base_pt.cost_kg));
    profile.sort_by(|a, b| a.0.total_cmp(&b.0));
    let curve_change = prof
        .iter()
        .filter_map(|p| Some(rms_diff(p.masses.as_ref()?, base_pt.masses.as_ref()?)))
        .fold(0.0, Real::max);
    let best_prof = prof
        .iter()
        .filter(|p| p.masses.is_some())
        .min_by(|a, b| a.cost_kg.total_cmp(&b.cost_kg));
    let prefers = match best_prof {
        Some(p) => ssr(base_pt.cost_kg) - ssr(p.cost_kg) > threshold,
        None => false,
    };
    let shape_fitted = prefers && spec.fit_vertex;
    let verdict = if profile_v.is_empty() {
        format!("vertex held at {v} (no profile)")
    } else if prefers {
        let p = best_prof.expect("a preferred shape has a best point");
        format!(
            "the vertex profile prefers {} (sum of squares {:.4} kg^2 below vertex {v}'s, more \
             than the white-residual 95 % threshold {:.4} kg^2, which the simulations' jitter \
             can pass); {}",
            p.vertex,
            ssr(base_pt.cost_kg) - ssr(p.cost_kg),
            threshold,
            if spec.fit_vertex {
                format!("fitted at {}", p.vertex)
            } else {
                format!("held at {v} (--fit-vertex to adopt it)")
            }
        )
    } else {
        format!(
            "the shape is not determined by the data: over vertices {:?} the curve changes by at \
             most {curve_change:.4} kg RMS and no vertex lowers the sum of squares by more than \
             {threshold:.4} kg^2 (95 %); held at {v}",
            profile.iter().map(|p| p.0).collect::<Vec<_>>()
        )
    };
    Ok(Shape {
        vertex: if shape_fitted {
            best_prof.expect("checked").vertex
        } else {
            v
        },
        fitted: shape_fitted,
        profile,
        curve_change_kg: curve_change,
        threshold_kg2: threshold,
        verdict,
    })
}
