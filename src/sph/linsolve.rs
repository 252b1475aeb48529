//! The one preconditioned conjugate gradient of the solver, matrix-free, used by the pressure
//! solves (`pressure::dfsph`) and the implicit viscosity solves (`viscosity::weiler2018`,
//! `viscosity::stress_divergence`).
//!
//! # References
//! - [Saad2003] Y. Saad, Iterative Methods for Sparse Linear Systems, 2nd ed., SIAM (2003):
//!   Alg. 9.1 (preconditioned conjugate gradient).
//!
//! Every dot product is a chunk-ordered sum ([`reduce::sum`]), so the iterates are
//! bit-identical for any thread count.

use super::reduce;
use super::{Real, Vec3};
use rayon::prelude::*;
use std::ops::{Add, AddAssign, Mul, Sub, SubAssign};

/// A per-particle unknown: a scalar (pressure parameter) or a 3-vector (velocity).
pub trait Unknown:
    Copy
    + Default
    + Send
    + Sync
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Real, Output = Self>
    + AddAssign
    + SubAssign
{
    fn dot(self, other: Self) -> Real;
}

impl Unknown for Real {
    #[inline(always)]
    fn dot(self, other: Real) -> Real {
        self * other
    }
}

impl Unknown for Vec3 {
    #[inline(always)]
    fn dot(self, other: Vec3) -> Real {
        Vec3::dot(self, other)
    }
}

/// sum_i a_i . b_i, chunk-ordered.
#[inline(always)]
pub fn dot<T: Unknown>(a: &[T], b: &[T]) -> Real {
    reduce::sum(a.len(), |i| a[i].dot(b[i]))
}

/// A symmetric positive definite system A x = b, matrix-free.
pub trait LinearSystem<T: Unknown> {
    /// out = A x.
    fn apply(&mut self, x: &[T], out: &mut [T]);
    /// z = P^-1 r (the preconditioner).
    fn precondition(&self, r: &[T], z: &mut [T]);
    /// The convergence measure of a residual r (a relative norm, or a mean error).
    fn measure(&self, r: &[T]) -> Real;
}

/// When the iteration stops: `measure(r) <= tolerance` once at least `min_iterations` were
/// made, or `max_iterations` in all (counted across calls that share the counter).
#[derive(Clone, Copy, Debug)]
pub struct Stopping {
    pub tolerance: Real,
    pub min_iterations: usize,
    pub max_iterations: usize,
}

/// Workspace of the PCG: residual, preconditioned residual, direction, A times direction.
#[derive(Default)]
pub struct Pcg<T> {
    r: Vec<T>,
    z: Vec<T>,
    p: Vec<T>,
    ap: Vec<T>,
}

impl<T: Unknown> Pcg<T> {
    /// Improves `x` towards the solution of A x = b ([Saad2003] Alg. 9.1), with the residual
    /// r_i = `residual(i, (A x)_i)` (b_i - (A x)_i, or a variant the caller's system defines).
    /// `iterations` counts on from its value on entry. Returns the last residual measure.
    pub fn solve(
        &mut self,
        sys: &mut impl LinearSystem<T>,
        x: &mut [T],
        residual: impl Fn(usize, T) -> T + Sync,
        stop: &Stopping,
        iterations: &mut usize,
    ) -> Real {
        let n = x.len();
        for b in [&mut self.r, &mut self.z, &mut self.p, &mut self.ap] {
            b.resize(n, T::default());
        }
        sys.apply(x, &mut self.ap);
        let ap = &self.ap;
        self.r
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, r)| *r = residual(i, ap[i]));
        let mut res = sys.measure(&self.r);
        if !(res > stop.tolerance || *iterations < stop.min_iterations) {
            return res;
        }
        sys.precondition(&self.r, &mut self.z);
        self.p.copy_from_slice(&self.z);
        let mut rz = dot(&self.r, &self.z);
        while *iterations < stop.max_iterations {
            *iterations += 1;
            sys.apply(&self.p, &mut self.ap);
            let pap = dot(&self.p, &self.ap);
            if !(pap > 0.0) {
                break;
            }
            let alpha = rz / pap;
            x.par_iter_mut()
                .zip(self.p.par_iter())
                .for_each(|(x, &p)| *x += p * alpha);
            self.r
                .par_iter_mut()
                .zip(self.ap.par_iter())
                .for_each(|(r, &a)| *r -= a * alpha);
            res = sys.measure(&self.r);
            if res <= stop.tolerance && *iterations >= stop.min_iterations {
                break;
            }
            sys.precondition(&self.r, &mut self.z);
            let rz_new = dot(&self.r, &self.z);
            let beta = rz_new / rz;
            rz = rz_new;
            self.p
                .par_iter_mut()
                .zip(self.z.par_iter())
                .for_each(|(p, &z)| *p = z + *p * beta);
        }
        res
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tridiagonal SPD system (2 on the diagonal, -1 off it) with Jacobi preconditioning.
    struct Tri;
    impl LinearSystem<Real> for Tri {
        fn apply(&mut self, x: &[Real], out: &mut [Real]) {
            let n = x.len();
            for i in 0..n {
                let l = if i > 0 { x[i - 1] } else { 0.0 };
                let r = if i + 1 < n { x[i + 1] } else { 0.0 };
                out[i] = 2.0 * x[i] - l - r;
            }
        }
        fn precondition(&self, r: &[Real], z: &mut [Real]) {
            for (z, r) in z.iter_mut().zip(r) {
                *z = 0.5 * r;
            }
        }
        fn measure(&self, r: &[Real]) -> Real {
            dot(r, r).sqrt()
        }
    }

    #[test]
    fn solves_a_tridiagonal_system_in_n_iterations() {
        let n = 20;
        let b: Vec<Real> = (0..n).map(|i| (i as Real).sin()).collect();
        let mut x = vec![0.0; n];
        let mut it = 0;
        let stop = Stopping {
            tolerance: 1e-12,
            min_iterations: 0,
            max_iterations: 100,
        };
        let res = Pcg::default().solve(&mut Tri, &mut x, |i, ax| b[i] - ax, &stop, &mut it);
        assert!(res <= 1e-12 && it <= n, "{res} after {it}");
        let mut ax = vec![0.0; n];
        Tri.apply(&x, &mut ax);
        for i in 0..n {
            assert!((ax[i] - b[i]).abs() < 1e-10);
        }
    }
}
