//! Pressure integrators: DFSPH (default) and WCSPH (reference), behind one [`PressureMethod`].
pub mod dfsph;
pub mod wcsph;
pub use dfsph::{Dfsph, SolveStats};
pub use wcsph::Wcsph;

use crate::sph::fluid::Fluid;
use crate::sph::neighbors::Hood;
use crate::sph::Real;

/// What a pressure method reads of the world in a stage.
pub struct Stage<'a> {
    pub hood: Hood<'a>,
    /// rho_i / (rho0 x the resting lattice's sum_j W_ij dx^3): 1 at rest (DFSPH's density).
    pub normalised_density: &'a [Real],
    /// Fluid particle mass, kg.
    pub mass: Real,
    /// Rest density rho0, kg/m^3.
    pub rest_density: Real,
    /// Kernel smoothing length, m.
    pub smoothing_length: Real,
    /// Simulated time at the start of the step, s.
    pub time: Real,
}

impl Stage<'_> {
    /// Rest volume of a fluid particle m / rho0, m^3.
    pub fn volume(&self) -> Real {
        self.mass / self.rest_density
    }
}

/// A pressure method: the stages of `World::step` that belong to it, with its own parameters,
/// warm starts (registered in the [`Fluid`]) and scratch.
pub trait PressureMethod: Send + Sync {
    /// Whether the neighbour search sets the densities by summation (DFSPH); otherwise the
    /// method integrates them itself (WCSPH).
    fn sums_density(&self) -> bool;

    /// After the neighbour search, before dt is chosen: DFSPH's factors and its divergence-free
    /// solve over the last step's `last_dt` (0 before the first step), s.
    fn divergence_stage(
        &mut self,
        _stage: &Stage<'_>,
        _fluid: &mut Fluid,
        _last_dt: Real,
    ) -> SolveStats {
        SolveStats::default()
    }

    /// The method's own limit on dt at the largest particle speed `max_speed` (m/s), s.
    fn max_dt(&self, _smoothing_length: Real, _max_speed: Real) -> Option<Real> {
        None
    }

    /// The pressure over `dt` (s): corrects `fluid.v` and sets `fluid.p`. Returns the
    /// iterations and the average relative density error.
    fn pressure_stage(&mut self, stage: &Stage<'_>, fluid: &mut Fluid, dt: Real) -> SolveStats;

    /// A further pressure correction over `dt` on the velocity the viscosity left (a coupling
    /// pass): corrects `fluid.v` by the increment of the pressure and sets `fluid.p` to the
    /// total. The default repeats [`PressureMethod::pressure_stage`].
    fn correction_stage(&mut self, stage: &Stage<'_>, fluid: &mut Fluid, dt: Real) -> SolveStats {
        self.pressure_stage(stage, fluid, dt)
    }

    /// Whether the method projects each boundary particle's term onto its wall's normal (then
    /// the wall forces are measured so too).
    fn projects_wall_terms(&self) -> bool {
        false
    }

    /// With [`PressureMethod::projects_wall_terms`]: whether each fluid particle's wall sum is
    /// projected on the span of its walls' normals rather than each term on its own wall's
    /// normal (`DfsphParams::wall_projection_span`).
    fn wall_projection_span(&self) -> bool {
        false
    }

    /// (w, kappa_i), m^2/s^2, such that the walls accelerated particle i in the last step by
    /// -w kappa_i sum_b V_b gradW_ib (see `World::pressure_force_on`).
    fn wall_kappa(&self, fluid: &Fluid, i: usize, rest_density: Real) -> (Real, Real);
}
