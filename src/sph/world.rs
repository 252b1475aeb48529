//! The simulated world: the particle state ([`Fluid`]), the solids, the methods (a
//! [`PressureMethod`], the implicit viscosity) and their workspace; `step()` reads like the
//! algorithm ([BK17] Alg. 1, SPlisHSPlasH's `TimeStepDFSPH::step`), one named stage a line.
//! Probes and samples are in `probes.rs`, the divergence checks and diagnostic access in
//! `diagnostics.rs`, the rheology and viscosity stages in `viscous.rs`, the walls in
//! `walls.rs`.

mod diagnostics;
mod probes;
mod viscous;
mod walls;

pub use super::strain_rate::MIN_CORRECTION_EIGENVALUE;
pub use diagnostics::SphError;
pub use probes::Sample;

use super::boundary::{along_normal, Boundary, NormalSpan};
use super::counters::{timed, Counters};
use super::fluid::{Fluid, ScalarWarm, Seed, VectorWarm};
use super::kernel::CubicSpline;
use super::neighbors::{CellIndex, Grid, PairList};
use super::pressure::{Dfsph, PressureMethod, SolveStats, Stage, Wcsph};
use super::reduce;
use super::setup::*;
use super::{Real, Rheology, Sym3, Vec3};
use rayon::prelude::*;
use std::sync::Arc;
use viscous::ImplicitViscosity;

/// sum_j W(x_ij) dx^3 over an infinite cubic lattice of spacing `dx`.
pub fn lattice_sum(kernel: &CubicSpline, dx: Real) -> Real {
    let n = (kernel.support_radius() / dx).ceil() as i64 + 1;
    let mut s = 0.0;
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n {
                s += kernel.w(Vec3::new(i as Real, j as Real, k as Real).norm() * dx);
            }
        }
    }
    s * dx.powi(3)
}

/// What one step did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepReport {
    pub time: Real,
    pub dt: Real,
    /// max |v| dt / dx.
    pub cfl: Real,
    pub pressure_iterations: usize,
    pub divergence_iterations: usize,
    pub viscosity_iterations: usize,
    pub density_error: Real,
    pub fluid_particles: usize,
}

/// Why `run` stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    EndTime,
    FluidGone,
    KineticEnergy,
    FluidFraction,
}

pub struct World {
    kernel: CubicSpline,
    spacing: Real,
    rest_density: Real,
    mass: Real,
    gravity: Vec3,
    grid: Grid,
    domain_min: Vec3,
    domain_max: Vec3,
    params: SolverParams,
    /// sum_j W_ij dx^3 over a cubic lattice (the resting density over rho0).
    lattice_density: Real,
    rheology: Arc<dyn Rheology>,
    distance: Option<Arc<dyn DistanceField>>,
    outlets: Vec<HalfSpace>,
    probes: Vec<Probe>,
    stop: StopConditions,
    // solids
    solids: Vec<SolidInfo>,
    solid_present: Vec<bool>,
    all_boundary_x: Vec<Vec3>,
    boundary_volume_m3: Real,
    all_boundary_solid: Vec<u32>,
    boundary: Boundary,
    /// Depth of each boundary particle behind the wall surface, m (from the scene's distance
    /// field; empty without one).
    boundary_depth: Vec<Real>,
    /// Wall normal of each boundary particle (into the fluid), from the distance field.
    boundary_normal: Vec<Vec3>,
    /// Coupling passes' scratch: v after the body force, v before a correction, the pressure
    /// impulse so far.
    scratch_vb: Vec<Vec3>,
    scratch_dv: Vec<Vec3>,
    scratch_impulse: Vec<Vec3>,
    /// The last step's pressure acceleration per particle, m/s^2
    /// ([`SolverParams::lagged_pressure`]; moves with the particles). The optional warm arrays
    /// are registered only when their option is on, so no step permutes an unused one.
    pressure_lag: Option<VectorWarm>,
    /// The moving average of the pressure the rheology reads, Pa
    /// ([`SolverParams::rheology_pressure_filter_s`]; moves with the particles).
    pressure_mean: Option<ScalarWarm>,
    /// The last step's velocity after its viscosity solve, before its pressure correction
    /// ([`SolverParams::rheology_from_viscous_velocity`]; moves with the particles).
    viscous_velocity: Option<VectorWarm>,
    /// The rheology state at the step's start (`rheology_iterations` > 1).
    scratch_state: Vec<super::rheology::StateSlots>,
    /// The step's start velocity (`slip_drag_from_start_velocity`).
    scratch_vn: Vec<Vec3>,
    /// `slip_drag_passes`: the velocity each pass starts from, and the last pass's solution.
    scratch_slip_start: Vec<Vec3>,
    scratch_slip_v: Vec<Vec3>,
    /// The last step's start velocity ([`WallPressure::Relative`]; moves with the particles).
    start_velocity: Option<VectorWarm>,
    /// The last step's pressure acceleration ([`WallPressure::Pressure`]; moves with the
    /// particles), and this step's as it is summed.
    pressure_accel: Option<VectorWarm>,
    scratch_pacc: Vec<Vec3>,
    scratch_pv: Vec<Vec3>,
    /// The acceleration g'_i that this step's wall pressure extrapolation used per particle
    /// (empty with [`WallPressure::Mirror`]); [`World::pressure_force_on`] reads it.
    wall_gravity: Vec<Vec3>,
    /// This step's extrapolated wall pressure acceleration per particle.
    scratch_wall_accel: Vec<Vec3>,
    /// The pressure the rheology reads when smoothed (`rheology_pressure_smoothing`).
    scratch_pressure: Vec<Real>,
    // state
    pub fluid: Fluid,
    time: Real,
    steps: u64,
    initial_particles: usize,
    outflow_mass: Real,
    /// Particles put back on a wall surface so far, and the deepest correction, m.
    wall_corrections: u64,
    wall_correction_max_m: Real,
    /// The last step's report (its dt is the next step's `last_dt`).
    last: StepReport,
    // methods
    pressure: Box<dyn PressureMethod>,
    viscosity: ImplicitViscosity,
    // workspace
    cells: CellIndex,
    fluid_pairs: PairList,
    boundary_pairs: PairList,
    scratch_keys: Vec<u32>,
    scratch_perm: Vec<u32>,
    scratch_rho_b: Vec<Real>,
    scratch_rho_f: Vec<Real>,
    scratch_mass: Vec<Real>,
    scratch_strain: Vec<Sym3>,
    scratch_norm_rho: Vec<Real>,
    scratch_depth: Vec<Real>,
    pub counters: Counters,
}

/// The world's [`Hood`](super::neighbors::Hood), borrowing its fields one by one (so the
/// methods and the fluid's other fields can be borrowed mutably beside it).
macro_rules! hood {
    ($w:expr) => {
        $crate::sph::neighbors::Hood {
            fluid: &$w.fluid_pairs,
            boundary: &$w.boundary_pairs,
            boundary_volume: &$w.boundary.volume,
            boundary_normal: &$w.boundary_normal,
        }
    };
}
use hood;

/// The [`Stage`] a pressure method reads, borrowing the world's fields one by one (so the
/// method and the fluid can be borrowed mutably beside it).
macro_rules! stage {
    ($w:expr) => {
        Stage {
            hood: hood!($w),
            normalised_density: &$w.scratch_norm_rho,
            mass: $w.mass,
            rest_density: $w.rest_density,
            smoothing_length: $w.kernel.smoothing_length(),
            time: $w.time,
        }
    };
}

/// The largest speed over the particles farther than `margin` (m) upstream of every outlet
/// (a particle on the outlet's upstream side within `margin` of it does not count), m/s; 0
/// when none counts. Chunk-ordered, so the same at any thread count.
fn cfl_speed_of(v: &[Vec3], x: &[Vec3], outlets: &[HalfSpace], margin: Real) -> Real {
    let (m, _) = reduce::max_with_index(v.len(), |i| {
        if outlets.iter().any(|o| o.signed(x[i]) > -margin) {
            0.0
        } else {
            v[i].norm2()
        }
    });
    m.max(0.0).sqrt()
}

/// The longest step with a viscous number dt mu_ref / (rho0 dx^2) of at most `d_max`
/// ([`SolverParams::max_viscous_number`]); infinite without a viscosity to limit it.
fn viscous_limit(d_max: Real, mu_ref: Real, rest_density: Real, dx: Real) -> Real {
    if mu_ref > 0.0 {
        d_max * rest_density * dx * dx / mu_ref
    } else {
        Real::INFINITY
    }
}

/// The step `dt` the CFL rule and the cap allow, limited to `1 + growth` times the last step
/// `last_dt` (none before the first): it grows slowly and shrinks at once
/// (`SolverParams::max_dt_growth`). The limit is on the step taken, landing included: a
/// step cut to land on an output time grows back at the same rate (stop 24: limited on the
/// step before landing instead, the series 2 V-funnel at 10 mm emptied at 10.92 s instead of
/// 11.88 s, the 20 and 15 mm runs unchanged within 0.1 %).
fn grown(dt: Real, last_dt: Real, growth: Real) -> Real {
    if last_dt > 0.0 {
        dt.min(last_dt * (1.0 + growth))
    } else {
        dt
    }
}

/// The step that lands on a target `remaining` s away, from the allowed step `dt`. `even`
/// (`SolverParams::even_output_steps`): equal steps over all that is left, ceil(remaining /
/// dt) of them. Otherwise (stops 1-23) the last one or two steps share it.
fn landed(dt: Real, remaining: Real, even: bool) -> Real {
    if remaining <= 0.0 {
        return dt;
    }
    if even {
        let n = (remaining / dt * (1.0 - 1e-9)).ceil().max(1.0);
        remaining / n
    } else if remaining <= dt * (1.0 + 1e-9) {
        remaining
    } else if remaining < 2.0 * dt {
        0.5 * remaining
    } else {
        dt
    }
}

impl World {
    pub fn new(setup: WorldSetup) -> Result<World, SphError> {
        check_setup(&setup)?;
        let kernel = CubicSpline::new(setup.smoothing_length);
        let grid = Grid::new(
            setup.domain_min,
            setup.domain_max,
            kernel.support_radius(),
            setup.periodic,
        )
        .map_err(SphError::Setup)?;
        let n = setup.fluid_positions.len();
        let (v0, mass) = initial_velocities_and_mass(&setup)?;
        // the spacing of a cubic lattice whose cells hold one particle at rest density
        let rest_spacing = (mass / setup.rest_density).cbrt();
        let state = setup.rheology.initial_state();
        let seeds: Vec<Seed> = (0..n)
            .map(|i| Seed {
                x: grid.wrap(setup.fluid_positions[i]),
                v: v0[i],
                id: i as u32,
                rest_density: setup.rest_density,
                state,
            })
            .collect();
        let mut fluid = Fluid::new(&seeds);
        let pressure: Box<dyn PressureMethod> = match &setup.params.integrator {
            Integrator::Dfsph(p) => Box::new(Dfsph::new(p.clone(), &mut fluid)),
            Integrator::Wcsph(p) => Box::new(Wcsph::new(p.clone())),
        };
        let solid_present: Vec<bool> = setup
            .solids
            .iter()
            .map(|s| s.remove_at_s.is_none_or(|t| t > setup.start_time_s))
            .collect();
        let boundary = Boundary::new(
            &grid,
            setup.boundary_volume_m3,
            setup.rest_density,
            &setup.boundary_positions,
            &setup.boundary_solid,
            &solid_present,
        );
        let viscosity = ImplicitViscosity::new(
            &kernel,
            setup.spacing,
            setup.boundary_volume_m3,
            &setup.params.viscosity.wall_law,
            &mut fluid,
        );
        let p = &setup.params;
        let pressure_lag = p.lagged_pressure.then(|| fluid.register_vector());
        let pressure_mean = p
            .rheology_pressure_filter_s
            .is_some()
            .then(|| fluid.register_scalar());
        let viscous_velocity = (p.lagged_pressure && p.rheology_from_viscous_velocity)
            .then(|| fluid.register_vector());
        let start_velocity =
            (p.wall_pressure == WallPressure::Relative).then(|| fluid.register_vector());
        let pressure_accel =
            (p.wall_pressure == WallPressure::Pressure).then(|| fluid.register_vector());
        let w = World {
            start_velocity,
            pressure_accel,
            scratch_pacc: Vec::new(),
            scratch_pv: Vec::new(),
            wall_gravity: Vec::new(),
            scratch_wall_accel: Vec::new(),
            scratch_pressure: Vec::new(),
            viscous_velocity,
            pressure_mean,
            pressure_lag,
            kernel,
            spacing: setup.spacing,
            rest_density: setup.rest_density,
            mass,
            gravity: setup.gravity,
            grid,
            domain_min: setup.domain_min,
            domain_max: setup.domain_max,
            params: setup.params,
            pressure,
            viscosity,
            lattice_density: lattice_sum(&kernel, rest_spacing),
            rheology: setup.rheology,
            distance: setup.distance,
            outlets: setup.outlets,
            probes: setup.probes,
            stop: setup.stop,
            solids: setup.solids,
            solid_present,
            all_boundary_x: setup.boundary_positions,
            boundary_volume_m3: setup.boundary_volume_m3,
            all_boundary_solid: setup.boundary_solid,
            boundary,
            boundary_depth: Vec::new(),
            boundary_normal: Vec::new(),
            scratch_vb: Vec::new(),
            scratch_dv: Vec::new(),
            scratch_impulse: Vec::new(),
            scratch_state: Vec::new(),
            scratch_vn: Vec::new(),
            scratch_slip_start: Vec::new(),
            scratch_slip_v: Vec::new(),
            fluid,
            cells: CellIndex::default(),
            fluid_pairs: PairList::default(),
            boundary_pairs: PairList::default(),
            scratch_keys: Vec::new(),
            scratch_perm: Vec::new(),
            scratch_rho_b: Vec::new(),
            scratch_rho_f: Vec::new(),
            scratch_mass: Vec::new(),
            scratch_strain: Vec::new(),
            scratch_norm_rho: Vec::new(),
            time: setup.start_time_s,
            steps: 0,
            initial_particles: n,
            outflow_mass: 0.0,
            wall_corrections: 0,
            wall_correction_max_m: 0.0,
            scratch_depth: Vec::new(),
            last: StepReport::default(),
            counters: Counters::default(),
        };
        let mut w = w;
        w.update_boundary_depth();
        w.check_state()?;
        Ok(w)
    }

    pub fn time(&self) -> Real {
        self.time
    }
    pub fn mass(&self) -> Real {
        self.mass
    }
    pub fn spacing(&self) -> Real {
        self.spacing
    }
    pub fn rest_density(&self) -> Real {
        self.rest_density
    }
    pub fn initial_particles(&self) -> usize {
        self.initial_particles
    }
    pub fn outflow_mass(&self) -> Real {
        self.outflow_mass
    }
    pub fn boundary_positions(&self) -> &[Vec3] {
        &self.boundary.x
    }
    pub fn probes(&self) -> &[Probe] {
        &self.probes
    }
    pub fn rheology(&self) -> &dyn Rheology {
        self.rheology.as_ref()
    }
    pub fn last_step(&self) -> &StepReport {
        &self.last
    }
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// One time step, landing exactly on `target` time when it is near (output times): the
    /// last one or two steps before it share the gap, so no sliver step is taken.
    pub fn step(&mut self, target: Real) -> Result<StepReport, SphError> {
        let last_dt = self.last.dt;
        self.update_solids();
        let mut c = std::mem::take(&mut self.counters);
        timed(&mut c.neighbors, || self.neighbor_search());
        self.wall_pressure_gravity(last_dt);
        self.track_pressure_start();
        let div = timed(&mut c.divergence, || self.divergence_solve(last_dt));
        self.track_pressure_end(last_dt);
        let dt = self.time_step(target, last_dt)?;
        // Operator splitting (the default; `lagged_pressure` is the other): body force, then
        // pressure, then viscosity. The pressure sees the
        // body force first, so a resting column is carried by pressure alone; had the implicit
        // viscosity seen v + g dt first, no-slip walls would take part of the weight (about
        // 10 % in a 0.1 m column at 50 Pa s), an artefact of the split, not physics. A
        // divergence-free body force (Poiseuille) passes the pressure solve untouched, so
        // steady shear flows keep the exact balance -L v = G.
        let viscous = self.viscous_velocity.is_some() && self.steps > 0;
        timed(&mut c.rheology, || self.update_rheology(dt, viscous));
        if self.params.slip_drag_from_start_velocity {
            self.scratch_vn.clear();
            self.scratch_vn.extend_from_slice(&self.fluid.v);
        }
        self.apply_body_force(dt);
        let (pres, vit) = if let Some(h) = self.pressure_lag {
            self.lagged_pressure_split(h, dt, &mut c)
        } else {
            self.pressure_first_split(dt, &mut c)
        };
        self.filter_pressure(dt);
        if let Some(h) = self.pressure_accel {
            self.fluid
                .warm
                .vector_mut(h)
                .copy_from_slice(&self.scratch_pacc);
        }
        let r = timed(&mut c.advect, || self.advect(dt));
        c.steps += 1;
        c.viscosity_iterations += vit as u64;
        c.pressure_iterations += pres.iterations as u64;
        c.divergence_iterations += div.iterations as u64;
        c.particle_steps += self.fluid.len() as u64;
        self.counters = c;
        r?;
        let vmax = self.max_speed().0;
        self.last = StepReport {
            time: self.time,
            dt,
            cfl: vmax * dt / self.spacing,
            pressure_iterations: pres.iterations,
            divergence_iterations: div.iterations,
            viscosity_iterations: vit,
            density_error: pres.error,
            fluid_particles: self.fluid.len(),
        };
        if pres.error > self.params.max_density_error {
            return Err(self.diverged(0, "average density error", pres.error));
        }
        Ok(self.last)
    }

    /// The pressure, then the viscosity (stops 1-21), with `coupling_iterations` - 1 further
    /// passes. Returns the pressure's stats and the viscosity iterations.
    fn pressure_first_split(&mut self, dt: Real, c: &mut Counters) -> (SolveStats, usize) {
        let passes = self.params.coupling_iterations.max(1);
        if passes > 1 {
            self.scratch_vb.clear();
            self.scratch_vb.extend_from_slice(&self.fluid.v);
        }
        let mut pres = timed(&mut c.pressure, || self.pressure_solve(dt));
        if passes > 1 {
            // the pressure impulse so far, J = v - v_b
            let (v, vb) = (&self.fluid.v, &self.scratch_vb);
            self.scratch_impulse.clear();
            self.scratch_impulse
                .par_extend(v.par_iter().zip(vb.par_iter()).map(|(&a, &b)| a - b));
        }
        let mut vit = timed(&mut c.viscosity, || self.viscosity_solve(dt));
        for _ in 1..passes {
            // the pressure's increment on the velocity the viscosity left, then the viscosity
            // again from the step's start with the total pressure impulse
            self.scratch_dv.clear();
            self.scratch_dv.extend_from_slice(&self.fluid.v);
            let st = timed(&mut c.pressure, || self.correction_solve(dt));
            pres.iterations += st.iterations;
            pres.error = st.error;
            if st.skipped {
                // converged: the velocity the viscosity left is within the tolerance
                break;
            }
            let (v, before, vb) = (&mut self.fluid.v, &self.scratch_dv, &self.scratch_vb);
            v.par_iter_mut()
                .zip(before.par_iter().zip(vb.par_iter()))
                .zip(self.scratch_impulse.par_iter_mut())
                .for_each(|((vi, (&b, &s)), j)| {
                    *j += *vi - b;
                    *vi = s + *j;
                });
            vit += timed(&mut c.viscosity, || self.viscosity_solve(dt));
        }
        (pres, vit)
    }

    /// [`SolverParams::rheology_pressure_filter_s`]: p_bar += min(dt / tau, 1) (p - p_bar).
    fn filter_pressure(&mut self, dt: Real) {
        if let (Some(tau), Some(h)) = (self.params.rheology_pressure_filter_s, self.pressure_mean) {
            let w = (dt / tau).min(1.0);
            let f = &mut self.fluid;
            f.warm
                .scalar_mut(h)
                .par_iter_mut()
                .zip(f.p.par_iter())
                .for_each(|(m, &p)| *m += w * (p - *m));
        }
    }

    /// [`SolverParams::lagged_pressure`]: v += dt a_p; viscosity; v -= dt a_p; the pressure;
    /// a_p = its impulse over dt.
    fn lagged_pressure_split(
        &mut self,
        h: VectorWarm,
        dt: Real,
        c: &mut Counters,
    ) -> (SolveStats, usize) {
        let f = &mut self.fluid;
        f.v.par_iter_mut()
            .zip(f.warm.vector(h).par_iter())
            .for_each(|(v, &a)| *v += a * dt);
        let passes = self.params.rheology_iterations.max(1);
        if passes > 1 {
            self.scratch_dv.clear();
            self.scratch_dv.extend_from_slice(&self.fluid.v);
            self.scratch_state.clear();
            self.scratch_state.extend_from_slice(&self.fluid.state);
        }
        let mut vit = timed(&mut c.viscosity, || self.viscosity_solve(dt));
        for _ in 1..passes {
            // the rheology at the velocity the viscosity left, from the step's start state;
            // then the viscosity again from the step's start velocity
            self.fluid.state.copy_from_slice(&self.scratch_state);
            timed(&mut c.rheology, || self.update_rheology(dt, false));
            self.fluid.v.copy_from_slice(&self.scratch_dv);
            vit += timed(&mut c.viscosity, || self.viscosity_solve(dt));
        }
        if let Some(hv) = self.viscous_velocity {
            let f = &mut self.fluid;
            f.warm.vector_mut(hv).copy_from_slice(&f.v);
        }
        let f = &mut self.fluid;
        f.v.par_iter_mut()
            .zip(f.warm.vector(h).par_iter())
            .for_each(|(v, &a)| *v -= a * dt);
        self.scratch_vb.clear();
        self.scratch_vb.extend_from_slice(&self.fluid.v);
        let pres = timed(&mut c.pressure, || self.pressure_solve(dt));
        let inv = 1.0 / dt;
        let (v, vb) = (&self.fluid.v, &self.scratch_vb);
        self.fluid
            .warm
            .vector_mut(h)
            .par_iter_mut()
            .zip(v.par_iter().zip(vb.par_iter()))
            .for_each(|(a, (&v, &b))| *a = (v - b) * inv);
        (pres, vit)
    }

    /// Sort fluid by cell, build fluid-fluid and fluid-boundary lists, density by summation.
    fn neighbor_search(&mut self) {
        self.cells.sort(
            &self.grid,
            &self.fluid.x,
            &mut self.scratch_keys,
            &mut self.scratch_perm,
        );
        let perm = std::mem::take(&mut self.scratch_perm);
        self.fluid.permute(&perm);
        self.scratch_perm = perm;
        let n = self.fluid.len();
        // per-step buffers reused across steps (no allocation in the step loop)
        self.scratch_mass.clear();
        self.scratch_mass.resize(n, self.mass);
        self.scratch_rho_f.resize(n, 0.0);
        let mvec = &self.scratch_mass;
        let rho_f = &mut self.scratch_rho_f;
        self.fluid_pairs.build(
            &self.grid,
            &self.kernel,
            &self.fluid.x,
            &self.fluid.x,
            &self.cells,
            true,
            mvec,
            rho_f,
        );
        self.scratch_rho_b.resize(n, 0.0);
        self.boundary_pairs.build(
            &self.grid,
            &self.kernel,
            &self.fluid.x,
            &self.boundary.x,
            &self.boundary.cells,
            false,
            &self.boundary.mass,
            &mut self.scratch_rho_b,
        );
        if self.pressure.sums_density() {
            let w0 = self.mass * self.kernel.w(0.0);
            let rb = &self.scratch_rho_b;
            self.fluid
                .rho
                .par_iter_mut()
                .zip(rho_f.par_iter())
                .enumerate()
                .for_each(|(i, (r, &f))| *r = w0 + f + rb[i]);
        }
        // Normalised by the density of the resting lattice (sum W V = 0.997 at h = 1.3 dx, not
        // 1), so that a particle in a resting lattice is exactly at rest density and a closed
        // periodic box is not asked to compress by 0.3 %.
        let inv = 1.0 / (self.rest_density * self.lattice_density);
        self.scratch_norm_rho.clear();
        self.scratch_norm_rho
            .par_extend(self.fluid.rho.par_iter().map(|r| r * inv));
    }

    /// The pressure method's stage before dt is chosen (DFSPH: factors and the divergence-free
    /// solve over `last_dt`).
    fn divergence_solve(&mut self, last_dt: Real) -> SolveStats {
        self.pressure
            .divergence_stage(&stage!(self), &mut self.fluid, last_dt)
    }

    /// The pressure over dt: corrects the velocities, sets the pressures.
    fn pressure_solve(&mut self, dt: Real) -> SolveStats {
        self.track_pressure_start();
        let st = self
            .pressure
            .pressure_stage(&stage!(self), &mut self.fluid, dt);
        self.track_pressure_end(dt);
        st
    }

    /// [`WallPressure::Pressure`]: the velocity before a pressure stage.
    fn track_pressure_start(&mut self) {
        if self.pressure_accel.is_some() {
            self.scratch_pv.clear();
            self.scratch_pv.extend_from_slice(&self.fluid.v);
        }
    }

    /// [`WallPressure::Pressure`]: adds the stage's impulse over `dt` to this step's pressure
    /// acceleration (the divergence stage starts the sum).
    fn track_pressure_end(&mut self, dt: Real) {
        if self.pressure_accel.is_none() {
            return;
        }
        let n = self.fluid.len();
        if self.scratch_pacc.len() != n {
            self.scratch_pacc.clear();
            self.scratch_pacc.resize(n, Vec3::ZERO);
        }
        let inv = if dt > 0.0 { 1.0 / dt } else { 0.0 };
        let (v, b) = (&self.fluid.v, &self.scratch_pv);
        self.scratch_pacc
            .par_iter_mut()
            .zip(v.par_iter().zip(b.par_iter()))
            .for_each(|(a, (&v, &b))| *a += (v - b) * inv);
    }

    /// A coupling pass's pressure correction over dt (see `SolverParams::coupling_iterations`).
    fn correction_solve(&mut self, dt: Real) -> SolveStats {
        self.pressure
            .correction_stage(&stage!(self), &mut self.fluid, dt)
    }

    /// CFL time step, dt = cfl dx / v_max, within [min_dt, max_dt], and the pressure method's
    /// own limit (WCSPH's acoustic one), at most `1 + max_dt_growth` times the last step, then
    /// landing on `target` or a gate time; `last_dt` is the last step's (0 before the first).
    fn time_step(&self, target: Real, last_dt: Real) -> Result<Real, SphError> {
        let vmax = self.cfl_speed();
        let g = self.gravity.norm();
        let v_eff = vmax + g * last_dt.max(self.params.min_dt_s);
        let mut dt = if v_eff > 0.0 {
            self.params.cfl * self.spacing / v_eff
        } else {
            self.params.max_dt_s
        };
        if let Some(limit) = self.pressure.max_dt(self.kernel.smoothing_length(), vmax) {
            dt = dt.min(limit);
        }
        if let Some((d_max, mu_ref)) = self.params.max_viscous_number {
            dt = dt.min(viscous_limit(
                d_max,
                mu_ref,
                self.rest_density,
                self.spacing,
            ));
        }
        dt = dt.min(self.params.max_dt_s);
        if dt < self.params.min_dt_s {
            let (v, i) = self.max_speed();
            return Err(self.diverged(i, "speed (time step below min_dt_s)", v));
        }
        dt = grown(dt, last_dt, self.params.max_dt_growth);
        // land on gate times
        let mut target = target;
        for (k, s) in self.solids.iter().enumerate() {
            if let Some(t) = s.remove_at_s {
                if self.solid_present[k] && t > self.time {
                    if self.params.even_output_steps {
                        target = target.min(t);
                    } else {
                        dt = dt.min(t - self.time);
                    }
                }
            }
        }
        let remaining = target - self.time;
        Ok(landed(dt, remaining, self.params.even_output_steps))
    }

    /// The largest speed of the particles that count for the CFL limit (all but those within
    /// [`SolverParams::cfl_outlet_margin_m`] upstream of an outlet).
    fn cfl_speed(&self) -> Real {
        match self.params.cfl_outlet_margin_m {
            None => self.max_speed().0,
            Some(m) => cfl_speed_of(&self.fluid.v, &self.fluid.x, &self.outlets, m),
        }
    }

    fn max_speed(&self) -> (Real, usize) {
        let v = &self.fluid.v;
        let (m, i) = reduce::max_with_index(v.len(), |i| v[i].norm2());
        (m.max(0.0).sqrt(), i)
    }

    /// v += dt g (and the extrapolated wall pressure's acceleration, see
    /// [`SolverParams::wall_pressure`]).
    fn apply_body_force(&mut self, dt: Real) {
        let g = self.gravity;
        if self.wall_gravity.is_empty() {
            self.fluid.v.par_iter_mut().for_each(|v| *v += g * dt);
            return;
        }
        self.wall_pressure_acceleration();
        self.fluid
            .v
            .par_iter_mut()
            .zip(self.scratch_wall_accel.par_iter())
            .for_each(|(v, &a)| *v += (g + a) * dt);
        if self.pressure_accel.is_some() {
            self.scratch_pacc
                .par_iter_mut()
                .zip(self.scratch_wall_accel.par_iter())
                .for_each(|(p, &a)| *p += a);
        }
    }

    /// x += dt v; path length; periodic wrap; outlets; divergence checks.
    fn advect(&mut self, dt: Real) -> Result<(), SphError> {
        let grid = &self.grid;
        let f = &mut self.fluid;
        f.x.par_iter_mut()
            .zip(f.v.par_iter())
            .zip(f.path.par_iter_mut())
            .for_each(|((x, &v), s)| {
                *x = grid.wrap(*x + v * dt);
                *s += v.norm() * dt;
            });
        self.time += dt;
        self.steps += 1;
        self.keep_out_of_walls();
        if !self.outlets.is_empty() {
            let keep: Vec<bool> = self
                .fluid
                .x
                .par_iter()
                .map(|&x| !self.outlets.iter().any(|o| o.contains(x)))
                .collect();
            let removed = keep.iter().filter(|k| !**k).count();
            if removed > 0 {
                self.outflow_mass += removed as Real * self.mass;
                self.fluid.retain(&keep);
            }
        }
        self.check_state()
    }

    /// Runs until `end_time` (or a stop condition), calling `on_sample` at the start, every
    /// `output_interval` and at the end, and `on_step` after every step.
    pub fn run(
        &mut self,
        end_time: Real,
        output_interval: Real,
        on_sample: &mut dyn FnMut(&World, &Sample),
        on_step: &mut dyn FnMut(&World, &StepReport),
    ) -> Result<StopReason, SphError> {
        let eps = 1e-9 * output_interval.max(1e-9);
        let t0 = self.time;
        on_sample(self, &self.sample());
        let mut k = 1u64;
        let mut last_sampled = t0;
        loop {
            if let Some(r) = self.stop_reason(end_time, eps) {
                if self.time > last_sampled + eps {
                    on_sample(self, &self.sample());
                }
                return Ok(r);
            }
            let next = t0 + k as Real * output_interval;
            let remaining = next.min(end_time) - self.time;
            // land exactly on output times; the last two steps before one share the gap
            // land exactly on output times with equal steps (no sliver step before an output)
            let r = self.step(self.time + remaining)?;
            on_step(self, &r);
            if self.time >= next - eps {
                on_sample(self, &self.sample());
                last_sampled = self.time;
                k += 1;
            }
        }
    }

    fn stop_reason(&self, end_time: Real, eps: Real) -> Option<StopReason> {
        if self.time >= end_time - eps {
            return Some(StopReason::EndTime);
        }
        if self.stop.when_fluid_gone && self.fluid.is_empty() {
            return Some(StopReason::FluidGone);
        }
        if self.time >= self.stop.min_time_s && self.steps > 0 {
            if let Some(ke) = self.stop.kinetic_energy_below_j {
                if self.sample().kinetic_energy < ke {
                    return Some(StopReason::KineticEnergy);
                }
            }
            if let Some(fr) = self.stop.fluid_fraction_below {
                if (self.fluid.len() as Real) < fr * self.initial_particles as Real {
                    return Some(StopReason::FluidFraction);
                }
            }
        }
        None
    }
}

/// The checks of a [`WorldSetup`] that [`World::new`] makes before building anything.
fn check_setup(setup: &WorldSetup) -> Result<(), SphError> {
    let bad = |m: String| Err(SphError::Setup(m));
    if !(setup.spacing > 0.0) || !(setup.smoothing_length > 0.0) || !(setup.rest_density > 0.0) {
        return bad("spacing, smoothing length and rest density must be > 0".into());
    }
    if !(setup.boundary_volume_m3 > 0.0) {
        return bad("boundary particle volume must be > 0".into());
    }
    if setup.fluid_positions.is_empty() {
        return bad("no fluid particles".into());
    }
    if setup.boundary_positions.len() != setup.boundary_solid.len() {
        return bad("boundary_positions and boundary_solid differ in length".into());
    }
    if setup
        .boundary_solid
        .iter()
        .any(|&s| s as usize >= setup.solids.len())
    {
        return bad("a boundary particle names a solid that does not exist".into());
    }
    if !setup.fluid_velocities.is_empty()
        && setup.fluid_velocities.len() != setup.fluid_positions.len()
    {
        return bad("fluid_velocities must be empty or one per particle".into());
    }
    Ok(())
}

/// The initial fluid velocities (zero unless given) and the particle mass (given, or rest
/// density x spacing^3).
fn initial_velocities_and_mass(setup: &WorldSetup) -> Result<(Vec<Vec3>, Real), SphError> {
    let n = setup.fluid_positions.len();
    let v0 = if setup.fluid_velocities.is_empty() {
        vec![Vec3::ZERO; n]
    } else {
        setup.fluid_velocities.clone()
    };
    let mass = match setup.particle_mass_kg {
        Some(m) if m.is_finite() && m > 0.0 => m,
        Some(m) => {
            return Err(SphError::Setup(format!(
                "particle mass must be finite and > 0, not {m}"
            )))
        }
        None => setup.rest_density * setup.spacing.powi(3),
    };
    Ok((v0, mass))
}

#[cfg(test)]
mod step_tests {
    use super::{cfl_speed_of, grown, landed, viscous_limit, HalfSpace, Real, Vec3};

    #[test]
    fn the_viscous_number_caps_the_step_as_dx_squared() {
        // D = 7 at 3000 Pa s, rho0 = 2322.3 kg/m^3, dx = 15 mm:
        // dt = 7 x 2322.3 x 0.015^2 / 3000 = 1.2192 ms (the V-funnel of stop 29)
        let dt = viscous_limit(7.0, 3000.0, 2322.3, 0.015);
        let want = 7.0 * 2322.3 * 0.015 * 0.015 / 3000.0;
        assert!((dt - want).abs() < 1e-15, "{dt} vs {want}");
        assert!((dt - 1.2192e-3).abs() < 1e-7, "{dt}");
        // half the spacing: a quarter of the step
        let q = viscous_limit(7.0, 3000.0, 2322.3, 0.0075);
        assert!((q / dt - 0.25).abs() < 1e-12, "{q}");
        assert_eq!(
            viscous_limit(7.0, 0.0, 1000.0, 0.01),
            Real::INFINITY,
            "inviscid: no limit"
        );
    }

    #[test]
    fn particles_near_an_outlet_do_not_set_the_cfl_speed() {
        // an outlet removing below z = -0.06; a jet particle at z = -0.05 falls at 1.2 m/s,
        // the bulk above moves at 0.4 m/s
        let outlet = HalfSpace::new(Vec3::new(0.0, 0.0, -0.06), Vec3::new(0.0, 0.0, -1.0));
        let x = [Vec3::new(0.0, 0.0, 0.1), Vec3::new(0.0, 0.0, -0.05)];
        let v = [Vec3::new(0.0, 0.4, 0.0), Vec3::new(0.0, 0.0, -1.2)];
        let o = [outlet];
        assert!((cfl_speed_of(&v, &x, &o, 0.06) - 0.4).abs() < 1e-15);
        assert!(
            (cfl_speed_of(&v, &x, &o, 0.0) - 1.2).abs() < 1e-15,
            "margin 0: all count"
        );
        assert_eq!(
            cfl_speed_of(&v[1..], &x[1..], &o, 0.06),
            0.0,
            "only the jet: 0"
        );
    }

    #[test]
    fn the_step_grows_by_at_most_the_growth_and_shrinks_at_once() {
        assert!((grown(5e-3, 1e-3, 0.05) - 1.05e-3).abs() < 1e-18);
        assert_eq!(
            grown(5e-3, 0.0, 0.05),
            5e-3,
            "no limit before the first step"
        );
        assert_eq!(grown(2e-3, 4e-3, 0.05), 2e-3, "a shrink is not held back");
        assert_eq!(grown(5e-3, 1e-3, 1e9), 5e-3, "1e9: no limit");
    }

    #[test]
    fn even_landing_spreads_the_rest_over_equal_steps() {
        // 0.1 s with a step of 4.9 ms allowed: 21 steps of 4.762 ms, where the old rule took
        // 19 of 4.9 ms and two of 3.45 ms
        let dt = landed(4.9e-3, 0.1, true);
        assert!((dt - 0.1 / 21.0).abs() < 1e-15, "{dt}");
        assert_eq!(landed(4.9e-3, 6.9e-3, false), 3.45e-3);
        // on the grid: the allowed step
        let n: Real = 0.1 / landed(5e-3, 0.1, true);
        assert!((n - 20.0).abs() < 1e-9, "{n}");
        // the old rule away from a target: the allowed step
        assert_eq!(landed(5e-3, 0.1, false), 5e-3);
        assert_eq!(landed(5e-3, 4e-3, false), 4e-3);
    }
}
