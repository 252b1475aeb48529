//! Viscosity integrators.
pub mod deferred_stress;
mod lanes;
pub mod stress_divergence;
pub mod wall_slip;
pub mod weiler2018;
pub use stress_divergence::StressDivergence;
pub use weiler2018::Weiler2018;

use crate::sph::linsolve::{self, LinearSystem, Pcg, Stopping};
use crate::sph::neighbors::{ChunkPairs, Hood, PairList};
use crate::sph::reduce::CHUNK;
use crate::sph::setup::ViscosityParams;
use crate::sph::{Real, Sym3, Vec3};
use rayon::prelude::*;
use wall_slip::SlipBlock;

/// Wall velocity seen by the viscous term: a static dummy particle stands for the mirror image
/// of the fluid particle, v_b = -v_i [Adami2012, Eq. 22 with v_w = 0], so v_i - v_b = 2 v_i
/// and the no-slip plane lies on the wall surface (with v_b = 0 it would lie on the first
/// dummy layer, half a spacing inside the wall).
const WALL_MIRROR: Real = 2.0;

/// Inputs of one implicit viscosity solve: what the [Weiler2018] Laplacian reads, and with the
/// strain-rate operator what the stress divergence reads
/// ([`stress_divergence::StressSystem`]).
pub struct ViscousSystem<'a> {
    pub hood: Hood<'a>,
    pub mass: Real,
    pub density: &'a [Real],
    pub viscosity: &'a [Real],
    pub smoothing_length: Real,
    pub dt: Real,
    /// Multiplier of the Laplacian from [`weiler2018::lattice_correction`] (1 = plain
    /// [Weiler2018]).
    pub correction: Real,
    /// Wall-slip blocks per particle ([`wall_slip::drag_blocks`]); empty for no-slip
    /// walls. Where given, the wall block keeps the no-slip term's normal-normal part (so the
    /// wall still resists motion into it) and replaces its tangential part by the slip drag.
    pub wall_drag: &'a [SlipBlock],
    /// The fluid positions (the coarse aggregates of the two-level preconditioner).
    pub positions: &'a [Vec3],
    /// The particle spacing, m (the coarse aggregates' size).
    pub spacing: Real,
}

/// The pair coefficients of the [Weiler2018] Laplacian on a [`ViscousSystem`] (see the
/// `weiler2018` module doc), dt included: k_ij of a fluid pair and k_ib of a mirrored wall
/// particle, both >= 0 (gf < 0).
#[derive(Clone, Copy)]
struct LaplacianCoefficients<'a> {
    /// 2(d+2) dt [Weiler2018, Eq. 7], lattice-corrected (times the weight of [`Self::weighted`]).
    c: Real,
    /// 0.01 h^2, m^2.
    eps: Real,
    mass: Real,
    density: &'a [Real],
    viscosity: &'a [Real],
    boundary_volume: &'a [Real],
    /// Viscosity towards walls over the particle's own (`ViscosityParams::boundary_factor`).
    boundary_factor: Real,
}

impl<'a> LaplacianCoefficients<'a> {
    fn new(sys: &ViscousSystem<'a>, params: &ViscosityParams) -> Self {
        LaplacianCoefficients {
            c: 10.0 * sys.dt * sys.correction,
            eps: 0.01 * sys.smoothing_length * sys.smoothing_length,
            mass: sys.mass,
            density: sys.density,
            viscosity: sys.viscosity,
            boundary_volume: sys.hood.boundary_volume,
            boundary_factor: params.boundary_factor,
        }
    }

    /// The coefficients times `w` (the stress divergence's stabilising fraction f).
    fn weighted(self, w: Real) -> Self {
        LaplacianCoefficients {
            c: self.c * w,
            ..self
        }
    }

    /// k_ij = -c mu_ij m^2 gf_ij / (rho_i rho_j (|x_ij|^2 + eps)), mu_ij = (mu_i + mu_j)/2.
    #[inline(always)]
    fn fluid(&self, i: usize, j: usize, x: Vec3, gf: Real) -> Real {
        let (m, rho, mu) = (self.mass, self.density, self.viscosity);
        -self.c * 0.5 * (mu[i] + mu[j]) * m * m * gf / (rho[i] * rho[j] * (x.norm2() + self.eps))
    }

    /// k_ib = -c 2 mu_b m V_b gf_ib / (rho_i (|x_ib|^2 + eps)), mu_b = boundary_factor mu_i
    /// (the mirrored wall velocity, [`WALL_MIRROR`]).
    #[inline(always)]
    fn wall(&self, i: usize, b: usize, x: Vec3, gf: Real) -> Real {
        let (m, rho, mu) = (self.mass, self.density, self.viscosity);
        -self.c * WALL_MIRROR * self.boundary_factor * mu[i] * m * self.boundary_volume[b] * gf
            / (rho[i] * (x.norm2() + self.eps))
    }
}

/// A block of the block-Jacobi preconditioner: the inverse of the diagonal block `d`, or of
/// the mass term alone, 1/m I, where `d` is singular.
fn block_inverse(d: Sym3, m: Real) -> Sym3 {
    d.inverse()
        .unwrap_or(Sym3([1.0 / m, 1.0 / m, 1.0 / m, 0.0, 0.0, 0.0]))
}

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

/// out_i = `row(i, the fluid pairs of i)` for every particle, and x . out summed in chunk order
/// as [`linsolve::dot`] sums it, in the same parallel pass: both operators' last pass.
fn apply_rows(
    fluid: &PairList,
    x: &[Vec3],
    out: &mut [Vec3],
    row: impl Fn(usize, ChunkPairs<'_>) -> Vec3 + Sync,
) -> Real {
    let parts: Vec<Real> = out
        .par_chunks_mut(CHUNK)
        .zip(fluid.chunks.par_iter())
        .enumerate()
        .map(|(c, (oc, pairs))| {
            let base = c * CHUNK;
            let mut s = 0.0;
            for (l, o) in oc.iter_mut().enumerate() {
                let i = base + l;
                let range = pairs.range(l);
                *o = row(
                    i,
                    ChunkPairs {
                        chunk: c,
                        pairs,
                        range,
                    },
                );
                s += x[i].dot(*o);
            }
            s
        })
        .collect();
    parts.iter().sum()
}

/// `acc` plus the Laplacian's fluid pair terms of particle i applied to x, sum_j k_ij x_ij
/// (x_ij . (x_i - x_j)), over its pairs `p`; `kf` the coefficients of its chunk. (The
/// [Weiler2018] operator sums the same terms in the lanes of [`lanes`].)
#[inline(always)]
fn add_laplacian_pairs(
    mut acc: Vec3,
    x: &[Vec3],
    i: usize,
    p: &ChunkPairs<'_>,
    kf: &[Real],
) -> Vec3 {
    let fc = p.pairs;
    for q in p.range.clone() {
        let r = fc.x[q];
        acc += r * (kf[q] * r.dot(x[i] - x[fc.j[q] as usize]));
    }
    acc
}

/// The implicit velocity solve shared by both viscous operators, with its scratch (the PCG's
/// and the right-hand side), reused across steps.
#[derive(Default)]
pub struct VelocitySolver {
    pcg: Pcg<Vec3>,
    rhs: Vec<Vec3>,
}

impl VelocitySolver {
    /// Solves (M + dt K) v = M v* for the new velocity, `sys` the assembled (M + dt K) with
    /// M = m I ([`Weiler2018::system`], [`StressDivergence::system`]): `v` holds v* on entry and
    /// the solution on exit, `dv` last step's correction (the warm start, x0 = v* + dv
    /// [Weiler2018, Sec. 4.3]) on entry and this step's on exit. Returns (iterations, relative
    /// residual).
    pub fn solve(
        &mut self,
        sys: &mut impl LinearSystem<Vec3>,
        mass: Real,
        params: &ViscosityParams,
        v: &mut [Vec3],
        dv: &mut [Vec3],
    ) -> (usize, Real) {
        let (pcg, rhs) = (&mut self.pcg, &mut self.rhs);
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
}
