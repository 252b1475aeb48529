//! Everything the solver needs to build a [`World`](super::World): plain values, no files.
//! `scene` (geometry to particles) fills this in.

use super::{Real, Rheology, Vec3};
use std::sync::Arc;

/// Exact distance from a point to the nearest solid surface, in m (used by rheologies that
/// depend on the distance to walls, e.g. boundary restraint). Implemented by the scene's geometry.
pub trait DistanceField: Send + Sync {
    /// Unsigned distance (m) from `p` to the nearest surface of the solids that are present at
    /// `time_s` (a gate removed at its opening time no longer counts).
    fn distance(&self, p: Vec3, time_s: Real) -> Real;
    /// The shortest displacement (m) that brings a point lying behind a wall surface (inside a
    /// solid's material) back onto that surface; None when the point is on the fluid side of
    /// every solid present at `time_s`. The default knows no solid material.
    fn push_out(&self, _p: Vec3, _time_s: Real) -> Option<Vec3> {
        None
    }
}

/// One solid body: its boundary particles carry its index. A solid with `remove_at_s` is a gate.
#[derive(Clone, Debug)]
pub struct SolidInfo {
    pub name: String,
    /// Simulated time (s) at which the solid is removed (a gate opening); None = permanent.
    pub remove_at_s: Option<Real>,
}

/// A half-space `(x - point) . normal > 0`, normal of unit length.
#[derive(Clone, Copy, Debug)]
pub struct HalfSpace {
    pub point: Vec3,
    pub normal: Vec3,
}

impl HalfSpace {
    pub fn new(point: Vec3, normal: Vec3) -> Self {
        HalfSpace {
            point,
            normal: normal.normalized(),
        }
    }
    #[inline]
    pub fn signed(&self, x: Vec3) -> Real {
        (x - self.point).dot(self.normal)
    }
    #[inline]
    pub fn contains(&self, x: Vec3) -> bool {
        self.signed(x) > 0.0
    }
}

/// What a probe measures, sampled at each output time.
#[derive(Clone, Debug)]
pub enum ProbeKind {
    /// Number of fluid particles in the half-space (e.g. past a bar row).
    CountPast(HalfSpace),
    /// Flow front: the largest `(x - origin) . direction` over fluid particles, in m
    /// (0 when no fluid is left). Optionally only particles inside `within`.
    Front {
        origin: Vec3,
        direction: Vec3,
        within: Option<HalfSpace>,
    },
    /// Number of fluid particles inside the box [min, max] slower than `max_speed` (m/s).
    CountSlow {
        min: Vec3,
        max: Vec3,
        max_speed: Real,
    },
}

#[derive(Clone, Debug)]
pub struct Probe {
    pub name: String,
    pub kind: ProbeKind,
}

/// Stop conditions, checked after each step (besides the end time).
#[derive(Clone, Debug, Default)]
pub struct StopConditions {
    /// Stop when no fluid particle is left (all gone through outlets).
    pub when_fluid_gone: bool,
    /// Stop when the total kinetic energy (J) drops below this, after `min_time_s`.
    pub kinetic_energy_below_j: Option<Real>,
    /// Stop when fewer than this fraction of the initial fluid particles remain.
    pub fluid_fraction_below: Option<Real>,
    /// Kinetic-energy and fraction conditions are not checked before this time (s).
    pub min_time_s: Real,
}

/// The pressure integrator.
#[derive(Clone, Debug)]
pub enum Integrator {
    /// Divergence-free SPH [BK17]: constant-density and divergence-free solvers; dt from CFL.
    Dfsph(DfsphParams),
    /// Weakly compressible SPH with a linear equation of state and delta-SPH density diffusion,
    /// kept as the independent reference.
    Wcsph(WcsphParams),
}

#[derive(Clone, Debug)]
pub struct DfsphParams {
    /// Tolerance of the average density error, relative (default 5e-4 = 0.05 %).
    pub density_tolerance: Real,
    /// Tolerance of the average predicted density change per step by divergence (default 1e-3).
    pub divergence_tolerance: Real,
    /// Enable the divergence-free solver (default true).
    pub divergence_solver: bool,
    /// Whether the density solve lets interior particles (normalised density >= 0.95) carry
    /// tension. Default false (since stop 20): only compressed particles enter it, as
    /// SPlisHSPlasH's DFSPH takes max(rho_adv / rho_0 - 1, 0). true is calib's rule of stops
    /// 1-19, kept for comparison. Issue 12, stop 19: with tension the V-funnel's outflow is
    /// not converged in the time step (series 1, 20 mm, 4.62 / 0.58 kg out at 1.5 s with
    /// 5 / 2.5 ms: the bulk's tension holds the plug), without it the early outflow is
    /// (4.91 / 4.69 / 4.26 kg with 5 / 2.5 / 1.25 ms); the outflow time still is not (stop 20:
    /// series 1 at 20 mm empties at 6.29 s with 5 ms, 7.06 s with 2.5 ms; README).
    pub density_tension: bool,
    /// With `density_tension` false: whether the density solve keeps kappa >= 0, as
    /// SPlisHSPlasH's DFSPH does (its relaxed Jacobi iteration takes max(kappa, 0) at every
    /// update, warm-started from the last step everywhere). Here the CG solves on an active
    /// set that starts from the compressed particles and those with kappa > 0 at the end of
    /// the last step; after each round a particle compressed beyond the tolerance joins it and
    /// one whose kappa turned negative (it would pull) leaves it with kappa = 0, and the last
    /// round's kappa is clamped before its correction is applied. Default true (stop 25).
    /// false is the rule of stops 20-24: the set starts from the compressed particles only and
    /// only grows, and about 300 of its particles end each step with kappa < 0 (series 2
    /// V-funnel, 10 mm, first 0.5 s after the gate), the set misses most of the last step's
    /// pressure, and every solve spends its three rounds (37 CG iterations a step against 4.4
    /// with the clamp, same run). An assumption of calib's (the active-set form of the peer's
    /// clamp; see `pressure::dfsph`).
    pub density_clamp: bool,
    /// Whether the divergence-free solve also corrects expansion (interior particles whose
    /// density would fall), so that the bulk may carry tension. Default true (calib's rule).
    /// false: only compressing particles enter it, as SPlisHSPlasH's DFSPH takes
    /// max(drho/dt, 0). Issue 12, stop 21: the tension makes a wall hold the fluid that leaves
    /// it, a little at every step, so the answer moves with dt: a free-slip block sliding away
    /// from a wall (tests/it/free_slip_slide.rs) has its centre of mass at 0.934 / 0.589 of
    /// Newton's at 0.5 s with 5 / 1.25 ms, 1.025 / 1.017 without the tension. Not the default:
    /// in the V-funnel it is not what moves the outflow time, and without it the settling's
    /// first density corrections throw free-surface particles out of the domain at 2.5 ms
    /// (series 1, 20 mm); `divergence_tension_until_s` keeps it through a settling phase.
    pub divergence_tension: bool,
    /// With `divergence_tension` false: the simulated time (s) until which the divergence
    /// solve keeps its tension all the same (a settling phase's: it damps the kicks with which
    /// the density solve corrects the initial lattice, which without the tension persist and
    /// throw free-surface particles out; series 1 V-funnel, 20 mm, 2.5 ms). None: never.
    pub divergence_tension_until_s: Option<Real>,
    /// Whether each boundary particle's term in the pressure systems (B and B^T) is projected
    /// onto the normal of the wall surface it stands behind, V_b (gradW_ib . n_b) n_b. A plane
    /// of dummy particles is a corrugated surface to the kernel: its sum_b V_b gradW_ib has a
    /// tangential part that oscillates as a particle slides along it, and every solve takes the
    /// velocity component along it out, a friction at every step (issue 12, stop 21: a column
    /// falling in a free-slip channel reached 0.75 g t at 0.2 s, and the V-funnel's outflow
    /// moved with dt). Needs the scene's distance field (without one: unprojected). Default
    /// false (the rule of stops 1-20): made the default in stop 21, four tests then failed in
    /// CI (hydrostatic column twice, coarse slump, block below the slip yield stress; not
    /// investigated for lack of time), so it is an option until they are understood.
    pub wall_normal_projection: bool,
    /// With `wall_normal_projection`: how the wall terms are projected. False (the default,
    /// stop 21's rule): each boundary particle's term on its own wall's normal. True: each
    /// fluid particle's wall sum in the span of the normals of the walls it sees
    /// ([`crate::sph::boundary::NormalSpan`]; stop 27). Next to an edge where two walls meet
    /// the per-particle rule drops each wall's share of the other's direction: a resting
    /// column's bottom-corner particles then carry 22-49 % less than rho g (H - z) at
    /// 5 mm, with a checkerboard beside the side walls, where the span leaves them within
    /// 1.2 %; the span keeps the corrugation in the plane of the two normals, which the
    /// per-particle rule removes: the Newtonian free-slip V-funnel's mass out at 0.5 s moves
    /// by 5.5 % from 5 to 1.25 ms with the span, 0.6 % with the per-particle rule
    /// (tests/it/split_dt.rs). An assumption of calib's, either way.
    pub wall_projection_span: bool,
    /// With `SolverParams::coupling_iterations` > 1: the weight w of the viscous term in each
    /// coupling pass's pressure update, kappa += w mu_i r_i / (rho0 dt) on the density solve's
    /// active set (r_i: the predicted density error of the velocity the viscosity left), beside
    /// the Poisson increment. This preconditions the Schur complement of the coupled
    /// viscosity-pressure system after Cahouet & Chabard (1988): for the unsteady Stokes
    /// operator rho/dt - mu Laplacian, S^-1 ~ (rho/dt) (B B^T)^-1 + mu, so where the viscous
    /// number dt mu / (rho0 dx^2) is large the local term carries the update the Poisson
    /// increment alone cannot (its block Gauss-Seidel passes contract by only about
    /// 1 - 1/(1 + D) per pass). Default 0 (the density solve alone, stops 22-29). With the
    /// clamp the term keeps the total kappa >= 0. An assumption of calib's.
    pub coupling_viscous_weight: Real,
    /// With `SolverParams::coupling_iterations` > 1: each coupling pass solves the total kappa
    /// again (true; stop 31) instead of an increment from zero (false, the default; stop 30).
    /// True: the velocity the viscosity left gets the kappa so far back and the density solve
    /// runs as in the first pass, warm-started, its active set and clamp on the total, its
    /// Tikhonov term pulling towards the step's viscous part; with the viscous term a pass
    /// that leaves a larger density error than the pass before is undone and ends the passes.
    /// The increment's Tikhonov term regularises only the increment, so the near-null modes of
    /// B B^T grow pass by pass: the Poiseuille channel with 6 passes is 23 % of u_max off with
    /// the increment, 1.96 % (w = 0) and 1.88 % (w = 1) with the total (one pass 1.89 %). An
    /// assumption of calib's; see README "Stop 31" for the V-funnel with it.
    pub coupling_total_pressure: bool,
    pub min_iterations: usize,
    pub max_iterations: usize,
}

impl Default for DfsphParams {
    fn default() -> Self {
        DfsphParams {
            density_tolerance: 5e-4,
            divergence_tolerance: 1e-3,
            divergence_solver: true,
            density_tension: false,
            density_clamp: true,
            divergence_tension: true,
            divergence_tension_until_s: None,
            wall_normal_projection: false,
            wall_projection_span: false,
            coupling_viscous_weight: 0.0,
            coupling_total_pressure: false,
            min_iterations: 2,
            max_iterations: 100,
        }
    }
}

#[derive(Clone, Debug)]
pub struct WcsphParams {
    /// Artificial speed of sound c0 in m/s (p = c0^2 (rho - rho0)).
    pub sound_speed_m_s: Real,
    /// delta-SPH diffusion coefficient delta (default 0.1) [Molteni2009].
    pub delta: Real,
    /// Acoustic CFL number: dt <= cfl_acoustic * h / c0 (default 0.25).
    pub cfl_acoustic: Real,
}

/// Parameters of the implicit viscosity solve [Weiler2018].
#[derive(Clone, Debug)]
pub struct ViscosityParams {
    /// Relative residual tolerance of the conjugate gradient (default 1e-3).
    pub tolerance: Real,
    pub max_iterations: usize,
    /// Viscosity towards walls as a multiple of the particle's own (1 = no-slip; default 1).
    pub boundary_factor: Real,
    /// The tangential law at walls (default no-slip).
    pub wall_law: WallLaw,
    /// The discrete viscous operator (default the deferred stress divergence: where the
    /// viscosity varies by orders of magnitude the Laplacian's force is not the divergence of
    /// the stress; see `sph::viscosity::deferred_stress`).
    pub operator: ViscosityOperator,
    /// The preconditioner of the Laplacian's conjugate gradient.
    pub preconditioner: ViscosityPreconditioner,
}

/// The preconditioner of the implicit viscosity solve's conjugate gradient.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum ViscosityPreconditioner {
    /// The 3x3 diagonal block of each particle ([Weiler2018]).
    #[default]
    BlockJacobi,
    /// Block Jacobi plus an aggregate coarse-grid correction ([`crate::sph::coarse`]) on steps
    /// whose system is stiff (dt K_ii > `min_stiffness` m for some particle); the Laplacian
    /// operator only.
    TwoLevel { min_stiffness: Real },
}

/// Which discrete viscous force the implicit solve uses.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum ViscosityOperator {
    /// The Laplacian form of [Weiler2018] with pair viscosity (mu_i + mu_j)/2
    /// ([`crate::sph::viscosity::Weiler2018`]).
    #[default]
    Laplacian,
    /// Minus the adjoint of the corrected strain-rate operator applied to the rheology's own
    /// stress 2 mu D ([`crate::sph::viscosity::StressDivergence`]), blended with the Laplacian
    /// of the same mu: (1 - stabilisation) K + stabilisation L (0 = pure stress divergence).
    StressDivergence { stabilisation: Real },
    /// The [Weiler2018] Laplacian solve plus, by deferred correction, the explicit difference
    /// between the symmetric divergence of the rheology's stress 2 mu D (with an hourglass
    /// term of weight `stabilisation`) and the Laplacian's force at the step's start velocity,
    /// so a steady state balances the stress divergence
    /// ([`crate::sph::viscosity::deferred_stress`]).
    StressDivergenceDeferred { stabilisation: Real },
}

/// Tangential law between fluid and wall (boundary) particles.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum WallLaw {
    /// No slip: the wall's mirror velocity enters the viscous operator ([Adami2012]).
    #[default]
    NoSlip,
    /// Visco-plastic slip (Murata & Suzuki; [Li2019]'s "boundary resistance model"): the wall
    /// traction is tau_w = tau_sy + eta_s v_slip once the material slips; below tau_sy it
    /// sticks. Applied as an implicit tangential drag on the fluid particles that touch a wall,
    /// in place of the no-slip viscous wall term:
    ///   F_i = -a_i (eta_s + tau_sy / max(|v_t,i|, v_c)) v_t,i
    /// with a_i the particle's share of the wall area (its wall kernel weight, normalised so the
    /// shares of a column of particles over a plane wall add up to the column's area) and v_c a
    /// regularisation speed below which the law is a very stiff drag (the "stick" branch: the
    /// material creeps at v < v_c tau_w/tau_sy). Slip speed is lagged one step (Picard).
    YieldSlip {
        /// Wall slip yield stress tau_sy, Pa.
        yield_stress_pa: Real,
        /// Wall slip viscosity eta_s, Pa s/m.
        viscosity_pa_s_per_m: Real,
        /// Regularisation speed v_c, m/s.
        creep_speed_m_s: Real,
        /// The strain rate next to the wall: the fluid's one-sided gradient (false), or the
        /// no-slip wall's extrapolation (true). See `sph::strain_rate::strain_rates`.
        no_slip_strain_rate: bool,
    },
}

impl Default for ViscosityParams {
    fn default() -> Self {
        ViscosityParams {
            tolerance: 1e-3,
            max_iterations: 500,
            boundary_factor: 1.0,
            wall_law: WallLaw::NoSlip,
            // the stress divergence, not the Laplacian: see the field's doc
            operator: ViscosityOperator::StressDivergenceDeferred {
                stabilisation: crate::sph::viscosity::deferred_stress::DEFAULT_STABILISATION,
            },
            preconditioner: ViscosityPreconditioner::default(),
        }
    }
}

/// The default of [`SolverParams::max_dt_growth`].
pub const DEFAULT_MAX_DT_GROWTH: Real = 0.05;

#[derive(Clone, Debug)]
pub struct SolverParams {
    pub integrator: Integrator,
    pub viscosity: ViscosityParams,
    /// CFL number: dt = cfl * dx / v_max (default 0.4).
    pub cfl: Real,
    /// Largest time step, s (default 5e-3).
    pub max_dt_s: Real,
    /// Smallest time step, s (default 1e-6); a run needing less diverged.
    pub min_dt_s: Real,
    /// An average density error beyond this (relative) is divergence (default 0.05).
    pub max_density_error: Real,
    /// Put fluid particle centres that a step carried behind a wall surface back onto it
    /// (default true; needs the scene's distance field). See `World::keep_out_of_walls`.
    pub wall_projection: bool,
    /// Pressure-viscosity coupling passes per step (default 1: the pressure solve, then the
    /// viscosity). With K > 1 (DFSPH only) each further pass corrects the pressure on the
    /// velocity the viscosity left (an increment, or with `DfsphParams::
    /// coupling_total_pressure` the total again; stop 31) and solves the viscosity again from
    /// the step's start with the total pressure impulse: block Gauss-Seidel on the coupled Stokes
    /// system, so the splitting error of a stiff viscosity (dt much longer than rho dx^2/mu)
    /// shrinks. With `DfsphParams::coupling_viscous_weight` > 0 each pass's pressure update
    /// also carries the viscous (Cahouet-Chabard) term, and the passes stop early once the
    /// viscosity leaves the velocity within the density tolerance, so K is then a bound
    /// (stop 30: K = 6, w = 1).
    pub coupling_iterations: usize,
    /// Lagged pressure in the viscosity solve (default false: the pressure, then the
    /// viscosity). When true the step is: body force; v += dt a_p (the last step's pressure
    /// acceleration, kept per particle); the implicit viscosity; v -= dt a_p; the full pressure
    /// solve, whose impulse over dt becomes the next step's a_p; then the advection. This is the
    /// incremental pressure-correction splitting (Goda 1979; van Kan 1986): the viscosity sees
    /// the pressure that holds the fluid, so with a stiff viscosity (dt mu / (rho dx^2) >> 1)
    /// the split's steady state is the Stokes balance at any dt, where the pressure-first split
    /// of stops 1-21 carries an O(dt mu / (rho dx^2)) error (stop 22). The positions advance
    /// with the pressure-corrected velocity. An assumption of calib's, not the paper's.
    pub lagged_pressure: bool,
    /// Rheology-viscosity (Picard) passes per step with `lagged_pressure` (default 1: the
    /// apparent viscosity from the step's start velocity, explicit). With K > 1 each further
    /// pass evaluates the rheology again at the velocity the viscosity solve left (from the
    /// step's start state) and solves the viscosity again, so a viscosity that falls by orders
    /// of magnitude at failure (VGM) does not lag the flow by a step.
    pub rheology_iterations: usize,
    /// Time constant of the pressure the rheology reads, s (default None: the last step's
    /// pressure). DFSPH's per-particle pressure is a per-step Lagrange multiplier whose noise
    /// grows as dt falls (stop 22: the V-funnel's per-particle spread about 2x at 1.25 ms of
    /// that at 5 ms); a pressure-dependent yield stress clamped at zero rectifies that noise,
    /// so its flow slows with dt. With Some(tau) the rheology reads an exponential moving
    /// average p_bar += min(dt / tau, 1) (p - p_bar): a filter in physical time, the same at
    /// any dt. An assumption of calib's, not the paper's.
    pub rheology_pressure_filter_s: Option<Real>,
    /// Where the wall-slip drag is linearised (default false: at the predicted velocity v*,
    /// after the body force and the pressure, stops 1-21). The drag coefficient
    /// eta_s + tau_sy / max(|v_t|, v_c) taken at v* sees one step of acceleration dt a more
    /// than the solution, so the friction the solve applies is tau_sy |v| / (|v| + dt a): below
    /// the slip yield stress a block creeps at a speed that grows with dt (stop 22: 5.25e-3
    /// m/s on the test incline at 5 ms, exactly the root of tau_w = (eta_s + tau_sy / (v + dt g
    /// sin a)) v, where the law allows 0.7e-3; the dummy walls' corrugation friction hid it
    /// until the wall-normal projection took that away). With true the coefficient is taken at
    /// the step's start velocity v^n, which a steady slide or creep shares with the solution.
    pub slip_drag_from_start_velocity: bool,
    /// Passes of the viscosity solve per step when a wall-slip law acts (default 1). Each pass
    /// after the first solves again from the same predicted velocity with the drag linearised
    /// at the last pass's solution: a Picard iteration on the drag coefficient
    /// eta_s + tau_sy / max(|v_t|, v_c), whose fixed point is the law taken at the step's own
    /// end velocity (neither one step of acceleration ahead, as at the predicted velocity, nor
    /// one behind, as at the start velocity). Each pass costs a viscosity solve. An assumption
    /// of calib's.
    pub slip_drag_passes: usize,
    /// With `lagged_pressure`: the rheology's strain rate from the last step's velocity right
    /// after its viscosity solve (which saw the lagged pressure), before its pressure
    /// correction (default false: the step's start velocity). The pressure's step-to-step change dt (a_p^new - a_p^old) reaches the start
    /// velocity unfiltered by the viscosity; its gradient is noise to a regularised
    /// yield-stress law (stop 22: the Bingham film's effective yield stress 0.72 of tau_0 at
    /// 2.5 mm with lagged pressure, 0.97 without).
    pub rheology_from_viscous_velocity: bool,
    /// The pressure the wall's dummy particles carry in the pressure force (default
    /// [`WallPressure::Mirror`]: the fluid particle's own, stops 1-22).
    pub wall_pressure: WallPressure,
    /// The rheology reads a kernel (Shepard) average of the pressure over the particle's fluid
    /// neighbours, sum_j p_j W_ij / sum_j W_ij with itself, instead of its own (default false).
    /// DFSPH's per-particle pressure is a Lagrange multiplier with particle-to-particle noise;
    /// a pressure-dependent yield stress clamped at zero rectifies it, by an amount that need
    /// not be the same at every dx. An average over a fixed number of neighbours (a kernel)
    /// shrinks with dx like the flow's features. An assumption of calib's, not the paper's.
    pub rheology_pressure_smoothing: bool,
    /// The most the time step may grow from one step to the next, as a fraction (default
    /// 0.05: dt <= 1.05 last_dt); it may always shrink at once. A large value (1e9, or
    /// infinity) for no limit, the rule of stops 1-23.
    /// Why (stop 24): DFSPH's density solve removes, within the step, the density error the
    /// last step left (the compression the viscosity solve made after the pressure), so the
    /// pressure it returns holds a part that scales as (last_dt / dt)^2 at a change of dt. In
    /// the V-funnel that part is about half the pressure: a step cut from 5 to 2.7 ms doubles
    /// the mean pressure for that step and throws the fluid's top up at 3 cm/s, and a step that
    /// grows back from 3.3 to 5 ms halves it. A pressure-dependent yield stress (VGM) reads
    /// that pressure, so a growing step is also a weak and fast one. At 10 mm 36 % of the
    /// steps are below the cap (the CFL limit), at 20 mm 6 %: the finer run flowed faster for
    /// it. An assumption of calib's, not the paper's.
    pub max_dt_growth: Real,
    /// Particles closer than this (m) to an outlet plane, on its upstream side, do not count
    /// for the CFL limit (None, the default: every particle counts). In the V-funnel the
    /// limit is set by the jet falling between the door and the weighing plane 60 mm below
    /// (up to 1.2 m/s at 10 mm against 0.3-0.45 m/s above the door; stop 25), so that 92 % of
    /// the 10 mm steps are below the 5 ms cap. The jet is weighed, not modelled: an option
    /// to measure, an assumption of calib's, not the paper's.
    pub cfl_outlet_margin_m: Option<Real>,
    /// (D, mu_ref): every step at most D rho0 dx^2 / mu_ref, i.e. a viscous number
    /// dt mu_ref / (rho0 dx^2) of at most D (None, the default: no such limit). The split of
    /// the implicit viscosity from the pressure solves (pressure first, or the lagged split)
    /// carries an error that grows with that number (stop 29): a 3000 Pa s fluid leaving the
    /// V-funnel at 15 mm, free-slip walls, has 12.07 / 10.64 / 10.53 kg out at 6 s with 2.5 /
    /// 1.25 / 0.625 ms (D = 14.5 / 7.2 / 3.6), and series 1's VGM (median apparent viscosity
    /// 2000-3500 Pa s) empties at 7.11 / 7.80 / 7.80 s (stop 28's replica means). The step
    /// that converges a run falls as dx^2, which a fixed cap cannot give along a ladder of dx.
    /// mu_ref is a fixed value, not the field's: a limit from the particles' viscosity (its
    /// mean or median) ran away in the VGM V-funnel, since a shorter step raises the DFSPH
    /// pressure's drift part, the VGM's viscosity with it, and so shortens the step again,
    /// until it fell below min_dt_s within 0.08 s of the door (series 1 and 2 at 10 mm, series
    /// 2 at 15 mm). Which mu_ref stands for a material is an assumption of the caller's: at
    /// D = 7 and 3000 Pa s the VGM V-funnel is still not converged in the step at 20 and 10 mm
    /// (README, "Stop 29").
    pub max_viscous_number: Option<(Real, Real)>,
    /// Land on output (and gate) times with equal steps over the whole interval to them,
    /// dt = remaining / ceil(remaining / dt_cfl) (default true), instead of the last one or
    /// two steps sharing what is left (false, stops 1-23), which cut a 5 ms step to 2.7 ms
    /// before most outputs once the CFL limit had put the clock off the 5 ms grid: then the
    /// answer depended on how often the run wrote output (see `max_dt_growth` for why).
    pub even_output_steps: bool,
}

/// The pressure of a wall's dummy particle b seen by fluid particle i.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum WallPressure {
    /// p_b = p_i (pressure mirroring [Akinci2012]; the default). A linear pressure field is
    /// then not balanced next to a wall tangential to its gradient: the fluid's share of the
    /// kernel is truncated and the mirrored constant p_b adds nothing along the wall, so the
    /// particles beside a side wall of a resting column lack part of their support.
    #[default]
    Mirror,
    /// p_b = p_i + rho0 g . (x_b - x_i): the pressure extrapolated into the wall with the
    /// momentum balance of fluid at rest relative to a wall at rest (Adami, Hu & Adams 2012,
    /// J. Comput. Phys. 231, 7057, Eq. 27 with one fluid neighbour). The extra term does not
    /// depend on the pressure, so it is a force per particle computed once a step, added with
    /// the body force: a_i += -sum_b V_b (g . (x_b - x_i)) gradW_ib. A hydrostatic field is then
    /// balanced to first order at every particle (fluid and wall shares of the kernel's first
    /// moment add up to the identity). Assumes static walls and fluid at rest near them.
    Hydrostatic,
    /// As `Hydrostatic` with g - a_i in place of g, a_i the particle's acceleration over the
    /// last step ((v^n - v^(n-1)) / dt^(n-1), the step's start velocities): Adami's
    /// extrapolation with the fluid's own acceleration, so a particle falling freely beside a
    /// free-slip wall (a_i = g) is not held up by it. Static walls. An assumption of calib's.
    /// Near a wall that carries the fluid's weight by shear (a slow wall layer whose pressure is
    /// not hydrostatic) it adds a support the pressure does not have (stop 23: the V-funnel's
    /// outflow time 33-56 % longer at 20 and 15 mm).
    Relative,
    /// p_b = p_i - rho0 a_p,i . (x_b - x_i), a_p,i the particle's pressure acceleration over
    /// the last step (its divergence and density solves' impulses over dt plus this term):
    /// the pressure extrapolated with its own gradient, grad p / rho0 = -a_p, which is what
    /// Adami's g - a stands for where no stress divergence acts. At rest it is
    /// `Hydrostatic`, in a free fall zero, along a wall that carries the weight by shear
    /// (grad p = 0 along it) zero along the wall. The fixed point is exact: with the fluid's
    /// kernel share F and the wall's B = I - F, a_p = -F^T grad p / rho0 + B^T a_p gives a_p =
    /// -grad p / rho0; the lag converges at the rate of B (about one half next to a wall).
    /// An assumption of calib's.
    Pressure,
}

impl Default for SolverParams {
    fn default() -> Self {
        SolverParams {
            integrator: Integrator::Dfsph(DfsphParams::default()),
            viscosity: ViscosityParams::default(),
            cfl: 0.4,
            max_dt_s: 5e-3,
            min_dt_s: 1e-6,
            max_density_error: 0.05,
            wall_projection: true,
            coupling_iterations: 1,
            lagged_pressure: false,
            rheology_iterations: 1,
            rheology_pressure_filter_s: None,
            slip_drag_from_start_velocity: false,
            slip_drag_passes: 1,
            rheology_from_viscous_velocity: false,
            wall_pressure: WallPressure::Mirror,
            rheology_pressure_smoothing: false,
            max_dt_growth: DEFAULT_MAX_DT_GROWTH,
            cfl_outlet_margin_m: None,
            max_viscous_number: None,
            even_output_steps: true,
        }
    }
}

/// A resolved scene: particles, solids, probes, material and solver settings.
pub struct WorldSetup {
    /// Particle spacing dx, m.
    pub spacing: Real,
    /// Smoothing length h, m (support radius 2h).
    pub smoothing_length: Real,
    /// Rest density rho0, kg/m^3.
    pub rest_density: Real,
    /// Gravity (or any uniform body acceleration), m/s^2.
    pub gravity: Vec3,
    pub fluid_positions: Vec<Vec3>,
    /// Mass of each fluid particle, kg (None: rho0 dx^3). Its rest volume mass / rho0 sets
    /// the resting lattice the density is normalised by.
    pub particle_mass_kg: Option<Real>,
    /// Initial velocities, m/s (empty = at rest).
    pub fluid_velocities: Vec<Vec3>,
    /// Boundary (dummy) particles filling each solid to one support radius behind its surface.
    pub boundary_positions: Vec<Vec3>,
    /// Volume each boundary particle stands for, m^3 (its sampling spacing cubed).
    pub boundary_volume_m3: Real,
    /// For each boundary particle, the index of its solid in `solids`.
    pub boundary_solid: Vec<u32>,
    pub solids: Vec<SolidInfo>,
    /// The simulation box, m. A particle leaving it (non-periodic axes) is divergence.
    pub domain_min: Vec3,
    pub domain_max: Vec3,
    /// Periodic axes (x, y, z): positions wrap within the domain.
    pub periodic: [bool; 3],
    /// Fluid entering any of these half-spaces is removed, its mass counted as outflow.
    pub outlets: Vec<HalfSpace>,
    pub probes: Vec<Probe>,
    pub stop: StopConditions,
    pub distance: Option<Arc<dyn DistanceField>>,
    pub rheology: Arc<dyn Rheology>,
    pub params: SolverParams,
    /// Initial simulated time, s (negative for a settling phase before gates open at 0).
    pub start_time_s: Real,
}
