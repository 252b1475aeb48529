//! Smoothing kernels.
//!
//! # References
//! - [Li2019] Li et al., Constr. Build. Mater. 198 (2019) 379-389, Eq. 2.
//! - [Monaghan1992] J.J. Monaghan, Smoothed particle hydrodynamics, ARAA 30 (1992).

use super::Real;
use std::f64::consts::PI;

/// Cubic spline kernel (Eq. 2 [Li2019]) in 3D: alpha_d = 1/(pi h^3), support radius 2h.
///
/// A value holding its constants; there is no global radius.
#[derive(Clone, Copy, Debug)]
pub struct CubicSpline {
    smoothing_length: Real,
    inv_h: Real,
    alpha: Real,
    support_radius: Real,
    support_radius2: Real,
}

impl CubicSpline {
    /// `smoothing_length` h in m (support radius is 2h).
    pub fn new(smoothing_length: Real) -> Self {
        let h = smoothing_length;
        CubicSpline {
            smoothing_length: h,
            inv_h: 1.0 / h,
            alpha: 1.0 / (PI * h * h * h),
            support_radius: 2.0 * h,
            support_radius2: 4.0 * h * h,
        }
    }
    pub fn smoothing_length(&self) -> Real {
        self.smoothing_length
    }
    pub fn support_radius(&self) -> Real {
        self.support_radius
    }
    pub fn support_radius2(&self) -> Real {
        self.support_radius2
    }
    /// W(r) in 1/m^3.
    #[inline(always)]
    pub fn w(&self, r: Real) -> Real {
        let q = r * self.inv_h;
        if q < 1.0 {
            self.alpha * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
        } else if q < 2.0 {
            let t = 2.0 - q;
            self.alpha * 0.25 * t * t * t
        } else {
            0.0
        }
    }
    /// (dW/dr)/r in 1/m^5, so that grad W(x_ij) = grad_factor(r) * x_ij. Finite at r = 0.
    #[inline(always)]
    pub fn grad_factor(&self, r: Real) -> Real {
        let q = r * self.inv_h;
        let c = self.alpha * self.inv_h * self.inv_h;
        if q < 1.0 {
            // dW/dr = alpha/h (-3q + 9/4 q^2); divided by r = q h
            c * (-3.0 + 2.25 * q)
        } else if q < 2.0 {
            let t = 2.0 - q;
            -c * 0.75 * t * t / q
        } else {
            0.0
        }
    }
    /// W and (dW/dr)/r together.
    #[inline(always)]
    pub fn w_and_grad_factor(&self, r: Real) -> (Real, Real) {
        (self.w(r), self.grad_factor(r))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sum of W V and grad W V over a lattice: 1 and 0 (kernel invariants).
    #[test]
    fn lattice_partition_of_unity() {
        for ratio in [1.0, 1.2, 1.3, 1.5] {
            let dx = 0.01;
            let k = CubicSpline::new(ratio * dx);
            let n = 4i32;
            let (mut s, mut g) = (0.0, [0.0; 3]);
            for i in -n..=n {
                for j in -n..=n {
                    for l in -n..=n {
                        let x = [
                            i as Real * dx + 0.0013,
                            j as Real * dx - 0.0021,
                            l as Real * dx,
                        ];
                        let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
                        s += k.w(r) * dx * dx * dx;
                        for d in 0..3 {
                            g[d] += k.grad_factor(r) * x[d] * dx * dx * dx;
                        }
                    }
                }
            }
            assert!((s - 1.0).abs() < 0.02, "h/dx {ratio}: sum W V = {s}");
            for gd in g {
                assert!(gd.abs() * dx < 0.02, "h/dx {ratio}: grad sum {gd}");
            }
        }
    }

    #[test]
    fn gradient_matches_finite_difference() {
        let k = CubicSpline::new(0.013);
        for r in [0.001, 0.005, 0.0129, 0.0131, 0.02, 0.0259] {
            let e = 1e-7;
            let fd = (k.w(r + e) - k.w(r - e)) / (2.0 * e);
            let an = k.grad_factor(r) * r;
            assert!(
                (fd - an).abs() < 1e-5 * an.abs().max(1.0),
                "r {r}: {fd} vs {an}"
            );
        }
        assert!(k.w(0.026) < 1e-30);
        assert_eq!(k.grad_factor(0.0261), 0.0);
    }

    #[test]
    fn normalised_in_continuum() {
        // integral of W over the ball, by radial quadrature: 4 pi int r^2 W dr = 1
        let k = CubicSpline::new(1.0);
        let n = 200_000;
        let dr = 2.0 / n as Real;
        let s: Real = (0..n)
            .map(|i| {
                let r = (i as Real + 0.5) * dr;
                4.0 * PI * r * r * k.w(r) * dr
            })
            .sum();
        assert!((s - 1.0).abs() < 1e-6, "{s}");
    }
}
