//! The fine level's steps: the coarse surrogate mapped onto the first fine point (space mapping
//! [Bandler04]), then a root search on the residual projected on the fine curves' direction.

use super::coarse::{CoarseAnswer, Lvl};
use super::coords::d_sigma_range;
use super::surrogate::{minimise, minimise_n, rms_diff, white_se, Surrogate};
use super::{LevelPoint, MultilevelSpec, MAX_SECANT_FRACTION, MIN_SECANT_FRACTION};
use crate::calibrate::FitError;
use crate::sph::Real;

/// The coarse surrogate mapped onto the fine points (input space mapping with a linear map and
/// an output correction [Bandler04]): M(d) = S_c(alpha + beta d) + c, (alpha, beta) minimising
/// sum_k |S_c(alpha + beta d_k) - F_k|^2 (beta = 1 while the fine points span less than
/// [`MIN_SECANT_FRACTION`] of d_sigma), c the fine points' mean remaining difference.
#[allow(dead_code)] // beta, slope, jitter and points: read by the unit test (the fit's first step uses the shift)
pub(super) struct MapFit {
    pub(super) alpha: Real,
    pub(super) beta: Real,
    /// d_sigma minimising |M(d) - y|, Pa.
    pub(super) minimum: Real,
    /// dM/dd at the minimum, kg/Pa per data time.
    pub(super) slope: Vec<Real>,
    /// d_sigma-equivalent scatter of the fine points about M, Pa (None below 3 points).
    pub(super) jitter_pa: Option<Real>,
    /// Standard error of d_sigma, Pa: white residuals at the minimum, plus the jitter counted
    /// once for the data (a curve of a chaotic flow carries it, as a sample of the same flow
    /// does) and 1/N for the model; the jitter's temporal correlation (a jittered curve is
    /// shifted in time as a whole) is what the white part misses.
    pub(super) se_pa: Real,
    pub(super) points: usize,
}

pub(super) fn map_fit(
    s: &Surrogate,
    points: &[LevelPoint],
    y: &[Real],
    range: (Real, Real),
) -> Result<MapFit, FitError> {
    let fin: Vec<(Real, &Vec<Real>)> = points
        .iter()
        .filter_map(|p| p.masses.as_ref().map(|m| (p.d_sigma_pa, m)))
        .collect();
    let n = fin.len();
    let (lo, hi) = s.range();
    let dmax = fin.iter().fold(Real::NEG_INFINITY, |h, p| h.max(p.0));
    let (alpha, beta) = affine_map(s, &fin)?;
    let c: Vec<Real> = (0..y.len())
        .map(|i| {
            fin.iter()
                .map(|(d, f)| f[i] - s.at(alpha + beta * d)[i])
                .sum::<Real>()
                / n.max(1) as Real
        })
        .collect();
    let model = |d: Real| -> Vec<Real> {
        s.at(alpha + beta * d)
            .iter()
            .zip(&c)
            .map(|(a, b)| a + b)
            .collect()
    };
    // the minimum over the d whose mapped coarse d lies in the surrogate's range
    let (x0, x1) = ((lo - alpha) / beta, (hi - alpha) / beta);
    let (a, b) = (x0.min(x1).max(range.0), x0.max(x1).min(range.1));
    let minimum = if b > a {
        minimise(&|d| rms_diff(&model(d), y), a, b)?
    } else {
        dmax
    };
    let slope: Vec<Real> = s
        .slope(alpha + beta * minimum)
        .iter()
        .map(|g| g * beta)
        .collect();
    let jitter_pa = jitter(&fin, &slope, &model);
    let white = white_se(&slope, rms_diff(&model(minimum), y), y.len());
    let j = jitter_pa.unwrap_or(0.0);
    let se_pa = (white * white + j * j * (1.0 + 1.0 / n as Real)).sqrt();
    Ok(MapFit {
        alpha,
        beta,
        minimum,
        slope,
        jitter_pa,
        se_pa,
        points: n,
    })
}

/// The map d_coarse = alpha + beta d_fine, (alpha, beta), that brings the surrogate `s`
/// closest to the fine curves `fin` (d_sigma, masses): beta in [0.25, 4] where the fine
/// points span enough of d_sigma, else 1; alpha best for beta within the surrogate's range.
fn affine_map(s: &Surrogate, fin: &[(Real, &Vec<Real>)]) -> Result<(Real, Real), FitError> {
    let n = fin.len();
    let (lo, hi) = s.range();
    let (dmin, dmax) = fin
        .iter()
        .fold((Real::INFINITY, Real::NEG_INFINITY), |(l, h), p| {
            (l.min(p.0), h.max(p.0))
        });
    let err = |alpha: Real, beta: Real| -> Real {
        fin.iter()
            .map(|(d, f)| {
                let r = rms_diff(&s.at(alpha + beta * d), f);
                r * r
            })
            .sum()
    };
    let best_alpha = |beta: Real| -> Result<Real, FitError> {
        let (a0, a1) = (lo - beta * dmin, hi - beta * dmax);
        if a1 <= a0 {
            return Ok(0.5 * (a0 + a1));
        }
        minimise_n(&|a| err(a, beta), a0.min(a1), a0.max(a1), 40)
    };
    let spans = n >= 2 && dmax - dmin >= MIN_SECANT_FRACTION * dmax.abs();
    let beta = if spans {
        minimise_n(
            &|b| best_alpha(b).map_or(Real::INFINITY, |a| err(a, b)),
            0.25,
            4.0,
            40,
        )?
    } else {
        1.0
    };
    Ok((best_alpha(beta)?, beta))
}

/// The d_sigma-equivalent scatter of the fine curves `fin` about `model` along `slope`, Pa
/// (None below 3 points or with a flat slope).
fn jitter(
    fin: &[(Real, &Vec<Real>)],
    slope: &[Real],
    model: &dyn Fn(Real) -> Vec<Real>,
) -> Option<Real> {
    let n = fin.len();
    let jj: Real = slope.iter().map(|x| x * x).sum();
    (n > 2 && jj > 0.0).then(|| {
        let ss: Real = fin
            .iter()
            .map(|(d, f)| {
                let m = model(*d);
                let z: Real = slope
                    .iter()
                    .zip(*f)
                    .zip(&m)
                    .map(|((j, f), m)| j * (f - m))
                    .sum();
                (z / jj).powi(2)
            })
            .sum();
        (ss / (n - 2) as Real).sqrt()
    })
}

/// Factor on a secant step of the projected residual before a bracket exists: the curves'
/// response to d_sigma steepens as d_sigma grows, so secant steps from above fall short (on
/// series 2 at 10 mm: 515 -> 407 -> 386 -> 370 Pa towards the generating 327 Pa); doubling
/// them brackets the root, which interpolation then shrinks.
pub const OVERSHOOT: Real = 2.0;

/// The direction of the fine curves' change with d_sigma: the line through the first two fine
/// points when they lie at least [`MIN_SECANT_FRACTION`] apart, else the mapped coarse slope.
pub(super) fn direction(points: &[LevelPoint], s: &Surrogate, shift: Real) -> Vec<Real> {
    let fin: Vec<&LevelPoint> = points.iter().filter(|p| p.masses.is_some()).collect();
    if fin.len() >= 2 {
        let (a, b) = (fin[0], fin[1]);
        let dd = b.d_sigma_pa - a.d_sigma_pa;
        if dd.abs() >= MIN_SECANT_FRACTION * a.d_sigma_pa.abs().max(b.d_sigma_pa.abs()) {
            let (ma, mb) = (a.masses.as_ref().unwrap(), b.masses.as_ref().unwrap());
            return ma.iter().zip(mb).map(|(x, y)| (y - x) / dd).collect();
        }
    }
    s.slope(fin[0].d_sigma_pa + shift)
}

/// The next d_sigma from the projected residual z(d) = J0.(F(d) - y)/|J0|^2 (in Pa; zero at the
/// optimum along J0): between the closest pair of fine points whose z differ in sign, linear
/// interpolation (regula falsi); without one, the secant of the two latest points, times
/// [`OVERSHOOT`], at most [`MAX_SECANT_FRACTION`] of d_sigma. Returns it and the white
/// standard error with J0.
pub(super) fn root_step(
    points: &[LevelPoint],
    y: &[Real],
    j0: &[Real],
    n_data: usize,
) -> (Real, Real) {
    let jj: Real = j0.iter().map(|x| x * x).sum();
    let z = |m: &Vec<Real>| -> Real {
        j0.iter()
            .zip(m)
            .zip(y)
            .map(|((j, m), y)| j * (m - y))
            .sum::<Real>()
            / jj
    };
    let fin: Vec<(Real, Real, Real)> = points
        .iter()
        .filter_map(|p| p.masses.as_ref().map(|m| (p.d_sigma_pa, z(m), p.cost_kg)))
        .collect();
    let last = *fin.last().expect("a finished point");
    let se = white_se(j0, last.2, n_data);
    let mut sorted = fin.clone();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let bracket = sorted
        .windows(2)
        .filter(|w| w[0].1 * w[1].1 < 0.0)
        .min_by(|a, b| (a[1].0 - a[0].0).total_cmp(&(b[1].0 - b[0].0)));
    if let Some(w) = bracket {
        let (a, b) = (w[0], w[1]);
        return (a.0 - a.1 * (b.0 - a.0) / (b.1 - a.1), se);
    }
    let prev = fin[fin.len() - 2];
    let secant = if (last.1 - prev.1).abs() > 0.0 && (last.1 - prev.1) / (last.0 - prev.0) > 0.0 {
        last.0 - last.1 * (last.0 - prev.0) / (last.1 - prev.1)
    } else {
        // no usable secant (jitter): the projection's own step along J0
        last.0 - last.1
    };
    let limit = MAX_SECANT_FRACTION * last.0.abs();
    let step = (OVERSHOOT * (secant - last.0)).clamp(-limit, limit);
    (last.0 + step, se)
}

/// Level 3: fine simulations from the coarse answer until a step lands on a point already
/// simulated (or [`MultilevelSpec::max_fine_simulations`]): the first step by space mapping
/// (one level: Gauss-Newton along the surrogate), then the projected residual's root.
/// Returns the points and the space mapping's shift, Pa.
pub(super) fn fine_search(
    fl: &Lvl<'_, '_>,
    spec: &MultilevelSpec,
    c: &CoarseAnswer,
    one_level: bool,
    report: &mut dyn FnMut(&[LevelPoint]),
) -> Result<(Vec<LevelPoint>, Real), FitError> {
    let (v, surrogate) = (c.v, &c.surrogate);
    let data = &fl.obj.data.mass.value;
    let n_data = data.len();
    let range = d_sigma_range(&fl.obj.bounds, v, fl.gamma_f).expect("checked above");
    let mut shift = 0.0;
    let mut fpoints: Vec<LevelPoint> = Vec::new();
    let mut next = c.d_c;
    for _ in 0..spec.max_fine_simulations.max(1) {
        let p = fl.points(&[(next, v)])?.remove(0);
        if p.masses.is_none() {
            return Err(FitError::Diverged(format!(
                "the fine simulation at d_sigma = {next:.1} Pa (vertex {v}) diverged"
            )));
        }
        fpoints.push(p);
        report(&fpoints);
        let (cand, se) = match fpoints.len() {
            // one level: the fine point is a surrogate point, so a map would return it;
            // a Gauss-Newton step along the surrogate's slope instead
            1 if one_level => {
                let last = fpoints.last().expect("pushed");
                let j = surrogate.slope(last.d_sigma_pa);
                let jj: Real = j.iter().map(|x| x * x).sum();
                let m = last.masses.as_ref().expect("finished");
                let jr: Real = j
                    .iter()
                    .zip(m)
                    .zip(data)
                    .map(|((j, m), y)| j * (m - y))
                    .sum();
                (
                    if jj > 0.0 {
                        last.d_sigma_pa - jr / jj
                    } else {
                        last.d_sigma_pa
                    },
                    white_se(&j, last.cost_kg, n_data),
                )
            }
            1 => {
                // space mapping: the coarse d that reproduces the fine curve, a shift, plus
                // the remaining output difference
                let map = map_fit(surrogate, &fpoints, data, range)?;
                shift = map.alpha;
                (map.minimum, map.se_pa)
            }
            // then: the root of the residual's projection on one direction (a scalar
            // function of d_sigma), bracketed and shrunk
            _ => {
                let j0 = direction(&fpoints, surrogate, shift);
                root_step(&fpoints, data, &j0, n_data)
            }
        };
        let cand = cand.clamp(range.0, range.1);
        let tol = spec.tolerance_pa.max(0.25 * se);
        if fpoints.iter().any(|q| (q.d_sigma_pa - cand).abs() <= tol) {
            break;
        }
        next = cand;
    }
    Ok((fpoints, shift))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_fit_recovers_a_linear_input_map() {
        // coarse curves, convex in d: m_i(d) = g_i (d + d^2 / 1000)
        let g = [0.0, 0.01, 0.02, 0.03];
        let coarse =
            |d: Real| -> Vec<Real> { g.iter().map(|g| g * (d + d * d / 1000.0)).collect() };
        let grid: Vec<LevelPoint> = (0..=8)
            .map(|k| {
                let d = 100.0 * k as Real;
                LevelPoint {
                    d_sigma_pa: d,
                    vertex: 1.0,
                    cost_kg: 0.0,
                    masses: Some(coarse(d)),
                }
            })
            .collect();
        let s = Surrogate::new(&grid);
        // the fine model: coarse(0.8 d + 50) + 0.01; data at d = 300
        let fine =
            |d: Real| -> Vec<Real> { coarse(0.8 * d + 50.0).iter().map(|m| m + 0.01).collect() };
        let y = fine(300.0);
        let pts: Vec<LevelPoint> = [450.0, 380.0, 320.0]
            .iter()
            .map(|&d| LevelPoint {
                d_sigma_pa: d,
                vertex: 1.0,
                cost_kg: 0.0,
                masses: Some(fine(d)),
            })
            .collect();
        let m = map_fit(&s, &pts, &y, (0.0, 800.0)).unwrap();
        // the surrogate is a cubic interpolant of the coarse curves: close, not exact
        assert!((m.beta - 0.8).abs() < 0.02, "beta {}", m.beta);
        assert!((m.minimum - 300.0).abs() < 3.0, "minimum {}", m.minimum);
        assert!(m.jitter_pa.unwrap() < 1.0, "jitter {:?}", m.jitter_pa);
        // one point: a shift only (beta = 1), no jitter estimate
        let one = map_fit(&s, &pts[..1], &y, (0.0, 800.0)).unwrap();
        assert_eq!(one.beta, 1.0);
        assert!(one.jitter_pa.is_none());
    }
}
