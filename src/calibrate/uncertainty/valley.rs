//! The valley of the cost along the weakly determined direction of (a, b): stations across it,
//! each minimised by a parabola through its scan, traced outward from the optimum.

use super::*;

/// The points simulated across one station, Pa, with their costs, kg.
pub(super) type Scan = Vec<([Real; 2], Real)>;

/// One station of a valley trace: the cost minimised across the valley.
pub(super) struct Station {
    /// Signed distance from the optimum along the valley, Pa.
    pub(super) along: Real,
    /// The minimum across, Pa.
    pub(super) point: [Real; 2],
    /// The smoothed minimum SSR across, kg^2, and its standard error (None: no dof left).
    pub(super) ssr: Real,
    pub(super) ssr_se: Option<Real>,
    /// The standard error of the minimum's position across, Pa (None: no parabola minimum
    /// inside the scan, or no degree of freedom).
    pub(super) across_se: Option<Real>,
    /// The lowest cost simulated at the station, kg.
    pub(super) lowest_cost: Real,
}

/// A least squares parabola y = c0 + c1 x + c2 x^2.
pub(super) struct Parabola {
    pub(super) c: [Real; 3],
    /// (Z^T Z)^-1 in the scaled variable x / h.
    pub(super) inv_scaled: Vec<Vec<Real>>,
    pub(super) h: Real,
    /// Residual variance about the parabola (None: no degree of freedom).
    sigma2: Option<Real>,
    pub(super) points: usize,
}

impl Parabola {
    /// The fit through `rows` (x scaled by `h` for conditioning); None when singular.
    pub(super) fn fit(rows: &[(Real, Real)], h: Real) -> Option<Parabola> {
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
    pub(super) fn value_se(&self) -> Option<Real> {
        self.sigma2
            .map(|s2| (s2 * 3.0 / self.points as Real).sqrt())
    }

    /// The standard error of the vertex -c1 / (2 c2) (delta method, the scatter about the
    /// parabola as the noise); None without a minimum or a degree of freedom.
    pub(super) fn vertex_se(&self) -> Option<Real> {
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
pub(super) fn trace_valley(
    obj: &Objective<'_>,
    p: [Real; 2],
    v1: [Real; 2],
) -> Result<Option<Vec<(Station, Scan)>>, FitError> {
    let b = &obj.bounds;
    let mean_width = 0.5 * ((b.a_pa.1 - b.a_pa.0) + (b.b_pa.1 - b.b_pa.0));
    let h = STEP_FRACTION * mean_width;
    let v2 = [-v1[1], v1[0]];
    let centres = station_centres(b, p, v1, h, mean_width);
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
        let mine = pts
            .iter()
            .zip(&evals)
            .zip(&owner)
            .filter(|(_, &o)| o == s)
            .map(|((x, e), _)| (x, e));
        if let Some(station) = station(obj, q, d, v1, h, mine) {
            out.push(station);
        }
    }
    Ok((out.len() >= 2).then_some(out))
}

/// `q` + `t` `d`.
fn at(q: [Real; 2], t: Real, d: [Real; 2]) -> [Real; 2] {
    [q[0] + t * d[0], q[1] + t * d[1]]
}

/// The stations' offsets from `p` along the valley (normal to `v1`): 0 and, on either side,
/// the farthest reach up to VALLEY_REACH x `mean_width` whose scan across (steps `h` along
/// `v1`) lies in the bounds, else has at least 3 points in them; none on a side where even
/// 2 h does not.
fn station_centres(
    b: &Bounds,
    p: [Real; 2],
    v1: [Real; 2],
    h: Real,
    mean_width: Real,
) -> Vec<Real> {
    let v2 = [-v1[1], v1[0]];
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
    centres
}

/// The station centred at `q` (offset `d` along the valley) from its evaluated points
/// `mine`: the parabola of the sum of squared residuals across the valley and its minimum
/// (None where no parabola fits).
fn station<'e>(
    obj: &Objective<'_>,
    q: [Real; 2],
    d: Real,
    v1: [Real; 2],
    h: Real,
    mine: impl Iterator<Item = (&'e [Real; 2], &'e Evaluation)>,
) -> Option<(Station, Scan)> {
    let mut rows = Vec::new();
    let mut scan = Vec::new();
    let mut lowest = (Real::INFINITY, 0.0);
    for (x, e) in mine {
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
    let fit = Parabola::fit(&rows, h)?;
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
    Some((
        Station {
            along: d,
            point: at(q, t_star, v1),
            ssr,
            ssr_se: fit.value_se(),
            across_se,
            lowest_cost,
        },
        scan,
    ))
}

/// The valley's summary from its traced stations `st` (local weak direction `v1`, residual
/// variance `s2`): its direction, bend, the rise at its ends and the standard error along it,
/// and the combination it determines (the strain limit's unless the valley rejects it).
pub(super) fn summarise(
    obj: &Objective<'_>,
    st: Vec<(Station, Scan)>,
    v1: [Real; 2],
    s2: Real,
) -> ([Real; 2], Valley) {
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
        Some(c) if st.len() == 3 => st
            .iter()
            .filter(|(s, _)| s.along != 0.0)
            .all(|(s, _)| match (s.ssr_se, c.ssr_se) {
                (Some(e1), Some(e0)) => {
                    s.ssr - c.ssr > CHI2_1_95 * s2 + 2.0 * (e1 * e1 + e0 * e0).sqrt()
                }
                _ => false,
            }),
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
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
