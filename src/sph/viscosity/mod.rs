//! Viscosity integrators.
pub mod deferred_stress;
pub mod stress_divergence;
pub mod wall_slip;
pub mod weiler2018;
pub use stress_divergence::StressDivergence;
pub use weiler2018::Weiler2018;

use crate::sph::linsolve::{self, LinearSystem, Pcg, Stopping};
use crate::sph::setup::ViscosityParams;
use crate::sph::{Real, Vec3};
use rayon::prelude::*;

/// A viscous system (M + dt K) v = M v*, its residual measured relative to |M v*|.
struct Relative<'s, S> {
    sys: &'s mut S,
    bnorm: Real,
}

impl<S: LinearSystem<Vec3>> LinearSystem<Vec3> for Relative<'_, S> {
    fn apply(&mut self, x: &[Vec3], out: &mut [Vec3]) {
        self.sys.apply(x, out)
    }
    fn apply_dot(&mut self, x: &[Vec3], out: &mut [Vec3]) -> Real {
        self.sys.apply_dot(x, out)
    }
    fn precondition(&self, i: usize, r: Vec3) -> Vec3 {
        self.sys.precondition(i, r)
    }
    fn measure_term(&self, i: usize, r: Vec3) -> Real {
        self.sys.measure_term(i, r)
    }
    fn measure_finish(&self, sum: Real) -> Real {
        self.sys.measure_finish(sum) / self.bnorm
    }
    fn has_coarse(&self) -> bool {
        self.sys.has_coarse()
    }
    fn coarse(&mut self, r: &[Vec3]) {
        self.sys.coarse(r)
    }
    fn coarse_term(&self, i: usize) -> Vec3 {
        self.sys.coarse_term(i)
    }
}

/// The implicit velocity solve shared by both viscous operators: `sys` is (M + dt K) with
/// M = m I, `v` holds v* on entry and the solution on exit, `dv` last step's correction (the
/// warm start, x0 = v* + dv [Weiler2018, Sec. 4.3]) on entry and this step's on exit; `rhs` is
/// scratch. Returns (iterations, relative residual).
pub(crate) fn solve_velocity(
    sys: &mut impl LinearSystem<Vec3>,
    pcg: &mut Pcg<Vec3>,
    rhs: &mut Vec<Vec3>,
    mass: Real,
    params: &ViscosityParams,
    v: &mut [Vec3],
    dv: &mut [Vec3],
) -> (usize, Real) {
    let n = v.len();
    rhs.resize(n, Vec3::ZERO);
    // rhs = m v* (static walls add nothing); x0 = v* + dv_prev
    rhs.par_iter_mut()
        .zip(v.par_iter())
        .for_each(|(b, &vs)| *b = vs * mass);
    v.par_iter_mut()
        .zip(dv.par_iter())
        .for_each(|(x, &d)| *x += d);
    let bnorm = linsolve::dot(rhs, rhs).sqrt();
    if !(bnorm > 0.0) {
        v.par_iter_mut().for_each(|x| *x = Vec3::ZERO);
        dv.par_iter_mut().for_each(|x| *x = Vec3::ZERO);
        return (0, 0.0);
    }
    let stop = Stopping {
        tolerance: params.tolerance,
        min_iterations: 0,
        max_iterations: params.max_iterations,
    };
    let mut it = 0;
    let b: &[Vec3] = rhs;
    let res = pcg.solve(
        &mut Relative { sys, bnorm },
        v,
        false,
        |i, ax| b[i] - ax,
        &stop,
        &mut it,
    );
    // dv = v - v*  (v* = rhs / m)
    let inv_m = 1.0 / mass;
    dv.par_iter_mut()
        .zip(v.par_iter().zip(b.par_iter()))
        .for_each(|(d, (&x, &b))| *d = x - b * inv_m);
    (it, res)
}
