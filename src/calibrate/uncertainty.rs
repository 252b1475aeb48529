//! How well the data determine (a, b) at the optimum: a local model of the residuals fitted by
//! least squares over a stencil of simulations round the optimum (its slopes are the Jacobian),
//! the Gauss-Newton covariance s^2 (J^T J)^-1, standard errors, their correlation, and cost
//! slices along each parameter; then, where the local model finds a combination determined,
//! a trace of the cost's valley along the other direction, which fixes the direction of the
//! identifiable combination and decides whether a and b are determined separately.
//!
//! Why not just a central difference at the optimum: an SPH V-funnel run is a deterministic
//! but chaotic function of (a, b). A change of a or b moves individual particles through the
//! outlet earlier or later, so the simulated curve carries a jitter of up to a particle or so
//! at each sample on top of its smooth dependence on (a, b); the curve is also piecewise
//! constant, since it counts whole particles. Measured at dx = 20 mm (series 2 mix, 1.5 s,
//! data generated at a = 1500, b = 900 Pa; `cargo run --release --example landscape`): along
//! the best-determined direction the cost jumps from 0 to 0.75-1.35 particle masses RMS one
//! 20 Pa step away and then grows about linearly (3.5-3.9 particle masses 400 Pa away); along
//! the other direction one 40 Pa step gives 0 or 0.35, and 400 Pa 1.25-1.5. A two-point
//! difference takes that jitter for slope, and the residual at the optimum, the best of the
//! many jittered evaluations the optimiser tried, understates it: the stencil's lack of fit
//! to the local model measures it instead. Even so, the local model's weak direction is
//! jitter: its best-determined combination was 2-7 degrees off the valley, and it called a
//! and b separately identifiable (standard errors 94-164 Pa) where the data are matched
//! exactly 680 Pa along the valley. The valley trace, over 1,500 Pa, fixes both
//! (`cargo run --release --example recovery_coverage`: nine recoveries; the closing note of
//! issue 4 has the figures).
//!
//! Assumptions of calib (none of the SPH codes nor [Li2019] gives an uncertainty):
//! - stencil: the optimum and, for each parameter, offsets -2, -1, +1, +2 steps of 5 % of its
//!   bound width (clamped into the bounds);
//! - local model, for each data point separately: r = c + g_a x_a + g_b x_b + q_a x_a^2 + q_b
//!   x_b^2 (x in steps; the quadratic terms are dropped where clamping leaves too few distinct
//!   offsets); J = (g_a, g_b) / step;
//! - the simulation's jitter variance is the local model's residual sum of squares over all
//!   data points divided by n (points - terms);
//! - residual variance s^2 = the largest of SSR / (n - 2) at the optimum, the jitter variance,
//!   and the square of one particle's mass (the simulated curve moves in steps of one
//!   particle, so a misfit below that is not information);
//! - local verdict: if the best-determined combination has a standard error of a quarter of the
//!   (mean) bound width or more, nothing is identifiable (no valley is traced);
//! - valley trace: stations at the optimum and 25 % of the mean bound width either side along
//!   the local weak direction (shortened by factors of 0.8 until the scan across lies inside
//!   the bounds; near a corner of the bounds, where no station of at least 2 steps allows
//!   that, the farthest with at least 3 of its 5 points inside); across each, offsets of -2..2 steps (the optimum itself left out of its own
//!   station); a least-squares parabola of the sum of squared residuals across, minimised;
//!   the identifiable combination is the direction of the restraint stress at the strain limit,
//!   gamma_f b - gamma_f^2 a (Eq. 12 for a particle whose restraint strain has reached its cap:
//!   where most of the flow's restraint is saturated, the curve depends on a and b only
//!   through it), unless the chord through the outer stations' minima is measurably off it
//!   (its normal more than 1.96 standard errors away, the standard error from the two minima's
//!   positions across, by the delta method on their parabolas); then the chord's normal is;
//!   either way its standard error is s / |J w|;
//! - "separately identifiable" means: the smoothed minimum at both outer stations exceeds the
//!   optimum station's by more than chi^2_1(95 %) s^2 plus twice the combined standard error
//!   of the two (the parabolas' scatter, at their mean leverage), and then, with the standard
//!   error along the valley from the curvature of the parabola through the three stations,
//!   |correlation| < 0.95 and the standard errors of a, b and along the valley below a quarter
//!   of the bound width; otherwise only the combination is (the covariance, standard errors and
//!   correlation reported are then the local model's);
//! - the profiles are slices (the other parameter held at its optimum), not re-optimised.

use super::objective::{Bounds, Objective};
use super::FitError;
use crate::sph::Real;
use serde::{Deserialize, Serialize};

/// Finite-difference step, fraction of the bound width.
pub const STEP_FRACTION: Real = 0.05;
/// |correlation| at or above which a and b are not separately identifiable.
pub const MAX_CORRELATION: Real = 0.95;
/// A standard error below this fraction of the bound width counts as determined.
pub const MAX_SE_FRACTION: Real = 0.25;

/// Valley tracing: distance of the two valley stations from the optimum, fraction of the mean
/// bound width.
pub const VALLEY_REACH: Real = 0.25;
/// Valley tracing: offsets across the valley at each station, in steps of STEP_FRACTION of the
/// mean bound width.
const VALLEY_ACROSS: [Real; 5] = [-2.0, -1.0, 0.0, 1.0, 2.0];

/// The two-sided 95 % point of the standard normal.
const Z_95: Real = 1.96;
/// The 95 % point of chi-squared with one degree of freedom.
const CHI2_1_95: Real = 3.841;

/// What the data determine.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Identifiability {
    /// a and b separately.
    Both,
    /// Only the combination `combination` (a direction in (a, b)).
    Combination,
    /// Neither a nor any combination of them (the curve hardly depends on them).
    Neither,
}

/// A linear combination c = coef_a a + coef_b b (unit vector, coef_b >= 0).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Combination {
    pub coef_a: Real,
    pub coef_b: Real,
    /// Its value at the optimum, Pa.
    pub value_pa: Real,
    /// Its standard error, Pa.
    pub standard_error_pa: Real,
}

/// The cost along one parameter, the other held at its optimum.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Profile {
    pub parameter: String,
    pub values_pa: Vec<Real>,
    pub cost_kg: Vec<Real>,
}

/// The valley of the cost along the poorly determined direction of the local model, traced
/// where the local model finds a combination of a and b determined (see [`trace_valley`]).
/// The identifiable combination is taken normal to the chord through the stations' minima;
/// a and b count as separately identifiable only where the cost rises significantly at both
/// outer stations.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Valley {
    /// The stations' minima across the valley, Pa, in order along it.
    pub points_pa: Vec<[Real; 2]>,
    /// Their signed distance from the optimum along the local worst direction, Pa.
    pub along_pa: Vec<Real>,
    /// The smoothed minimum sum of squared residuals across the valley at each, kg^2.
    pub ssr_kg2: Vec<Real>,
    /// Its standard error from the parabola's scatter, kg^2 (None: no degree of freedom).
    pub ssr_se_kg2: Vec<Option<Real>>,
    /// The lowest cost simulated at each station, kg.
    pub lowest_cost_kg: Vec<Real>,
    /// Unit vector along the valley (the chord through the outer stations).
    pub direction: [Real; 2],
    /// The direction the local model alone gave (its best-determined combination).
    pub local_combination: [Real; 2],
    /// Angle between the local and the traced combination, degrees.
    pub local_error_deg: Real,
    /// Distance of the optimum station's minimum from the chord, Pa (the valley's bend).
    pub bend_pa: Option<Real>,
    /// Whether the cost rises significantly at both outer stations (a and b then separately
    /// determined, the standard error along the valley from its curvature).
    pub rises: bool,
    /// Standard error along the valley, Pa (only where it rises).
    pub standard_error_along_pa: Option<Real>,
    /// The direction of the restraint stress at the strain limit, gamma_f b - gamma_f^2 a
    /// (Eq. 12 for a particle whose restraint strain has reached its cap gamma_f), normalised.
    pub strain_limit_combination: [Real; 2],
    /// Angle from the chord's normal to it, degrees, and the standard error of the chord's
    /// angle (from the stations' minima), degrees (None: not measurable).
    pub strain_limit_angle_deg: Real,
    pub chord_angle_se_deg: Option<Real>,
    /// Whether the identifiable combination reported is the strain-limit one (the valley does
    /// not reject it at 95 %) rather than the chord's normal.
    pub uses_strain_limit: bool,
    /// Every point simulated across the valley, Pa, and its cost, kg.
    pub scan_pa: Vec<[Real; 2]>,
    pub scan_cost_kg: Vec<Real>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Uncertainty {
    /// d residual_i / d (a, b), kg/Pa, one row per data point.
    pub jacobian_kg_per_pa: Vec<[Real; 2]>,
    pub step_pa: [Real; 2],
    /// s, the residual standard deviation used, kg.
    pub residual_sd_kg: Real,
    /// What set s: "residuals at the optimum", "simulation jitter" or "one particle's mass".
    #[serde(default)]
    pub residual_sd_from: String,
    /// The simulation's jitter about the local model, kg (None: no degrees of freedom left).
    #[serde(default)]
    pub jitter_sd_kg: Option<Real>,
    /// Gauss-Newton covariance of (a, b), Pa^2 (None: J^T J singular).
    pub covariance_pa2: Option<[[Real; 2]; 2]>,
    pub standard_error_a_pa: Option<Real>,
    pub standard_error_b_pa: Option<Real>,
    pub correlation: Option<Real>,
    /// Eigenvalues of J^T J, kg^2/Pa^2, largest first.
    pub eigenvalues: [Real; 2],
    /// The best-determined combination (leading eigenvector of J^T J).
    pub best_combination: Combination,
    /// The worst-determined one (the other eigenvector); its SE is None when J^T J is singular.
    pub worst_direction: [Real; 2],
    pub identifiable: Identifiability,
    /// The traced valley (only where just a combination is identifiable).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub valley: Option<Valley>,
    /// One sentence saying what the data determine.
    pub verdict: String,
    pub profiles: Vec<Profile>,
}

/// Points (physical a, b) needed for the Jacobian and profiles around `p`, in a fixed order:
/// for each parameter, offsets -2, -1, +1, +2 steps (clamped into the bounds).
fn stencil(p: [Real; 2], b: &Bounds) -> ([Real; 2], Vec<[Real; 2]>) {
    let width = [b.a_pa.1 - b.a_pa.0, b.b_pa.1 - b.b_pa.0];
    let lo = [b.a_pa.0, b.b_pa.0];
    let hi = [b.a_pa.1, b.b_pa.1];
    let step = [STEP_FRACTION * width[0], STEP_FRACTION * width[1]];
    let mut pts = Vec::new();
    for j in 0..2 {
        for k in [-2.0, -1.0, 1.0, 2.0] {
            let mut q = p;
            q[j] = (p[j] + k * step[j]).clamp(lo[j], hi[j]);
            pts.push(q);
        }
    }
    (step, pts)
}

/// The uncertainty of the optimum `p` (physical a, b) of `obj`.
pub fn analyse(obj: &Objective<'_>, p: [Real; 2]) -> Result<Uncertainty, FitError> {
    let (step, pts) = stencil(p, &obj.bounds);
    let mut all = vec![p];
    all.extend_from_slice(&pts);
    let evals = obj.simulate_batch(&all)?;
    let mut res = Vec::with_capacity(evals.len());
    for e in &evals {
        match &e.outcome {
            Some(o) => res.push(obj.residuals(o)),
            None => {
                return Err(FitError::Uncertainty(format!(
                    "the simulation at a = {} Pa, b = {} Pa diverged",
                    e.a_pa, e.b_pa
                )))
            }
        }
    }
    let costs: Vec<Real> = res.iter().map(|r| Objective::rms(r)).collect();
    let r0 = &res[0];
    let n = r0.len();
    // the local model, in steps
    let offsets: Vec<[Real; 2]> = all
        .iter()
        .map(|q| [(q[0] - p[0]) / step[0], (q[1] - p[1]) / step[1]])
        .collect();
    let local = local_model(&offsets, &res)?;
    let jac: Vec<[Real; 2]> = local
        .slope_per_step
        .iter()
        .map(|g| [g[0] / step[0], g[1] / step[1]])
        .collect();
    // J^T J, fixed-order sums
    let mut jtj = [[0.0; 2]; 2];
    for row in &jac {
        for (a, ra) in row.iter().enumerate() {
            for (b, rb) in row.iter().enumerate() {
                jtj[a][b] += ra * rb;
            }
        }
    }
    let ssr: Real = r0.iter().map(|x| x * x).sum();
    let particle_mass = evals[0]
        .outcome
        .as_ref()
        .map(|o| o.fill_mass_kg / o.fluid_particles.max(1) as Real)
        .unwrap_or(0.0);
    let dof = (n as Real - 2.0).max(1.0);
    let candidates = [
        (ssr / dof, "residuals at the optimum"),
        (local.jitter_var.unwrap_or(0.0), "simulation jitter"),
        (particle_mass * particle_mass, "one particle's mass"),
    ];
    let (s2, s2_from) =
        candidates.iter().copied().fold(
            (0.0, candidates[2].1),
            |acc, c| if c.0 > acc.0 { c } else { acc },
        );
    // eigen-decomposition of the symmetric 2x2 J^T J
    let (p_, q_, r_) = (jtj[0][0], jtj[0][1], jtj[1][1]);
    let mean = 0.5 * (p_ + r_);
    let disc = (0.25 * (p_ - r_).powi(2) + q_ * q_).sqrt();
    let (l1, l2) = (mean + disc, (mean - disc).max(0.0));
    let v1 = if q_.abs() > 1e-300 {
        normalise([l1 - r_, q_])
    } else if p_ >= r_ {
        [1.0, 0.0]
    } else {
        [0.0, 1.0]
    };
    let v1 = canonical(v1);
    let v2 = [-v1[1], v1[0]];
    let det = p_ * r_ - q_ * q_;
    let singular = !(det > 1e-12 * (p_ * r_).max(1e-300));
    let cov = (!singular).then(|| {
        [
            [s2 * r_ / det, -s2 * q_ / det],
            [-s2 * q_ / det, s2 * p_ / det],
        ]
    });
    let se_a = cov.map(|c| c[0][0].sqrt());
    let se_b = cov.map(|c| c[1][1].sqrt());
    let corr = cov.map(|c| c[0][1] / (c[0][0] * c[1][1]).sqrt());
    let se_c = if l1 > 0.0 {
        (s2 / l1).sqrt()
    } else {
        Real::INFINITY
    };
    let b = &obj.bounds;
    let width = [b.a_pa.1 - b.a_pa.0, b.b_pa.1 - b.b_pa.0];
    let both = matches!((se_a, se_b, corr), (Some(sa), Some(sb), Some(c))
        if c.abs() < MAX_CORRELATION
            && sa < MAX_SE_FRACTION * width[0]
            && sb < MAX_SE_FRACTION * width[1]);
    let identifiable = if both {
        Identifiability::Both
    } else if se_c < MAX_SE_FRACTION * 0.5 * (width[0] + width[1]) {
        Identifiability::Combination
    } else {
        Identifiability::Neither
    };
    // where a combination is determined, the valley decides its direction and whether the
    // other is determined too
    let mut identifiable = identifiable;
    let (mut se_a, mut se_b, mut corr, mut cov) = (se_a, se_b, corr, cov);
    let stations = match identifiable {
        Identifiability::Neither => None,
        _ => trace_valley(obj, p, v1)?,
    };
    let valley = stations.map(|st| {
        let (first, last) = (&st[0].0, &st[st.len() - 1].0);
        let direction = normalise([
            last.point[0] - first.point[0],
            last.point[1] - first.point[1],
        ]);
        let w = canonical([-direction[1], direction[0]]);
        let centre = st.iter().find(|(s, _)| s.along == 0.0).map(|(s, _)| s);
        let bend = centre.filter(|_| st.len() == 3).map(|c| {
            let d = [c.point[0] - first.point[0], c.point[1] - first.point[1]];
            (d[0] * direction[1] - d[1] * direction[0]).abs()
        });
        // significance of the rise at each outer station over the optimum's
        let rises = match centre {
            Some(c) if st.len() == 3 => {
                st.iter()
                    .filter(|(s, _)| s.along != 0.0)
                    .all(|(s, _)| match (s.ssr_se, c.ssr_se) {
                        (Some(e1), Some(e0)) => {
                            s.ssr - c.ssr > CHI2_1_95 * s2 + 2.0 * (e1 * e1 + e0 * e0).sqrt()
                        }
                        _ => false,
                    })
            }
            _ => false,
        };
        // curvature of the profile through the three stations: SSR = .. + k d^2
        let se_along = if rises {
            let pts: Vec<(Real, Real)> = st.iter().map(|(s, _)| (s.along, s.ssr)).collect();
            let scale = pts.iter().map(|x| x.0.abs()).fold(0.0, Real::max);
            Parabola::fit(&pts, scale)
                .filter(|f| f.c[2] > 0.0)
                .map(|f| (s2 / f.c[2]).sqrt())
        } else {
            None
        };
        let cosang = (w[0] * v1[0] + w[1] * v1[1]).abs().min(1.0);
        // the strain-limit combination, and whether the traced valley rejects it
        let gf = obj.base.mix.mix.restraint.strain_limit;
        let wf = normalise([-gf * gf, gf]);
        let angle = (w[0] * wf[1] - w[1] * wf[0]).clamp(-1.0, 1.0).asin();
        let outer: Vec<&Station> = st
            .iter()
            .map(|(s, _)| s)
            .filter(|s| s.along != 0.0)
            .collect();
        let chord_se = match outer.as_slice() {
            [s1, s2] => s1
                .across_se
                .zip(s2.across_se)
                .map(|(e1, e2)| (e1 * e1 + e2 * e2).sqrt() / (s2.along - s1.along).abs()),
            _ => None,
        };
        // the default; the valley overrules it only where its chord is measurably different
        let uses_strain_limit = chord_se.is_none_or(|e| angle.abs() <= Z_95 * e);
        let w = if uses_strain_limit { wf } else { w };
        let mut scan_pa = Vec::new();
        let mut scan_cost_kg = Vec::new();
        for (_, sc) in &st {
            for (x, c) in sc {
                scan_pa.push(*x);
                scan_cost_kg.push(*c);
            }
        }
        (
            w,
            Valley {
                points_pa: st.iter().map(|(s, _)| s.point).collect(),
                along_pa: st.iter().map(|(s, _)| s.along).collect(),
                ssr_kg2: st.iter().map(|(s, _)| s.ssr).collect(),
                ssr_se_kg2: st.iter().map(|(s, _)| s.ssr_se).collect(),
                lowest_cost_kg: st.iter().map(|(s, _)| s.lowest_cost).collect(),
                direction,
                local_combination: v1,
                local_error_deg: cosang.acos().to_degrees(),
                bend_pa: bend,
                strain_limit_combination: wf,
                strain_limit_angle_deg: angle.to_degrees(),
                chord_angle_se_deg: chord_se.map(Real::to_degrees),
                uses_strain_limit,
                rises,
                standard_error_along_pa: se_along,
                scan_pa,
                scan_cost_kg,
            },
        )
    });
    let comb = match &valley {
        Some((w, v)) => {
            let jw2 = w[0] * w[0] * p_ + 2.0 * w[0] * w[1] * q_ + w[1] * w[1] * r_;
            let se_w = if jw2 > 0.0 {
                (s2 / jw2).sqrt()
            } else {
                Real::INFINITY
            };
            // the covariance of the valley frame
            match v.standard_error_along_pa {
                Some(se_u) if se_w.is_finite() => {
                    let u = [-w[1], w[0]];
                    let c = [
                        [
                            se_w * se_w * w[0] * w[0] + se_u * se_u * u[0] * u[0],
                            se_w * se_w * w[0] * w[1] + se_u * se_u * u[0] * u[1],
                        ],
                        [
                            se_w * se_w * w[0] * w[1] + se_u * se_u * u[0] * u[1],
                            se_w * se_w * w[1] * w[1] + se_u * se_u * u[1] * u[1],
                        ],
                    ];
                    cov = Some(c);
                    se_a = Some(c[0][0].sqrt());
                    se_b = Some(c[1][1].sqrt());
                    corr = Some(c[0][1] / (c[0][0] * c[1][1]).sqrt());
                }
                _ => {}
            }
            let both = matches!((v.standard_error_along_pa, se_a, se_b, corr),
                (Some(su), Some(sa), Some(sb), Some(c))
                if su < MAX_SE_FRACTION * 0.5 * (width[0] + width[1])
                    && c.abs() < MAX_CORRELATION
                    && sa < MAX_SE_FRACTION * width[0]
                    && sb < MAX_SE_FRACTION * width[1]);
            identifiable = if both {
                Identifiability::Both
            } else {
                Identifiability::Combination
            };
            Combination {
                coef_a: w[0],
                coef_b: w[1],
                value_pa: w[0] * p[0] + w[1] * p[1],
                standard_error_pa: se_w,
            }
        }
        None => Combination {
            coef_a: v1[0],
            coef_b: v1[1],
            value_pa: v1[0] * p[0] + v1[1] * p[1],
            standard_error_pa: se_c,
        },
    };
    let valley = valley.map(|(_, v)| v);
    let g = obj.base.mix.mix.restraint.strain_limit;
    let verdict = match identifiable {
        Identifiability::Both => format!(
            "a and b are separately identifiable: a = {:.0} +- {:.0} Pa, b = {:.0} +- {:.0} Pa \
             (correlation {:.2})",
            p[0],
            se_a.unwrap_or(0.0),
            p[1],
            se_b.unwrap_or(0.0),
            corr.unwrap_or(0.0)
        ),
        Identifiability::Combination => {
            format!(
            "a and b are not separately identifiable{}; only the combination {:.3} a + {:.3} b = \
             {:.0} +- {:.0} Pa is",
            match corr {
                Some(c) => format!(" (correlation {c:.2})"),
                None => " (J^T J singular)".into(),
            },
            comb.coef_a,
            comb.coef_b,
            comb.value_pa,
            comb.standard_error_pa
        ) + &valley.as_ref().map_or_else(String::new, |v| {
                let (f, l) = (v.points_pa[0], v.points_pa[v.points_pa.len() - 1]);
                format!(
                " (normal to the cost's valley, traced over {:.0} Pa, along which the lowest cost \
                 simulated stays within {:.4}-{:.4} kg)",
                ((l[0] - f[0]).powi(2) + (l[1] - f[1]).powi(2)).sqrt(),
                v.lowest_cost_kg.iter().copied().fold(Real::INFINITY, Real::min),
                v.lowest_cost_kg.iter().copied().fold(0.0, Real::max)
            ) + &if v.uses_strain_limit {
                    format!(
                    "; it is the restraint stress at the strain limit, {g:.3} b - {:.4} a = {:.0} \
                     +- {:.0} Pa, whose direction the valley does not reject ({:.1} deg off its \
                     chord, SE {})",
                    g * g,
                    comb.value_pa / (g * g * g * g + g * g).sqrt().recip(),
                    comb.standard_error_pa * (g * g * g * g + g * g).sqrt(),
                    v.strain_limit_angle_deg.abs(),
                    v.chord_angle_se_deg
                        .map_or_else(|| "not measurable".into(), |e| format!("{e:.1} deg"))
                )
                } else {
                    format!(
                        "; the valley rejects the direction of the restraint stress at the strain \
                     limit ({:.1} deg off its chord, SE {:.1} deg)",
                        v.strain_limit_angle_deg.abs(),
                        v.chord_angle_se_deg.unwrap_or(0.0)
                    )
                }
            })
        }
        Identifiability::Neither => format!(
            "neither a nor b nor any combination of them is determined by the data (the best \
             combination {:.3} a + {:.3} b has a standard error of {:.0} Pa)",
            v1[0], v1[1], se_c
        ),
    };
    let mut profiles = Vec::new();
    for (j, name) in ["a", "b"].iter().enumerate() {
        let idx = [1 + 4 * j, 1 + 4 * j + 1, 0, 1 + 4 * j + 2, 1 + 4 * j + 3];
        profiles.push(Profile {
            parameter: name.to_string(),
            values_pa: idx.iter().map(|&k| all[k][j]).collect(),
            cost_kg: idx.iter().map(|&k| costs[k]).collect(),
        });
    }
    Ok(Uncertainty {
        jacobian_kg_per_pa: jac,
        step_pa: step,
        residual_sd_kg: s2.sqrt(),
        residual_sd_from: s2_from.to_string(),
        jitter_sd_kg: local.jitter_var.map(Real::sqrt),
        covariance_pa2: cov,
        standard_error_a_pa: se_a,
        standard_error_b_pa: se_b,
        correlation: corr,
        eigenvalues: [l1, l2],
        best_combination: comb,
        worst_direction: v2,
        identifiable,
        valley,
        verdict,
        profiles,
    })
}

/// The points simulated across one station, Pa, with their costs, kg.
type Scan = Vec<([Real; 2], Real)>;

/// One station of a valley trace: the cost minimised across the valley.
struct Station {
    /// Signed distance from the optimum along the valley, Pa.
    along: Real,
    /// The minimum across, Pa.
    point: [Real; 2],
    /// The smoothed minimum SSR across, kg^2, and its standard error (None: no dof left).
    ssr: Real,
    ssr_se: Option<Real>,
    /// The standard error of the minimum's position across, Pa (None: no parabola minimum
    /// inside the scan, or no degree of freedom).
    across_se: Option<Real>,
    /// The lowest cost simulated at the station, kg.
    lowest_cost: Real,
}

/// A least squares parabola y = c0 + c1 x + c2 x^2.
struct Parabola {
    c: [Real; 3],
    /// (Z^T Z)^-1 in the scaled variable x / h.
    inv_scaled: Vec<Vec<Real>>,
    h: Real,
    /// Residual variance about the parabola (None: no degree of freedom).
    sigma2: Option<Real>,
    points: usize,
}

impl Parabola {
    /// The fit through `rows` (x scaled by `h` for conditioning); None when singular.
    fn fit(rows: &[(Real, Real)], h: Real) -> Option<Parabola> {
        if rows.len() < 3 {
            return None;
        }
        let mut m = vec![vec![0.0; 3]; 3];
        let mut rhs = vec![0.0; 3];
        for &(x, y) in rows {
            let z = [1.0, x / h, (x / h) * (x / h)];
            for i in 0..3 {
                for j in 0..3 {
                    m[i][j] += z[i] * z[j];
                }
                rhs[i] += z[i] * y;
            }
        }
        let l = cholesky(&m)?;
        let c = cholesky_solve(&l, &rhs);
        let c = [c[0], c[1] / h, c[2] / (h * h)];
        let inv_scaled = (0..3)
            .map(|k| {
                let e: Vec<Real> = (0..3).map(|i| if i == k { 1.0 } else { 0.0 }).collect();
                cholesky_solve(&l, &e)
            })
            .collect();
        let rss: Real = rows
            .iter()
            .map(|&(x, y)| (y - (c[0] + c[1] * x + c[2] * x * x)).powi(2))
            .sum();
        let dof = rows.len() - 3;
        Some(Parabola {
            c,
            inv_scaled,
            h,
            sigma2: (dof > 0).then(|| rss / dof as Real),
            points: rows.len(),
        })
    }

    /// The standard error of a fitted value, at the mean leverage 3 / m.
    fn value_se(&self) -> Option<Real> {
        self.sigma2
            .map(|s2| (s2 * 3.0 / self.points as Real).sqrt())
    }

    /// The standard error of the vertex -c1 / (2 c2) (delta method, the scatter about the
    /// parabola as the noise); None without a minimum or a degree of freedom.
    fn vertex_se(&self) -> Option<Real> {
        let c = self.c;
        let s2 = self.sigma2.filter(|_| c[2] > 0.0)?;
        let sc = [1.0, 1.0 / self.h, 1.0 / (self.h * self.h)];
        let g = [0.0, -1.0 / (2.0 * c[2]), c[1] / (2.0 * c[2] * c[2])];
        let mut var = 0.0;
        for i in 1..3 {
            for j in 1..3 {
                var += g[i] * g[j] * s2 * self.inv_scaled[i][j] * sc[i] * sc[j];
            }
        }
        Some(var.max(0.0).sqrt())
    }
}

/// Traces the valley of the cost through the optimum `p` along the normal `v2` of `v1` (the
/// local best-determined direction): stations at the optimum and up to VALLEY_REACH of the
/// mean bound width on either side (shortened until the scan across them lies in the
/// bounds); at each, the sum of
/// squared residuals at offsets across the valley (along v1) is fitted with a parabola and
/// minimised. At the optimum the optimum itself is left out of its station: it is the best of
/// the many jittered evaluations the optimiser made, and would bias its station low.
fn trace_valley(
    obj: &Objective<'_>,
    p: [Real; 2],
    v1: [Real; 2],
) -> Result<Option<Vec<(Station, Scan)>>, FitError> {
    let b = &obj.bounds;
    let mean_width = 0.5 * ((b.a_pa.1 - b.a_pa.0) + (b.b_pa.1 - b.b_pa.0));
    let h = STEP_FRACTION * mean_width;
    let v2 = [-v1[1], v1[0]];
    let at = |q: [Real; 2], t: Real, d: [Real; 2]| [q[0] + t * d[0], q[1] + t * d[1]];
    let mut centres = Vec::new();
    for side in [-1.0, 0.0, 1.0] {
        if side == 0.0 {
            centres.push(0.0);
            continue;
        }
        // the whole scan across the station inside the bounds
        let fits = |reach: Real| {
            VALLEY_ACROSS
                .iter()
                .all(|&k| b.contains(at(at(p, side * reach, v2), k * h, v1)))
        };
        // else (near a corner of the bounds) the farthest with at least 3 points across
        let partly = |reach: Real| {
            VALLEY_ACROSS
                .iter()
                .filter(|&&k| b.contains(at(at(p, side * reach, v2), k * h, v1)))
                .count()
                >= 3
        };
        let mut found = None;
        for ok in [&fits as &dyn Fn(Real) -> bool, &partly] {
            let mut reach = VALLEY_REACH * mean_width;
            while reach >= 2.0 * h && !ok(reach) {
                reach *= 0.8;
            }
            if reach >= 2.0 * h {
                found = Some(reach);
                break;
            }
        }
        if let Some(reach) = found {
            centres.push(side * reach);
        }
    }
    // every point of every station, simulated together
    let mut pts = Vec::new();
    let mut owner = Vec::new();
    for (s, &d) in centres.iter().enumerate() {
        let q = at(p, d, v2);
        for k in VALLEY_ACROSS {
            if d == 0.0 && k == 0.0 {
                continue;
            }
            let x = at(q, k * h, v1);
            if b.contains(x) {
                pts.push(x);
                owner.push(s);
            }
        }
    }
    let evals = obj.simulate_batch(&pts)?;
    let mut out = Vec::new();
    for (s, &d) in centres.iter().enumerate() {
        let q = at(p, d, v2);
        let mut rows = Vec::new();
        let mut scan = Vec::new();
        let mut lowest = (Real::INFINITY, 0.0);
        for ((x, e), _) in pts.iter().zip(&evals).zip(&owner).filter(|(_, &o)| o == s) {
            let t = (x[0] - q[0]) * v1[0] + (x[1] - q[1]) * v1[1];
            let cost = obj.cost_of(e);
            scan.push((*x, cost));
            if let Some(o) = &e.outcome {
                let r = obj.residuals(o);
                let ssr: Real = r.iter().map(|x| x * x).sum();
                rows.push((t, ssr));
                if ssr < lowest.0 {
                    lowest = (ssr, t);
                }
            }
        }
        let Some(fit) = Parabola::fit(&rows, h) else {
            continue;
        };
        let c = fit.c;
        let (tmin, tmax) = rows
            .iter()
            .fold((Real::INFINITY, Real::NEG_INFINITY), |(a, z), r| {
                (a.min(r.0), z.max(r.0))
            });
        let vertex = (c[2] > 0.0).then(|| -c[1] / (2.0 * c[2]));
        let inside = vertex.filter(|v| (tmin..=tmax).contains(v));
        let t_star = match vertex {
            Some(v) => v.clamp(tmin, tmax),
            None => lowest.1,
        };
        let across_se = inside.and_then(|_| fit.vertex_se());
        let ssr = (c[0] + c[1] * t_star + c[2] * t_star * t_star).max(0.0);
        let lowest_cost = scan.iter().map(|&(_, c)| c).fold(Real::INFINITY, Real::min);
        out.push((
            Station {
                along: d,
                point: at(q, t_star, v1),
                ssr,
                ssr_se: fit.value_se(),
                across_se,
                lowest_cost,
            },
            scan,
        ));
    }
    Ok((out.len() >= 2).then_some(out))
}

/// The local model of the residuals round the optimum (see the module notes).
#[derive(Clone, Debug)]
pub struct LocalModel {
    /// d r_i / d x (per step of each parameter), one row per data point.
    pub slope_per_step: Vec<[Real; 2]>,
    /// Jitter variance, kg^2 (None: as many terms as distinct stencil points).
    pub jitter_var: Option<Real>,
    /// Terms of the model (3: linear, 5: with the quadratic terms).
    pub terms: usize,
}

/// Fits r_i = c + g . x (+ q . x^2) by least squares over the stencil: `offsets[k]` (in steps)
/// and `residuals[k][i]`, for each data point i. Fixed-order sums; deterministic.
pub fn local_model(offsets: &[[Real; 2]], residuals: &[Vec<Real>]) -> Result<LocalModel, FitError> {
    let n = residuals.first().map_or(0, |r| r.len());
    // a point clamped onto another is the same simulation: count it once
    let mut pts: Vec<([Real; 2], &Vec<Real>)> = Vec::new();
    for (x, r) in offsets.iter().zip(residuals) {
        if !pts.iter().any(|(y, _)| y[0] == x[0] && y[1] == x[1]) {
            pts.push((*x, r));
        }
    }
    let (offsets, residuals): (Vec<[Real; 2]>, Vec<&Vec<Real>>) = pts.into_iter().unzip();
    for terms in [5usize, 3] {
        let row = |x: &[Real; 2]| -> Vec<Real> {
            let mut v = vec![1.0, x[0], x[1]];
            if terms == 5 {
                v.extend([x[0] * x[0], x[1] * x[1]]);
            }
            v
        };
        if offsets.len() < terms {
            continue;
        }
        let rows: Vec<Vec<Real>> = offsets.iter().map(row).collect();
        let mut nm = vec![vec![0.0; terms]; terms];
        for r in &rows {
            for a in 0..terms {
                for b in 0..terms {
                    nm[a][b] += r[a] * r[b];
                }
            }
        }
        let Some(chol) = cholesky(&nm) else { continue };
        let mut slope = Vec::with_capacity(n);
        let mut lof = 0.0;
        for i in 0..n {
            let mut rhs = vec![0.0; terms];
            for (r, res) in rows.iter().zip(&residuals) {
                for a in 0..terms {
                    rhs[a] += r[a] * res[i];
                }
            }
            let beta = cholesky_solve(&chol, &rhs);
            slope.push([beta[1], beta[2]]);
            for (r, res) in rows.iter().zip(&residuals) {
                let fit: Real = r.iter().zip(&beta).map(|(x, b)| x * b).sum();
                lof += (res[i] - fit).powi(2);
            }
        }
        let dof = rows.len().saturating_sub(terms);
        return Ok(LocalModel {
            slope_per_step: slope,
            jitter_var: (dof > 0 && n > 0).then(|| lof / (n * dof) as Real),
            terms,
        });
    }
    Err(FitError::Uncertainty(
        "the stencil round the optimum has too few distinct points for a local model".into(),
    ))
}

/// Cholesky factor L (lower) of a symmetric matrix; None unless clearly positive definite.
fn cholesky(m: &[Vec<Real>]) -> Option<Vec<Vec<Real>>> {
    let k = m.len();
    let scale = (0..k).map(|i| m[i][i]).fold(0.0, Real::max);
    let mut l = vec![vec![0.0; k]; k];
    for i in 0..k {
        for j in 0..=i {
            let s = m[i][j] - (0..j).map(|p| l[i][p] * l[j][p]).sum::<Real>();
            if i == j {
                if !(s > 1e-9 * scale) {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    Some(l)
}

fn cholesky_solve(l: &[Vec<Real>], b: &[Real]) -> Vec<Real> {
    let k = l.len();
    let mut y = vec![0.0; k];
    for i in 0..k {
        let s = b[i] - (0..i).map(|p| l[i][p] * y[p]).sum::<Real>();
        y[i] = s / l[i][i];
    }
    let mut x = vec![0.0; k];
    for i in (0..k).rev() {
        let s = y[i] - (i + 1..k).map(|p| l[p][i] * x[p]).sum::<Real>();
        x[i] = s / l[i][i];
    }
    x
}

/// The sign of a direction that reports it: coef_b >= 0 (coef_a > 0 where coef_b = 0).
fn canonical(v: [Real; 2]) -> [Real; 2] {
    if v[1] < 0.0 || (v[1] == 0.0 && v[0] < 0.0) {
        [-v[0], -v[1]]
    } else {
        v
    }
}

fn normalise(v: [Real; 2]) -> [Real; 2] {
    let n = (v[0] * v[0] + v[1] * v[1]).sqrt();
    [v[0] / n, v[1] / n]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic pseudo-random numbers, uniform in [-sqrt(3), sqrt(3)) (unit variance).
    fn jitter(seed: &mut u64) -> Real {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as Real / (1u64 << 53) as Real * 2.0 - 1.0) * 3.0_f64.sqrt()
    }

    fn synthetic(offsets: &[[Real; 2]], n: usize, sigma: Real) -> (Vec<Vec<Real>>, Vec<[Real; 2]>) {
        let slopes: Vec<[Real; 2]> = (0..n)
            .map(|i| [0.01 * i as Real, -0.02 + 0.003 * i as Real])
            .collect();
        let mut seed = 7;
        let res = offsets
            .iter()
            .map(|x| {
                (0..n)
                    .map(|i| {
                        0.1 + slopes[i][0] * x[0]
                            + slopes[i][1] * x[1]
                            + 0.004 * x[0] * x[0]
                            + sigma * jitter(&mut seed)
                    })
                    .collect()
            })
            .collect();
        (res, slopes)
    }

    fn full_stencil() -> Vec<[Real; 2]> {
        let mut v = vec![[0.0, 0.0]];
        for j in 0..2 {
            for k in [-2.0, -1.0, 1.0, 2.0] {
                let mut x = [0.0, 0.0];
                x[j] = k;
                v.push(x);
            }
        }
        v
    }

    #[test]
    fn local_model_is_exact_without_jitter() {
        let off = full_stencil();
        let (res, slopes) = synthetic(&off, 20, 0.0);
        let m = local_model(&off, &res).unwrap();
        assert_eq!(m.terms, 5);
        for (g, s) in m.slope_per_step.iter().zip(&slopes) {
            assert!((g[0] - s[0]).abs() < 1e-12 && (g[1] - s[1]).abs() < 1e-12);
        }
        assert!(m.jitter_var.unwrap() < 1e-24);
    }

    #[test]
    fn local_model_measures_the_jitter() {
        // 400 data points x 4 degrees of freedom: the variance estimate has a relative standard
        // error of sqrt(2 / 1600) = 3.5 %; 15 % is over 4 of them
        let off = full_stencil();
        let sigma = 0.02;
        let (res, slopes) = synthetic(&off, 400, sigma);
        let m = local_model(&off, &res).unwrap();
        let sd = m.jitter_var.unwrap().sqrt();
        assert!(
            (sd / sigma - 1.0).abs() < 0.15,
            "jitter sd {sd}, true {sigma}"
        );
        // slopes: each has a standard error of sigma / sqrt(10) per step; their RMS error too
        let rms = (m
            .slope_per_step
            .iter()
            .zip(&slopes)
            .map(|(g, s)| (g[0] - s[0]).powi(2) + (g[1] - s[1]).powi(2))
            .sum::<Real>()
            / 800.0)
            .sqrt();
        let expected = sigma / 10.0_f64.sqrt();
        assert!(
            (rms / expected - 1.0).abs() < 0.15,
            "slope error {rms}, expected {expected}"
        );
    }

    #[test]
    fn local_model_at_a_bound_counts_clamped_points_once() {
        // at the lower bound of a: the -1 and -2 offsets clamp onto the optimum
        let mut off = full_stencil();
        off[1][0] = 0.0;
        off[2][0] = 0.0;
        let (res, slopes) = synthetic(&off, 20, 0.0);
        let m = local_model(&off, &res).unwrap();
        // 7 distinct points: a has offsets 0, 1, 2 only, the quadratic in a still fits exactly
        assert_eq!(m.terms, 5);
        for (g, s) in m.slope_per_step.iter().zip(&slopes) {
            assert!((g[0] - s[0]).abs() < 1e-10 && (g[1] - s[1]).abs() < 1e-10);
        }
        assert!(m.jitter_var.unwrap() < 1e-20);
        // too few points for any model
        assert!(local_model(&off[..2], &res[..2]).is_err());
    }

    #[test]
    fn parabola_fits_and_reports_its_scatter() {
        // exact: y = 2 - 3 x + 0.5 x^2 at five points (scaled by h = 150)
        let rows: Vec<(Real, Real)> = [-300.0, -150.0, 0.0, 150.0, 300.0]
            .iter()
            .map(|&x: &Real| (x, 2.0 - 3.0 * x + 0.5 * x * x))
            .collect();
        let f = Parabola::fit(&rows, 150.0).unwrap();
        let c = f.c;
        assert!((c[0] - 2.0).abs() < 1e-6 && (c[1] + 3.0).abs() < 1e-9);
        assert!((c[2] - 0.5).abs() < 1e-12);
        assert!(f.value_se().unwrap() < 1e-6);
        // three points: exact, no degree of freedom for the scatter
        assert!(Parabola::fit(&rows[..3], 150.0)
            .unwrap()
            .value_se()
            .is_none());
        // a scattered one: a positive scatter
        let mut noisy = rows.clone();
        noisy[2].1 += 1000.0;
        assert!(Parabola::fit(&noisy, 150.0).unwrap().value_se().unwrap() > 100.0);
        assert!(Parabola::fit(&rows[..2], 150.0).is_none());
    }

    #[test]
    fn stencil_stays_in_bounds() {
        let b = Bounds::default();
        let (step, pts) = stencil([0.0, 1500.0], &b);
        assert_eq!(step, [150.0, 150.0]);
        assert!(pts.iter().all(|&q| b.contains(q)));
        assert_eq!(pts[0], [0.0, 1500.0]);
        assert_eq!(pts[3], [300.0, 1500.0]);
    }
}
