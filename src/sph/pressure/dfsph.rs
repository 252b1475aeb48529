//! Divergence-free SPH [BK17], with the two pressure systems solved by conjugate gradient.
//!
//! # References
//! - [BK17] J. Bender, D. Koschier, Divergence-free SPH for incompressible and viscous fluids,
//!   IEEE TVCG 23(3) (2017): Alg. 2 (constant density solver), Alg. 3 (divergence-free solver),
//!   Eq. 8 (the factor alpha_i, here the Jacobi preconditioner).
//! - [Adami2012] S. Adami, X.Y. Hu, N.A. Adams, A generalized wall boundary condition for SPH,
//!   JCP 231 (2012): dummy particles filling the wall, mirrored pressure (see WALL_MIRROR).
//!
//! Notation: densities are normalised (rho/rho0); V = m/rho0 is the rest volume of a fluid
//! particle. With the divergence operator B, (Bu)_i = sum_j V (u_i - u_j).gradW_ij
//! plus c sum_b V_b u_i.gradW_ib (the SPH continuity equation, Eq. 4 [Li2019]), its adjoint
//! (B^T k)_i = sum_j V (k_i + k_j) gradW_ij + c sum_b V_b k_i gradW_ib is the symmetric pressure
//! gradient, and a pressure parameter kappa (m^2/s^2, p_i = kappa_i rho_i^2/rho0) changes the
//! velocity by dv = -dt B^T kappa. Both solvers ask dt^2 B B^T kappa = residual on an active set
//! of particles (kappa = 0 elsewhere, so the free surface never pulls).
//!
//! Deviation from [BK17]: BK17 iterate with Jacobi (kappa_i = residual_i alpha_i / dt^2). For
//! the cubic spline the Jacobi iteration matrix of B B^T has spectral radius above 1 (about 1.8
//! at h = dx and 3.9 at h = 1.3 dx on a lattice, by Fourier analysis), so Jacobi diverges on
//! high-frequency modes; the symmetric positive definite system is solved here by CG with the
//! BK17 factor as Jacobi preconditioner, which converges for any h/dx.

use super::{Hood, PressureMethod, Stage};
use crate::sph::boundary::{along_normal, NormalSpan};
use crate::sph::fluid::{Fluid, ScalarWarm};
use crate::sph::linsolve::{LinearSystem, Pcg, Stopping};
use crate::sph::neighbors::PairList;
use crate::sph::reduce::{self, CHUNK};
use crate::sph::setup::DfsphParams;
use crate::sph::{Real, Vec3};
use rayon::prelude::*;

/// Normalised density below which a particle counts as at the free surface: it enters the
/// density solve only when compressed and never the divergence solve. Assumption, after
/// SPlisHSPlasH's neighbour-count rule.
const SURFACE_DENSITY: Real = 0.95;

/// Weight of a boundary neighbour in B and B^T: 2 treats the wall as a mirror of the fluid
/// particle (pressure kappa_b = kappa_i and normal velocity -v_i, after Adami et al. 2012), so
/// walls carry the full hydrostatic load with no penetration; the same weight in B and B^T
/// keeps the system symmetric. (SPlisHSPlasH's Akinci 2012 coupling uses 1 with single-layer
/// volumes; with volume-filling dummy particles 1 lets the bottom layer sink into the wall.)
pub const WALL_MIRROR: Real = 2.0;

/// Tikhonov regularisation of the pressure systems: (dt^2 B B^T + eps diag) kappa = residual.
/// B B^T has near-null high-frequency modes (checkerboards a uniform-density lattice cannot
/// see); where every particle is active (a closed, periodic channel) CG otherwise pumps those
/// modes and the solve injects spurious momentum at corrugated walls. eps acts like a slight
/// compressibility: a resting column keeps a compression of about eps x (its density error
/// tolerance scale), 0.06 % at eps = 0.01. Penalising only the change from the warm start
/// was tried and lets the modes drift again. Assumption of calib.
const REGULARISATION: Real = 0.01;

/// Rounds of active-set update (a particle compressed by the correction joins the set).
const ACTIVE_ROUNDS: usize = 3;

/// The DFSPH pressure method: its parameters, warm starts (registered in the fluid, so the
/// neighbour sort and the outlets move them) and scratch.
pub struct Dfsph {
    params: DfsphParams,
    /// kappa of the density solver and kappa_v of the divergence solver, m^2/s^2.
    kappa: ScalarWarm,
    kappa_v: ScalarWarm,
    /// dt the divergence solver of this step used, s (0 if it did not run).
    divergence_dt: Real,
    /// Weight of kappa_v in the pressure of this step (dt_v / dt; 0 without the divergence
    /// solve).
    kappa_v_weight: Real,
    /// 1 / (|sum_j V gradW_ij + sum_b V_b gradW_ib|^2 + sum_j |V gradW_ij|^2), m^2 ([BK17] Eq. 8
    /// up to rho^2): the inverse diagonal of B B^T.
    factor: Vec<Real>,
    /// sum_b V_b gradW_ib per particle, 1/m (this step's, from `compute_factors`).
    wall_grad: Vec<Vec3>,
    active: Vec<bool>,
    rate: Vec<Real>,
    res: Vec<Real>,
    /// The residual of the uncorrected velocity (the start of every round; kept, not summed
    /// again).
    res0: Vec<Real>,
    u: Vec<Vec3>,
    dv: Vec<Vec3>,
    pcg: Pcg<Real>,
    /// Scratch of a coupling pass: the residual of the velocity the viscosity left.
    saved: Vec<Real>,
    /// This step's viscous (Cahouet-Chabard) part of kappa, summed over its coupling passes:
    /// their solves regularise kappa towards it, not towards 0 (`regularise_to_viscous`).
    kappa_visc: Vec<Real>,
    regularise_to_viscous: bool,
    /// The last coupling pass's velocity the viscosity left, its kappa and its density error
    /// (the error infinite at a step's start): a pass that leaves a larger error is undone.
    pass_v: Vec<Vec3>,
    pass_kappa: Vec<Real>,
    pass_error: Real,
    /// Zeros (a warm start that presses nobody), for the coupling check's active set.
    zeros: Vec<Real>,
}

/// Outcome of one solve.
#[derive(Clone, Copy, Debug, Default)]
pub struct SolveStats {
    pub iterations: usize,
    /// Final average error: relative density error (density solver) or predicted relative
    /// density change per step (divergence solver), over all particles.
    pub error: Real,
    /// A coupling pass's correction found the velocity within the tolerance already and left
    /// it as it was (`DfsphParams::coupling_viscous_weight`: the coupling has converged).
    pub skipped: bool,
}

/// Which of the two solvers.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    /// The constant-density solver ([BK17] Alg. 2): corrects `v` so that the density predicted
    /// at the end of the step is rho0 (kappa warm-started).
    Density,
    /// The divergence-free solver ([BK17] Alg. 3): corrects `v` so that the density does not
    /// change at interior particles (kappa_v from zero).
    Divergence,
}

impl Dfsph {
    /// The factors ([BK17] Eq. 8) and each particle's wall sum sum_b V_b gradW_ib, which
    /// [`Dfsph::grad`] reads in every iteration of this step's solves instead of summing it
    /// again (the same sum in the same order, so the same bits).
    pub fn compute_factors(&mut self, hood: &Hood<'_>, volume: Real) {
        let n = hood.fluid.chunks.iter().map(|c| c.offsets.len() - 1).sum();
        self.factor.resize(n, 0.0);
        self.wall_grad.resize(n, Vec3::ZERO);
        let bv = hood.boundary_volume;
        let normals = if self.params.wall_normal_projection {
            hood.boundary_normal
        } else {
            &[]
        };
        let span_rule = self.params.wall_projection_span;
        self.factor
            .par_chunks_mut(CHUNK)
            .zip(self.wall_grad.par_chunks_mut(CHUNK))
            .zip(
                hood.fluid
                    .chunks
                    .par_iter()
                    .zip(hood.boundary.chunks.par_iter()),
            )
            .for_each(|((fo, wo), (fc, bc))| {
                for (l, (fslot, wslot)) in fo.iter_mut().zip(wo.iter_mut()).enumerate() {
                    let (nf, nb) = (fc.nbrs(l), bc.nbrs(l));
                    let mut g = Vec3::ZERO;
                    let mut s2 = 0.0;
                    for k in 0..nf.len() {
                        let gw = nf.x[k] * (volume * nf.gf[k]);
                        g += gw;
                        s2 += gw.norm2();
                    }
                    let mut gb = Vec3::ZERO;
                    if normals.is_empty() {
                        for k in 0..nb.len() {
                            gb += nb.x[k] * (bv[nb.j[k] as usize] * nb.gf[k]);
                        }
                    } else if span_rule {
                        // the sum's part in the span of the walls' normals
                        let mut span = NormalSpan::default();
                        for k in 0..nb.len() {
                            let b = nb.j[k] as usize;
                            gb += nb.x[k] * (bv[b] * nb.gf[k]);
                            span.add(normals[b]);
                        }
                        gb = span.project(gb);
                    } else {
                        // each term along its wall's normal (where known)
                        for k in 0..nb.len() {
                            let b = nb.j[k] as usize;
                            gb += along_normal(normals[b], nb.x[k] * (bv[b] * nb.gf[k]));
                        }
                    }
                    *wslot = gb;
                    // (B B^T)_ii = |g_f + c g_b|^2 + sum_j |V gradW_ij|^2
                    g += gb * WALL_MIRROR;
                    let d = s2 + g.norm2();
                    *fslot = if d > 1e-9 * volume.powf(-2.0 / 3.0) {
                        1.0 / d
                    } else {
                        0.0
                    };
                }
            });
    }

    /// out = B^T k (per particle, m^2/s^2 per m: an acceleration per unit dt); `wall_grad` is
    /// [`Dfsph::compute_factors`]' sum_b V_b gradW_ib per particle.
    fn grad(hood: &Hood<'_>, wall_grad: &[Vec3], k: &[Real], volume: Real, out: &mut [Vec3]) {
        PairList::gather2(out, hood.fluid, hood.boundary, |i, nf, _| {
            let ki = k[i];
            let mut a = Vec3::ZERO;
            for l in 0..nf.len() {
                a += nf.x[l] * ((ki + k[nf.j[l] as usize]) * volume * nf.gf[l]);
            }
            if ki != 0.0 {
                a += wall_grad[i] * (ki * WALL_MIRROR);
            }
            a
        });
    }

    /// out = B u (rate of normalised density change, 1/s).
    fn div(
        hood: &Hood<'_>,
        wall_grad: Option<&[Vec3]>,
        u: &[Vec3],
        volume: Real,
        out: &mut [Real],
    ) {
        let bv = hood.boundary_volume;
        PairList::gather2(out, hood.fluid, hood.boundary, |i, nf, nb| {
            let ui = u[i];
            let mut s = 0.0;
            for l in 0..nf.len() {
                s += volume * nf.gf[l] * nf.x[l].dot(ui - u[nf.j[l] as usize]);
            }
            match wall_grad {
                // the projected wall sums of `compute_factors`
                Some(wg) => s + WALL_MIRROR * wg[i].dot(ui),
                None => {
                    for l in 0..nb.len() {
                        s += WALL_MIRROR * bv[nb.j[l] as usize] * nb.gf[l] * nb.x[l].dot(ui);
                    }
                    s
                }
            }
        });
    }

    /// Residual of the current velocity: rho*_i - 1 (density) or dt (B v)_i (divergence).
    fn residual(
        &mut self,
        kind: Kind,
        hood: &Hood<'_>,
        v: &[Vec3],
        density: &[Real],
        dt: Real,
        volume: Real,
    ) {
        let n = v.len();
        self.rate.resize(n, 0.0);
        self.res.resize(n, 0.0);
        let wg = self
            .params
            .wall_normal_projection
            .then_some(self.wall_grad.as_slice());
        Self::div(hood, wg, v, volume, &mut self.rate);
        let rate = &self.rate;
        self.res.par_iter_mut().enumerate().for_each(|(i, r)| {
            *r = match kind {
                Kind::Density => density[i] + dt * rate[i] - 1.0,
                Kind::Divergence => dt * rate[i],
            }
        });
    }

    fn error(&self, kind: Kind, density: &[Real]) -> Real {
        let (res, act) = (&self.res, &self.active);
        let n = res.len();
        reduce::sum(n, |i| {
            if act[i] {
                res[i].abs()
            } else if kind == Kind::Density || density[i] >= SURFACE_DENSITY {
                res[i].max(0.0)
            } else {
                0.0
            }
        }) / n.max(1) as Real
    }

    /// Whether the density solve keeps kappa >= 0 (`DfsphParams::density_clamp`; only
    /// without `density_tension`).
    fn clamps(&self, kind: Kind) -> bool {
        kind == Kind::Density && self.params.density_clamp && !self.params.density_tension
    }

    /// The initial active set: a compressed particle, or (with `density_tension`) any
    /// interior one, so the bulk may also carry tension, or (with `density_clamp`, the
    /// default) one that ended the last step with kappa > 0 (`warm`, the warm start): the
    /// pressure field moves little in a step, so most of the set is known before the solve,
    /// as SPlisHSPlasH's warm start everywhere knows it. Never a free-surface particle that is
    /// neither compressed nor pressed last step.
    fn initial_active(&mut self, kind: Kind, density: &[Real], time: Real, warm: &[Real]) {
        let clamp = self.clamps(kind);
        let (res, f) = (&self.res, &self.factor);
        let tension = self.params.density_tension;
        let dtension = self.params.divergence_tension
            || self
                .params
                .divergence_tension_until_s
                .is_some_and(|u| time < u);
        self.active.par_iter_mut().enumerate().for_each(|(i, a)| {
            *a = f[i] > 0.0
                && match kind {
                    Kind::Density => {
                        res[i] > 0.0
                            || (tension && density[i] >= SURFACE_DENSITY)
                            || (clamp && warm[i] > 0.0)
                    }
                    // without `divergence_tension` only a compressing particle (SPlisHSPlasH)
                    Kind::Divergence => density[i] >= SURFACE_DENSITY && (dtension || res[i] > 0.0),
                }
        });
    }

    /// Inactive particles compressed beyond the tolerance join the active set; returns how
    /// many joined.
    fn grow_active(&mut self, kind: Kind, density: &[Real], tol: Real) -> usize {
        let (res, f) = (&self.res, &self.factor);
        self.active
            .par_iter_mut()
            .enumerate()
            .map(|(i, a)| {
                let join = !*a
                    && f[i] > 0.0
                    && res[i] > tol
                    && (kind == Kind::Density || density[i] >= SURFACE_DENSITY);
                if join {
                    *a = true;
                }
                join as usize
            })
            .sum::<usize>()
    }

    /// With the clamp: active particles whose kappa turned negative (they would pull) leave
    /// the set with kappa = 0; returns how many left.
    fn drop_pulling(&mut self, kappa: &mut [Real]) -> usize {
        self.active
            .par_iter_mut()
            .zip(kappa.par_iter_mut())
            .map(|(a, k)| {
                let leave = *a && *k < 0.0;
                if leave {
                    *a = false;
                    *k = 0.0;
                }
                leave as usize
            })
            .sum::<usize>()
    }

    /// vc = v - dt B^T kappa (into `self.u`), then its residual and error; returns the error.
    #[allow(clippy::too_many_arguments)]
    fn corrected(
        &mut self,
        kind: Kind,
        hood: &Hood<'_>,
        v: &[Vec3],
        density: &[Real],
        kappa: &[Real],
        dt: Real,
        volume: Real,
    ) -> Real {
        Self::grad(hood, &self.wall_grad, kappa, volume, &mut self.dv);
        let mut vc: Vec<Vec3> = std::mem::take(&mut self.u);
        vc.par_iter_mut()
            .zip(v.par_iter().zip(self.dv.par_iter()))
            .for_each(|(o, (&vi, &d))| *o = vi - d * dt);
        self.residual(kind, hood, &vc, density, dt, volume);
        self.u = vc;
        self.error(kind, density)
    }

    #[allow(clippy::too_many_arguments)]
    fn solve(
        &mut self,
        kind: Kind,
        hood: &Hood<'_>,
        params: &DfsphParams,
        v: &mut [Vec3],
        density: &[Real],
        kappa: &mut [Real],
        dt: Real,
        volume: Real,
        time: Real,
        skip_within_tolerance: bool,
    ) -> SolveStats {
        let n = v.len();
        if n == 0 {
            return SolveStats::default();
        }
        let tol = match kind {
            Kind::Density => params.density_tolerance,
            Kind::Divergence => params.divergence_tolerance,
        };
        self.u.resize(n, Vec3::ZERO);
        self.dv.resize(n, Vec3::ZERO);
        self.active.resize(n, false);
        let dt2 = dt * dt;
        // Residual of the uncorrected velocity and the initial active set.
        self.residual(kind, hood, v, density, dt, volume);
        self.res0.clone_from(&self.res);
        self.initial_active(kind, density, time, kappa);
        if skip_within_tolerance {
            let error = self.error(kind, density);
            if error <= tol {
                return SolveStats {
                    iterations: 0,
                    error,
                    skipped: true,
                };
            }
        }
        // Warm start: last step's kappa on the active set (density solver). The divergence
        // solver starts from zero: its warm-started kappa_v drifts along the near-null modes
        // of B B^T (a uniform offset does nothing in the bulk), and that drift then shows as a
        // spurious pressure and shifts load off the density solver.
        let warm = kind == Kind::Density;
        {
            let act = &self.active;
            kappa.par_iter_mut().enumerate().for_each(|(i, k)| {
                if !act[i] || !warm {
                    *k = 0.0
                }
            });
        }
        let mut iterations = 0;
        let mut err = Real::INFINITY;
        let stop = Stopping {
            tolerance: tol,
            min_iterations: params.min_iterations,
            max_iterations: params.max_iterations,
        };
        for round in 0..ACTIVE_ROUNDS {
            // CG on dt^2 (B B^T + eps diag) kappa = res, restricted to the active set; in a
            // total coupling pass, dt^2 (B B^T + eps diag) kappa = res + dt^2 eps diag
            // kappa_visc (the regularisation pulls towards the step's viscous part)
            let (res, act, fac) = (&self.res, &self.active, &self.factor);
            let kref = self
                .regularise_to_viscous
                .then_some(self.kappa_visc.as_slice());
            let reg = dt2 * REGULARISATION;
            let mut sys = Operator {
                hood,
                volume,
                dt2,
                active: act,
                factor: &self.factor,
                wall_grad: &self.wall_grad,
                projected: self.params.wall_normal_projection,
                u: &mut self.u,
                inv_n: 1.0 / n as Real,
            };
            self.pcg.solve(
                &mut sys,
                kappa,
                // The divergence solve's first round starts from kappa_v = +0 (no warm start).
                round == 0 && !warm,
                |i, ak| {
                    if !act[i] {
                        0.0
                    } else if let Some(kr) = kref {
                        res[i] + reg * kr[i] / fac[i] - ak
                    } else {
                        res[i] - ak
                    }
                },
                &stop,
                &mut iterations,
            );
            // Apply the correction and re-evaluate everywhere.
            err = self.corrected(kind, hood, v, density, kappa, dt, volume);
            let mut changed = self.grow_active(kind, density, tol);
            let last = iterations >= params.max_iterations || round + 1 == ACTIVE_ROUNDS;
            if self.clamps(kind) {
                let left = self.drop_pulling(kappa);
                changed += left;
                if left > 0 && last {
                    // the last round's correction with the clamped kappa
                    err = self.corrected(kind, hood, v, density, kappa, dt, volume);
                }
            }
            // The last round applies its correction even when the set grew again: before, a
            // solve whose set grew in every round left `v` uncorrected for the step (measured:
            // 3 of 3,269 solves in the series 2 V-funnel at 20 mm).
            if changed == 0 || last {
                v.copy_from_slice(&self.u);
                break;
            }
            // Residual for the next round is still that of the uncorrected v.
            self.res.copy_from_slice(&self.res0);
        }
        SolveStats {
            iterations,
            error: err,
            skipped: false,
        }
    }

    /// The solver of `kind` over `dt` on the stage: corrects `fluid.v`, its kappa (warm start
    /// and result) in `fluid`'s warm store.
    fn solve_stage(
        &mut self,
        kind: Kind,
        stage: &Stage<'_>,
        fluid: &mut Fluid,
        dt: Real,
        skip_within_tolerance: bool,
    ) -> SolveStats {
        let params = self.params.clone();
        let kappa = fluid.warm.scalar_mut(match kind {
            Kind::Density => self.kappa,
            Kind::Divergence => self.kappa_v,
        });
        let (v, density, volume) = (&mut fluid.v, stage.normalised_density, stage.volume());
        self.solve(
            kind,
            &stage.hood,
            &params,
            v,
            density,
            kappa,
            dt,
            volume,
            stage.time,
            skip_within_tolerance,
        )
    }
}

/// The pressure system dt^2 (B B^T + eps diag) kappa on the active set (the identity's zero
/// elsewhere), with the BK17 factor as Jacobi preconditioner.
struct Operator<'a> {
    hood: &'a Hood<'a>,
    volume: Real,
    dt2: Real,
    active: &'a [bool],
    factor: &'a [Real],
    wall_grad: &'a [Vec3],
    /// Whether `wall_grad` holds the wall-normal projections (then B reads them).
    projected: bool,
    /// Scratch: B^T x.
    u: &'a mut Vec<Vec3>,
    inv_n: Real,
}

impl LinearSystem<Real> for Operator<'_> {
    fn apply(&mut self, x: &[Real], out: &mut [Real]) {
        self.apply_dot(x, out);
    }
    /// B^T x, B (B^T x), then the diagonal and the active set with x . out in the same pass.
    fn apply_dot(&mut self, x: &[Real], out: &mut [Real]) -> Real {
        Dfsph::grad(self.hood, self.wall_grad, x, self.volume, self.u);
        Dfsph::div(
            self.hood,
            self.projected.then_some(self.wall_grad),
            self.u,
            self.volume,
            out,
        );
        let (act, f, dt2, eps) = (self.active, self.factor, self.dt2, REGULARISATION);
        let parts: Vec<Real> = out
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(c, oc)| {
                let base = c * CHUNK;
                let mut s = 0.0;
                for (l, a) in oc.iter_mut().enumerate() {
                    let i = base + l;
                    *a = if act[i] {
                        dt2 * (*a + eps * x[i] / f[i])
                    } else {
                        0.0
                    };
                    s += x[i] * *a;
                }
                s
            })
            .collect();
        parts.iter().sum()
    }
    fn precondition(&self, i: usize, r: Real) -> Real {
        if self.active[i] {
            r * self.factor[i] / ((1.0 + REGULARISATION) * self.dt2)
        } else {
            0.0
        }
    }
    /// The mean absolute residual over all particles.
    fn measure_term(&self, _: usize, r: Real) -> Real {
        r.abs()
    }
    fn measure_finish(&self, sum: Real) -> Real {
        sum * self.inv_n
    }
}

impl Dfsph {
    /// p = (kappa + kappa_v dt_v / dt) rho^2 / rho0: both solvers act as pressure over this
    /// step, dv = -dt B^T (kappa + kappa_v dt_v/dt).
    fn set_pressure(&mut self, stage: &Stage<'_>, fluid: &mut Fluid, dt: Real) {
        let inv = 1.0 / stage.rest_density;
        let wv = if self.params.divergence_solver && self.divergence_dt > 0.0 {
            self.divergence_dt / dt
        } else {
            0.0
        };
        self.kappa_v_weight = wv;
        let (rho, kap, kv) = (
            &fluid.rho,
            fluid.warm.scalar(self.kappa),
            fluid.warm.scalar(self.kappa_v),
        );
        fluid
            .p
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, p)| *p = (kap[i] + wv * kv[i]) * rho[i] * rho[i] * inv);
    }

    /// [`DfsphParams::coupling_viscous_weight`]: after a coupling pass's density solve,
    /// delta_i = w mu_i r_i / (rho0 dt) on the active set, r_i the predicted density error of
    /// the velocity the viscosity left (`res_visc`: the Uzawa residual of the coupled system),
    /// kept so that the total kappa stays >= 0 under the clamp; v -= dt B^T delta,
    /// kappa += delta.
    fn viscous_increment(
        &mut self,
        stage: &Stage<'_>,
        fluid: &mut Fluid,
        res_visc: &[Real],
        before: Option<&[Real]>,
        dt: Real,
    ) {
        let n = fluid.len();
        let scale = self.params.coupling_viscous_weight / (stage.rest_density * dt);
        let clamp = self.clamps(Kind::Density);
        let mut delta = std::mem::take(&mut self.rate);
        delta.resize(n, 0.0);
        {
            let (act, mu) = (&self.active, &fluid.mu);
            let kap = fluid.warm.scalar(self.kappa);
            delta.par_iter_mut().enumerate().for_each(|(i, d)| {
                *d = if act[i] {
                    let x = scale * mu[i] * res_visc[i].max(0.0);
                    if clamp {
                        x.max(-(kap[i] + before.map_or(0.0, |b| b[i])))
                    } else {
                        x
                    }
                } else {
                    0.0
                };
            });
        }
        Self::grad(
            &stage.hood,
            &self.wall_grad,
            &delta,
            stage.volume(),
            &mut self.dv,
        );
        fluid
            .v
            .par_iter_mut()
            .zip(self.dv.par_iter())
            .for_each(|(v, &d)| *v -= d * dt);
        fluid
            .warm
            .scalar_mut(self.kappa)
            .par_iter_mut()
            .zip(delta.par_iter())
            .for_each(|(k, &d)| *k += d);
        self.kappa_visc.resize(n, 0.0);
        self.kappa_visc
            .par_iter_mut()
            .zip(delta.par_iter())
            .for_each(|(k, &d)| *k += d);
        self.rate = delta;
    }

    /// [`DfsphParams::coupling_total_pressure`]: a coupling pass that solves the total kappa
    /// again.
    fn correction_total(&mut self, stage: &Stage<'_>, fluid: &mut Fluid, dt: Real) -> SolveStats {
        // The total kappa is solved again, not an increment (stop 31): the velocity the
        // viscosity left gets the kappa so far back (v += dt B^T kappa) and the density solve
        // runs as in the first pass, warm-started from that kappa, with its active set and clamp
        // on the total; the net change is -dt B^T (kappa_new - kappa_old). Its Tikhonov term
        // pulls towards the step's viscous part (`kappa_visc`), not towards the pass's start:
        // regularising only the change, as the increment does, lets the near-null modes of
        // B B^T grow pass by pass (the Poiseuille channel 23 % of u_max off after 6 passes with
        // the increment, 24.9 % with the change regularised here, 1.96 % as it is).
        let coupled = self.params.coupling_viscous_weight > 0.0 && dt > 0.0;
        let n = fluid.len();
        let volume = stage.volume();
        let mut res_visc = std::mem::take(&mut self.saved);
        if coupled {
            // With the viscous term the passes stop once the viscosity leaves the velocity
            // within the density tolerance: below it the residual is the solves' own noise
            // (the viscosity's relative tolerance), which mu / (rho0 dt) would turn into
            // pressure. The error is that of the increment's check (stop 30): the particles
            // the velocity the viscosity left compresses, not the pressed ones it leaves
            // expanding. Counting those as well (|r| on every particle with kappa > 0) made
            // the V-funnel's second pass look worse in 349 of 535 steps (series 1, 15 mm, to
            // 2 s), so the guard below undid it and the passes barely coupled (series 1
            // 6.564 / 6.491 / 6.834 s at 20 / 15 / 10 mm, near one pass's); with this check
            // 450 of 520 steps converge and 26 are undone.
            self.u.resize(n, Vec3::ZERO);
            self.active.resize(n, false);
            self.zeros.resize(n, 0.0);
            self.residual(
                Kind::Density,
                &stage.hood,
                &fluid.v,
                stage.normalised_density,
                dt,
                volume,
            );
            let zeros = std::mem::take(&mut self.zeros);
            self.initial_active(Kind::Density, stage.normalised_density, stage.time, &zeros);
            self.zeros = zeros;
            let error = self.error(Kind::Density, stage.normalised_density);
            if error <= self.params.density_tolerance {
                self.saved = res_visc;
                return SolveStats {
                    iterations: 0,
                    error,
                    skipped: true,
                };
            }
            if error > self.pass_error {
                // The last pass made the coupling worse (the viscous term overshoots where the
                // particle's own mu overstates the Schur complement's, e.g. a stiff particle
                // beside soft ones): undo it and stop. Measured: the VGM L-box at 30 mm
                // diverged at 0.01 s without this (error 2.7e-2, 3.0e-2, 6.1e-2, 0.18, 1.07
                // over the passes of one step, with |r| on the pressed particles counted).
                fluid.v.copy_from_slice(&self.pass_v);
                fluid
                    .warm
                    .scalar_mut(self.kappa)
                    .copy_from_slice(&self.pass_kappa);
                self.set_pressure(stage, fluid, dt);
                self.saved = res_visc;
                return SolveStats {
                    iterations: 0,
                    error: self.pass_error,
                    skipped: true,
                };
            }
            self.pass_error = error;
            self.pass_v.clone_from(&fluid.v);
            self.pass_kappa.clear();
            self.pass_kappa
                .extend_from_slice(fluid.warm.scalar(self.kappa));
            res_visc.clone_from(&self.res);
        }
        {
            let kappa = fluid.warm.scalar(self.kappa);
            self.dv.resize(n, Vec3::ZERO);
            Self::grad(&stage.hood, &self.wall_grad, kappa, volume, &mut self.dv);
            fluid
                .v
                .par_iter_mut()
                .zip(self.dv.par_iter())
                .for_each(|(v, &d)| *v += d * dt);
        }
        self.kappa_visc.resize(n, 0.0);
        self.regularise_to_viscous = true;
        let st = self.solve_stage(Kind::Density, stage, fluid, dt, false);
        self.regularise_to_viscous = false;
        if coupled {
            self.viscous_increment(stage, fluid, &res_visc, None, dt);
        }
        self.saved = res_visc;
        self.set_pressure(stage, fluid, dt);
        st
    }

    /// Stop 30's coupling pass (the default): the density solve of an increment from zero on
    /// the velocity the viscosity left (its active set the particles that velocity compresses,
    /// its clamp on the increment), then the viscous term; the total kept.
    fn correction_increment(
        &mut self,
        stage: &Stage<'_>,
        fluid: &mut Fluid,
        dt: Real,
    ) -> SolveStats {
        // the increment from zero, then the total kept (the next step's warm start and p)
        let mut total = std::mem::take(&mut self.saved);
        total.clear();
        total.extend_from_slice(fluid.warm.scalar(self.kappa));
        fluid.warm.scalar_mut(self.kappa).fill(0.0);
        // with the viscous term the passes stop once the viscosity leaves the velocity within
        // the density tolerance: below it the residual is the solves' own noise (the
        // viscosity's relative tolerance), which mu / (rho0 dt) would turn into pressure
        let coupled = self.params.coupling_viscous_weight > 0.0 && dt > 0.0;
        let st = self.solve_stage(Kind::Density, stage, fluid, dt, coupled);
        if coupled && !st.skipped {
            let res0 = std::mem::take(&mut self.res0);
            self.viscous_increment(stage, fluid, &res0, Some(&total), dt);
            self.res0 = res0;
        }
        let k = fluid.warm.scalar_mut(self.kappa);
        k.par_iter_mut()
            .zip(total.par_iter())
            .for_each(|(a, &b)| *a += b);
        self.saved = total;
        self.set_pressure(stage, fluid, dt);
        st
    }

    /// The method with `params`, its warm starts registered in `fluid`.
    pub fn new(params: DfsphParams, fluid: &mut Fluid) -> Dfsph {
        Dfsph {
            params,
            kappa: fluid.register_scalar(),
            kappa_v: fluid.register_scalar(),
            divergence_dt: 0.0,
            kappa_v_weight: 0.0,
            factor: Vec::new(),
            wall_grad: Vec::new(),
            active: Vec::new(),
            rate: Vec::new(),
            res: Vec::new(),
            u: Vec::new(),
            dv: Vec::new(),
            pcg: Pcg::default(),
            saved: Vec::new(),
            kappa_visc: Vec::new(),
            pass_v: Vec::new(),
            pass_kappa: Vec::new(),
            pass_error: Real::INFINITY,
            zeros: Vec::new(),
            regularise_to_viscous: false,
            res0: Vec::new(),
        }
    }
}

impl PressureMethod for Dfsph {
    fn sums_density(&self) -> bool {
        true
    }

    fn divergence_stage(
        &mut self,
        stage: &Stage<'_>,
        fluid: &mut Fluid,
        last_dt: Real,
    ) -> SolveStats {
        self.compute_factors(&stage.hood, stage.volume());
        self.divergence_dt = 0.0;
        if !(last_dt > 0.0) {
            return SolveStats::default();
        }
        self.divergence_dt = last_dt;
        if !self.params.divergence_solver {
            return SolveStats::default();
        }
        self.solve_stage(Kind::Divergence, stage, fluid, last_dt, false)
    }

    fn pressure_stage(&mut self, stage: &Stage<'_>, fluid: &mut Fluid, dt: Real) -> SolveStats {
        self.kappa_visc.clear();
        self.pass_error = Real::INFINITY;
        let st = self.solve_stage(Kind::Density, stage, fluid, dt, false);
        self.set_pressure(stage, fluid, dt);
        st
    }

    fn correction_stage(&mut self, stage: &Stage<'_>, fluid: &mut Fluid, dt: Real) -> SolveStats {
        if self.params.coupling_total_pressure {
            self.correction_total(stage, fluid, dt)
        } else {
            self.correction_increment(stage, fluid, dt)
        }
    }

    fn projects_wall_terms(&self) -> bool {
        self.params.wall_normal_projection
    }

    fn wall_projection_span(&self) -> bool {
        self.params.wall_projection_span
    }

    fn wall_kappa(&self, fluid: &Fluid, i: usize, _rest_density: Real) -> (Real, Real) {
        let (kap, kv) = (
            fluid.warm.scalar(self.kappa),
            fluid.warm.scalar(self.kappa_v),
        );
        (WALL_MIRROR, kap[i] + self.kappa_v_weight * kv[i])
    }
}

#[cfg(test)]
#[path = "dfsph_tests.rs"]
mod tests;
