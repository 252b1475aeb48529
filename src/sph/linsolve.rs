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

use super::reduce::{self, CHUNK};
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

/// A symmetric positive definite system A x = b, matrix-free, with an elementwise (Jacobi or
/// block-Jacobi) preconditioner and a residual measure that is a function of one sum over the
/// particles, so that the PCG can fuse them into its vector updates.
pub trait LinearSystem<T: Unknown>: Sync {
    /// out = A x.
    fn apply(&mut self, x: &[T], out: &mut [T]);
    /// out = A x, returning x . (A x) as the chunk-ordered sum of [`dot`] (bit-identical to
    /// `apply` then `dot`). Systems whose last pass runs over the [`reduce::CHUNK`] chunks
    /// override it to take the dot product in that pass.
    fn apply_dot(&mut self, x: &[T], out: &mut [T]) -> Real {
        self.apply(x, out);
        dot(x, out)
    }
    /// (P^-1 r)_i for the residual r_i of particle i (the preconditioner).
    fn precondition(&self, i: usize, r: T) -> T;
    /// Particle i's term of the convergence measure (see [`LinearSystem::measure`]); default
    /// r_i . r_i, of the 2-norm.
    fn measure_term(&self, _i: usize, r: T) -> Real {
        r.dot(r)
    }
    /// The convergence measure from the chunk-ordered sum of the terms; default the 2-norm
    /// (a caller that wants it relative divides by |b|_2).
    fn measure_finish(&self, sum: Real) -> Real {
        sum.sqrt()
    }
    /// The convergence measure of a residual r (a relative norm, or a mean error):
    /// `measure_finish(sum_i measure_term(i, r_i))`.
    fn measure(&self, r: &[T]) -> Real {
        self.measure_finish(reduce::sum(r.len(), |i| self.measure_term(i, r[i])))
    }
    /// Whether the preconditioner has a global (coarse-grid) part, [`LinearSystem::coarse`].
    fn has_coarse(&self) -> bool {
        false
    }
    /// The global part of an additive preconditioner: computes the coarse correction of the
    /// residual `r` (see [`crate::sph::coarse`]); the PCG then takes z_i =
    /// `coarse_term(i)` + `precondition(i, r_i)`.
    fn coarse(&mut self, _r: &[T]) {}
    /// Particle i's coarse correction from the last [`LinearSystem::coarse`].
    fn coarse_term(&self, _i: usize) -> T {
        T::default()
    }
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
    /// `x_is_zero` says that x is +0 everywhere on entry and A 0 is +0 (no NaN in the
    /// operator): the first product is then skipped, r_i = `residual(i, 0)`, the same bits.
    pub fn solve(
        &mut self,
        sys: &mut impl LinearSystem<T>,
        x: &mut [T],
        x_is_zero: bool,
        residual: impl Fn(usize, T) -> T + Sync,
        stop: &Stopping,
        iterations: &mut usize,
    ) -> Real {
        let n = x.len();
        for b in [&mut self.r, &mut self.z, &mut self.p, &mut self.ap] {
            b.resize(n, T::default());
        }
        // Three parallel regions an iteration: A p with p . A p; x, r, the measure, z and
        // r . z in one pass; p. Every sum is chunk-ordered as in [`reduce::sum`], so the
        // iterates are those of the unfused loop, bit for bit.
        if !x_is_zero {
            sys.apply(x, &mut self.ap);
        }
        let coarse = sys.has_coarse();
        let (m, rz0) = self.start(sys, x_is_zero, coarse, &residual);
        let mut res = sys.measure_finish(m);
        if !(res > stop.tolerance || *iterations < stop.min_iterations) {
            return res;
        }
        let mut rz = if coarse {
            let rz = self.precondition_coarse(sys);
            self.p
                .par_iter_mut()
                .zip(self.z.par_iter())
                .for_each(|(p, &z)| *p = z);
            rz
        } else {
            rz0
        };
        while *iterations < stop.max_iterations {
            *iterations += 1;
            let pap = sys.apply_dot(&self.p, &mut self.ap);
            if !(pap > 0.0) {
                break;
            }
            let alpha = rz / pap;
            let (m, rz_new) = self.update(sys, x, alpha, coarse);
            res = sys.measure_finish(m);
            if res <= stop.tolerance && *iterations >= stop.min_iterations {
                break;
            }
            let rz_new = if coarse {
                self.precondition_coarse(sys)
            } else {
                rz_new
            };
            let beta = rz_new / rz;
            rz = rz_new;
            self.next_direction(beta);
        }
        res
    }

    /// The first pass: r = residual(i, A x) (A x = 0 when `x_is_zero`), the measure's sum, and
    /// (without a coarse level) z = p = M r with r . z.
    fn start(
        &mut self,
        sys: &impl LinearSystem<T>,
        x_is_zero: bool,
        coarse: bool,
        residual: &(impl Fn(usize, T) -> T + Sync),
    ) -> (Real, Real) {
        {
            let ap = &self.ap;
            fused_sums(
                self.r
                    .par_chunks_mut(CHUNK)
                    .zip(self.z.par_chunks_mut(CHUNK))
                    .zip(self.p.par_chunks_mut(CHUNK))
                    .enumerate()
                    .map(|(c, ((rc, zc), pc))| {
                        let base = c * CHUNK;
                        let (mut sm, mut sz) = (0.0, 0.0);
                        for l in 0..rc.len() {
                            let i = base + l;
                            let ax = if x_is_zero { T::default() } else { ap[i] };
                            let r = residual(i, ax);
                            rc[l] = r;
                            sm += sys.measure_term(i, r);
                            if !coarse {
                                let z = sys.precondition(i, r);
                                zc[l] = z;
                                pc[l] = z;
                                sz += r.dot(z);
                            }
                        }
                        (sm, sz)
                    }),
            )
        }
    }

    /// One fused pass: x += alpha p, r -= alpha A p, the measure's sum, and (without a coarse
    /// level) z = M r with r . z.
    fn update(
        &mut self,
        sys: &impl LinearSystem<T>,
        x: &mut [T],
        alpha: Real,
        coarse: bool,
    ) -> (Real, Real) {
        {
            let (p, ap) = (&self.p, &self.ap);
            fused_sums(
                x.par_chunks_mut(CHUNK)
                    .zip(self.r.par_chunks_mut(CHUNK))
                    .zip(self.z.par_chunks_mut(CHUNK))
                    .enumerate()
                    .map(|(c, ((xc, rc), zc))| {
                        let base = c * CHUNK;
                        let (mut sm, mut sz) = (0.0, 0.0);
                        for l in 0..rc.len() {
                            let i = base + l;
                            xc[l] += p[i] * alpha;
                            rc[l] -= ap[i] * alpha;
                            let r = rc[l];
                            sm += sys.measure_term(i, r);
                            // z and r . z are wasted on the last iteration only.
                            if !coarse {
                                let z = sys.precondition(i, r);
                                zc[l] = z;
                                sz += r.dot(z);
                            }
                        }
                        (sm, sz)
                    }),
            )
        }
    }

    /// p = z + beta p.
    fn next_direction(&mut self, beta: Real) {
        self.p
            .par_iter_mut()
            .zip(self.z.par_iter())
            .for_each(|(p, &z)| *p = z + *p * beta);
    }

    /// z = coarse(r) + the pointwise preconditioner of r; returns r . z (chunk-ordered).
    fn precondition_coarse(&mut self, sys: &mut impl LinearSystem<T>) -> Real {
        sys.coarse(&self.r);
        let (sys, r) = (&*sys, &self.r);
        let parts: Vec<Real> = self
            .z
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(c, zc)| {
                let base = c * CHUNK;
                let mut s = 0.0;
                for (l, z) in zc.iter_mut().enumerate() {
                    let i = base + l;
                    *z = sys.coarse_term(i) + sys.precondition(i, r[i]);
                    s += r[i].dot(*z);
                }
                s
            })
            .collect();
        parts.iter().sum()
    }
}

/// The two chunk-ordered sums of per-chunk partials (summed as [`reduce::sum`] sums them).
fn fused_sums(parts: impl IndexedParallelIterator<Item = (Real, Real)>) -> (Real, Real) {
    let parts: Vec<(Real, Real)> = parts.collect();
    let a: Vec<Real> = parts.iter().map(|p| p.0).collect();
    let b: Vec<Real> = parts.iter().map(|p| p.1).collect();
    (a.iter().sum(), b.iter().sum())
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
        fn precondition(&self, _: usize, r: Real) -> Real {
            0.5 * r
        }
        fn measure_term(&self, _: usize, r: Real) -> Real {
            r * r
        }
        fn measure_finish(&self, sum: Real) -> Real {
            sum.sqrt()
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
        let res = Pcg::default().solve(&mut Tri, &mut x, false, |i, ax| b[i] - ax, &stop, &mut it);
        assert!(res <= 1e-12 && it <= n, "{res} after {it}");
        let mut ax = vec![0.0; n];
        Tri.apply(&x, &mut ax);
        for i in 0..n {
            assert!((ax[i] - b[i]).abs() < 1e-10);
        }
    }
}
