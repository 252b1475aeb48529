//! The coarse level's surrogate: the curves interpolated in d_sigma per data time (monotone
//! cubic [FC80]), and the one-dimensional minimiser over it (a scan refined by Brent's method
//! [Brent73], argmin's `BrentOpt`), with the misfit helpers the levels share.

use crate::calibrate::FitError;
use crate::sph::Real;
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::brent::BrentOpt;

use super::LevelPoint;

/// The curves of a level as a function of d_sigma: a monotone cubic per data time.
pub(super) struct Surrogate {
    pub(super) d: Vec<Real>,
    /// masses[k][i]: the curve at d[k], data time i.
    masses: Vec<Vec<Real>>,
}

impl Surrogate {
    pub(super) fn new(points: &[LevelPoint]) -> Surrogate {
        let mut pts: Vec<(Real, &Vec<Real>)> = points
            .iter()
            .filter_map(|p| p.masses.as_ref().map(|m| (p.d_sigma_pa, m)))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        pts.dedup_by(|a, b| a.0 == b.0);
        Surrogate {
            d: pts.iter().map(|p| p.0).collect(),
            masses: pts.iter().map(|p| p.1.clone()).collect(),
        }
    }

    pub(super) fn range(&self) -> (Real, Real) {
        (self.d[0], self.d[self.d.len() - 1])
    }

    /// The curve at d (clamped to the range).
    pub(super) fn at(&self, d: Real) -> Vec<Real> {
        let n = self.masses[0].len();
        (0..n)
            .map(|i| {
                let y: Vec<Real> = self.masses.iter().map(|m| m[i]).collect();
                pchip(&self.d, &y, d)
            })
            .collect()
    }

    /// d(curve)/d(d_sigma) at d, by a centred difference of the interpolant.
    pub(super) fn slope(&self, d: Real) -> Vec<Real> {
        let (lo, hi) = self.range();
        let h = 1e-3 * (hi - lo);
        let (a, b) = ((d - h).max(lo), (d + h).min(hi));
        let (ca, cb) = (self.at(a), self.at(b));
        ca.iter().zip(&cb).map(|(x, y)| (y - x) / (b - a)).collect()
    }
}

/// Fritsch-Carlson monotone cubic Hermite interpolation of (x, y) at t (x increasing; t
/// clamped to [x_0, x_last]).
pub fn pchip(x: &[Real], y: &[Real], t: Real) -> Real {
    let n = x.len();
    if n == 1 {
        return y[0];
    }
    let t = t.clamp(x[0], x[n - 1]);
    let k = x.partition_point(|&v| v <= t).clamp(1, n - 1) - 1;
    let h: Vec<Real> = x.windows(2).map(|w| w[1] - w[0]).collect();
    let s: Vec<Real> = (0..n - 1).map(|j| (y[j + 1] - y[j]) / h[j]).collect();
    let slope = |j: usize| -> Real {
        if n == 2 {
            return s[0];
        }
        if j == 0 || j == n - 1 {
            // one-sided three-point end slope, kept monotone [FC80]
            let (s0, s1, h0, h1) = if j == 0 {
                (s[0], s[1], h[0], h[1])
            } else {
                (s[n - 2], s[n - 3], h[n - 2], h[n - 3])
            };
            let m = ((2.0 * h0 + h1) * s0 - h0 * s1) / (h0 + h1);
            if m.signum() != s0.signum() {
                0.0
            } else if s0.signum() != s1.signum() && m.abs() > 3.0 * s0.abs() {
                3.0 * s0
            } else {
                m
            }
        } else if s[j - 1] * s[j] <= 0.0 {
            0.0
        } else {
            // weighted harmonic mean (Fritsch-Butland form of [FC80])
            let (w1, w2) = (2.0 * h[j] + h[j - 1], h[j] + 2.0 * h[j - 1]);
            (w1 + w2) / (w1 / s[j - 1] + w2 / s[j])
        }
    };
    let (m0, m1) = (slope(k), slope(k + 1));
    let u = (t - x[k]) / h[k];
    let (u2, u3) = (u * u, u * u * u);
    (2.0 * u3 - 3.0 * u2 + 1.0) * y[k]
        + (u3 - 2.0 * u2 + u) * h[k] * m0
        + (-2.0 * u3 + 3.0 * u2) * y[k + 1]
        + (u3 - u2) * h[k] * m1
}

/// s / |J| with s^2 = SSR / (n - 1): the standard error for white residuals.
pub(super) fn white_se(j: &[Real], cost_kg: Real, n: usize) -> Real {
    let jj: Real = j.iter().map(|x| x * x).sum();
    let s2 = n as Real * cost_kg * cost_kg / (n.max(2) - 1) as Real;
    if jj > 0.0 {
        (s2 / jj).sqrt()
    } else {
        Real::INFINITY
    }
}

pub(super) fn rms_diff(a: &[Real], b: &[Real]) -> Real {
    let s: Real = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    (s / a.len().max(1) as Real).sqrt()
}

struct Cost1d<'f>(&'f dyn Fn(Real) -> Real);

impl CostFunction for Cost1d<'_> {
    type Param = Real;
    type Output = Real;
    fn cost(&self, d: &Real) -> Result<Real, argmin::core::Error> {
        Ok((self.0)(*d))
    }
}

/// The minimum of f over [lo, hi]: the best of a scan, refined by Brent's method in the scan
/// cell around it.
pub(super) fn minimise(f: &dyn Fn(Real) -> Real, lo: Real, hi: Real) -> Result<Real, FitError> {
    minimise_n(f, lo, hi, 200)
}

/// [`minimise`] with a scan of `scan` cells.
pub(super) fn minimise_n(
    f: &dyn Fn(Real) -> Real,
    lo: Real,
    hi: Real,
    scan: usize,
) -> Result<Real, FitError> {
    let scan_n = scan.max(2);
    let xs: Vec<Real> = (0..=scan_n)
        .map(|k| lo + (hi - lo) * k as Real / scan_n as Real)
        .collect();
    let fx: Vec<Real> = xs.iter().map(|&x| f(x)).collect();
    let k = (0..=scan_n)
        .min_by(|&i, &j| fx[i].total_cmp(&fx[j]))
        .unwrap_or(0);
    let (a, b) = (xs[k.saturating_sub(1)], xs[(k + 1).min(scan_n)]);
    let res = Executor::new(
        Cost1d(f),
        BrentOpt::new(a, b).set_tolerance(1e-8, 1e-6 * (hi - lo)),
    )
    .configure(|s| s.max_iters(100))
    .run()
    .map_err(|e| FitError::Optimiser(format!("Brent: {e:#}")))?;
    let x = *res.state().get_best_param().unwrap_or(&xs[k]);
    Ok(if f(x) <= fx[k] { x } else { xs[k] })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pchip_interpolates_exactly_and_stays_monotone() {
        let x = [0.0, 1.0, 2.0, 4.0];
        let y = [0.0, 1.0, 1.0, 5.0];
        for (xi, yi) in x.iter().zip(&y) {
            assert!((pchip(&x, &y, *xi) - yi).abs() < 1e-12);
        }
        // flat between the 2nd and 3rd point: no overshoot
        for k in 0..=20 {
            let t = 1.0 + k as Real / 20.0;
            let f = pchip(&x, &y, t);
            assert!((f - 1.0).abs() < 1e-12, "{t}: {f}");
        }
        // monotone data stay monotone
        let mut prev = -1.0;
        for k in 0..=80 {
            let f = pchip(&x, &y, 4.0 * k as Real / 80.0);
            assert!(f >= prev - 1e-12);
            prev = f;
        }
        // a line is reproduced
        let yl = [1.0, 3.0, 5.0, 9.0];
        assert!((pchip(&x, &yl, 3.0) - 7.0).abs() < 1e-12);
    }

    /// A fine model that is the coarse one at a linearly mapped d plus an offset: the mapping
    /// recovers the map and the fine optimum, and finds no jitter where there is none.

    #[test]
    fn minimise_finds_a_parabola_vertex() {
        let f = |d: Real| (d - 327.0).powi(2) + 1.0;
        let x = minimise(&f, 0.0, 825.0).unwrap();
        assert!((x - 327.0).abs() < 1e-2, "{x}");
    }
}
