//! The error bars of a multilevel answer: the slope of the fine curves at the answer (a
//! secant through a partner point, else the mapped coarse surrogate's), the simulations'
//! jitter in d_sigma, and the standard error from both.

use super::surrogate::{white_se, Surrogate};
use super::{LevelPoint, MAX_SECANT_FRACTION, MIN_SECANT_FRACTION};
use crate::sph::Real;

/// The secant partner of `last`: the finished fine point farthest from it within
/// [`MAX_SECANT_FRACTION`] of its d_sigma, at least [`MIN_SECANT_FRACTION`] away.
fn secant_partner(points: &[LevelPoint], last: &LevelPoint) -> Option<LevelPoint> {
    let d = last.d_sigma_pa;
    points
        .iter()
        .filter(|p| p.masses.is_some())
        .filter(|p| {
            let r = (p.d_sigma_pa - d).abs();
            r >= MIN_SECANT_FRACTION * d.abs() && r <= MAX_SECANT_FRACTION * d.abs()
        })
        .max_by(|a, b| {
            (a.d_sigma_pa - d)
                .abs()
                .total_cmp(&(b.d_sigma_pa - d).abs())
        })
        .cloned()
}

/// A line through fine points, per data time (least squares in d_sigma).
struct LocalLine {
    slope: Vec<Real>,
}

/// The line through the last `k` finished points of `points` (None when they span less than
/// [`MIN_SECANT_FRACTION`] of d_sigma: their difference would be mostly jitter).
fn local_line(points: &[LevelPoint], y: &[Real], k: usize) -> Option<LocalLine> {
    let fin: Vec<(Real, &Vec<Real>)> = points
        .iter()
        .filter_map(|p| p.masses.as_ref().map(|m| (p.d_sigma_pa, m)))
        .collect();
    if fin.len() < k.max(2) {
        return None;
    }
    let pts = &fin[fin.len() - k.max(2)..];
    let (lo, hi) = pts
        .iter()
        .fold((Real::INFINITY, Real::NEG_INFINITY), |(l, h), p| {
            (l.min(p.0), h.max(p.0))
        });
    if hi - lo < MIN_SECANT_FRACTION * hi.abs() {
        return None;
    }
    let n = pts.len() as Real;
    let md = pts.iter().map(|p| p.0).sum::<Real>() / n;
    let sdd: Real = pts.iter().map(|p| (p.0 - md) * (p.0 - md)).sum();
    let m = y.len();
    let mean: Vec<Real> = (0..m)
        .map(|i| pts.iter().map(|p| p.1[i]).sum::<Real>() / n)
        .collect();
    let slope: Vec<Real> = (0..m)
        .map(|i| {
            pts.iter()
                .map(|p| (p.0 - md) * (p.1[i] - mean[i]))
                .sum::<Real>()
                / sdd
        })
        .collect();
    Some(LocalLine { slope })
}

/// The error bar of the fine answer `best` among `fpoints`.
pub(super) struct ErrorBar {
    /// How the slope behind the standard error was obtained.
    pub(super) slope_from: String,
    /// The simulations' jitter in d_sigma, Pa (None: no estimate).
    pub(super) jitter_pa: Option<Real>,
    /// Standard error of d_sigma, Pa.
    pub(super) se_pa: Real,
}

/// The slope at the answer: the secant through it and its partner, else the mapped coarse
/// surrogate's (`shift`: the space mapping's); with the secant, the jitter (see [`jitter`])
/// counted once for the data and half for the secant.
pub(super) fn error_bar(
    fpoints: &[LevelPoint],
    best: &LevelPoint,
    data: &[Real],
    surrogate: &Surrogate,
    shift: Real,
    n_data: usize,
) -> ErrorBar {
    let partner = secant_partner(fpoints, best);
    match partner.and_then(|q| local_line(&[q.clone(), best.clone()], data, 2).map(|l| (q, l))) {
        Some((q, l)) => {
            let slope = l.slope;
            let (jit, how) = jitter(fpoints, best, &q, &slope);
            let j = jit.unwrap_or(0.0);
            let white = white_se(&slope, best.cost_kg, n_data);
            ErrorBar {
                se_pa: (white * white + 1.5 * j * j).sqrt(),
                jitter_pa: jit,
                slope_from: format!(
                    "the secant through the fine points at d_sigma = {:.1} and {:.1} Pa{}",
                    best.d_sigma_pa,
                    q.d_sigma_pa,
                    match jit {
                        Some(j) => format!(
                            "; the standard error counts the simulations' jitter, {j:.1} Pa in \
                             d_sigma (from {how}), once for the data and half for the secant"
                        ),
                        None => "; white residuals assumed (no estimate of the jitter)".into(),
                    }
                ),
            }
        }
        None => {
            let slope = surrogate.slope(best.d_sigma_pa + shift);
            ErrorBar {
                se_pa: white_se(&slope, best.cost_kg, n_data),
                jitter_pa: None,
                slope_from: format!(
                    "the coarse surrogate's slope at d_sigma + {shift:.1} Pa (space mapping): \
                     no fine point lies {:.0} to {:.0} % of d_sigma from the answer; white \
                     residuals assumed",
                    100.0 * MIN_SECANT_FRACTION,
                    100.0 * MAX_SECANT_FRACTION
                ),
            }
        }
    }
}

/// The simulations' jitter in d_sigma along `slope`, and where it came from: from pairs of
/// fine points closer than [`MIN_SECANT_FRACTION`] (their difference beyond the slope is
/// jitter twice), else the other points' scatter about the secant through `best` and `q`
/// within the partner window (an upper estimate: it holds the curvature too).
fn jitter(
    fpoints: &[LevelPoint],
    best: &LevelPoint,
    q: &LevelPoint,
    slope: &[Real],
) -> (Option<Real>, String) {
    let jj: Real = slope.iter().map(|x| x * x).sum();
    let fin: Vec<&LevelPoint> = fpoints.iter().filter(|p| p.masses.is_some()).collect();
    let proj = |a: &Vec<Real>, b: &Vec<Real>| -> Real {
        slope
            .iter()
            .zip(a)
            .zip(b)
            .map(|((j, a), b)| j * (a - b))
            .sum::<Real>()
            / jj
    };
    let mut pair_z2 = Vec::new();
    for (i, p) in fin.iter().enumerate() {
        for r in &fin[i + 1..] {
            let dd = p.d_sigma_pa - r.d_sigma_pa;
            if dd.abs() < MIN_SECANT_FRACTION * best.d_sigma_pa.abs() {
                let z = proj(p.masses.as_ref().unwrap(), r.masses.as_ref().unwrap()) - dd;
                pair_z2.push(0.5 * z * z);
            }
        }
    }
    if !pair_z2.is_empty() {
        return (
            Some((pair_z2.iter().sum::<Real>() / pair_z2.len() as Real).sqrt()),
            format!(
                "{} pairs of fine points closer than {:.0} % of d_sigma",
                pair_z2.len(),
                100.0 * MIN_SECANT_FRACTION
            ),
        );
    }
    let (lo, hi) = (
        q.d_sigma_pa.min(best.d_sigma_pa),
        q.d_sigma_pa.max(best.d_sigma_pa),
    );
    let w = MAX_SECANT_FRACTION * best.d_sigma_pa.abs();
    let z2: Vec<Real> = fin
        .iter()
        .filter(|p| p.d_sigma_pa != q.d_sigma_pa && p.d_sigma_pa != best.d_sigma_pa)
        .filter(|p| p.d_sigma_pa >= lo - w && p.d_sigma_pa <= hi + w)
        .map(|p| {
            let t = (p.d_sigma_pa - best.d_sigma_pa) / (q.d_sigma_pa - best.d_sigma_pa);
            let line: Vec<Real> = best
                .masses
                .as_ref()
                .unwrap()
                .iter()
                .zip(q.masses.as_ref().unwrap())
                .map(|(b, q)| b + t * (q - b))
                .collect();
            proj(p.masses.as_ref().unwrap(), &line).powi(2)
        })
        .collect();
    if z2.is_empty() {
        (None, String::new())
    } else {
        (
            Some((z2.iter().sum::<Real>() / z2.len() as Real).sqrt()),
            format!(
                "{} fine points' scatter about the secant (an upper estimate: it holds the \
                 curvature)",
                z2.len()
            ),
        )
    }
}
