//! The scene file: serde types mirroring the TOML one to one (their validation is in
//! [`super::validate`]; the `[[solid]]` kinds are in `solid_kinds`, re-exported here).
//!
//! Every struct denies unknown keys; kinds are tagged enums (`kind = "box"`). Keys carry their
//! unit (`_m`, `_s`, `_kg_m3`, `_pa_s`, `_m_s2`); vectors are `[x, y, z]` with z up.
//! Each field's doc gives its meaning, unit and default.

use crate::rheology::RheologyConfig;
use crate::sph::Real;
use serde::{Deserialize, Serialize};

pub use super::solid_kinds::{Axis, Face, SolidSpec};
pub use super::solver_kinds::{
    IntegratorKind, ViscosityOperatorKind, ViscosityPreconditionerKind, WallPressureKind,
};

/// A 3-vector as written in the file, `[x, y, z]`.
pub type V3 = [Real; 3];

fn default_h_over_dx() -> Real {
    1.3
}
fn default_output_interval_s() -> Real {
    0.1
}
fn default_gravity() -> V3 {
    [0.0, 0.0, -9.81]
}
fn default_one() -> Real {
    1.0
}
fn default_clearance() -> Real {
    0.5
}

/// A whole scene file, with the defaults of omitted keys filled in by serde.
///
/// Load it with [`load`](super::load) or [`parse_str`](super::parse_str), which also validate;
/// turn it into a solver setup with [`SceneSpec::build`]. The fields are public so that a study
/// can change a loaded scene; `build` validates again.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SceneSpec {
    /// Where the scene came from (file path or the `origin` given to `parse_str`); used in
    /// error messages. Not a file key.
    #[serde(skip)]
    pub origin: String,
    /// Name of the scene (for outputs and manifests). Required, non-empty.
    pub name: String,
    /// Fluid particle spacing dx, m. Required, > 0.
    pub dx_m: Real,
    /// Smoothing length over spacing, h/dx (default 1.3); support radius is 2h.
    #[serde(default = "default_h_over_dx")]
    pub h_over_dx: Real,
    /// Initial simulated time, s (default 0; negative for a settling phase before gates open).
    #[serde(default)]
    pub start_time_s: Real,
    /// Final simulated time, s. Required, > start_time_s.
    pub end_time_s: Real,
    /// Interval between outputs (probe samples, frames), s (default 0.1).
    #[serde(default = "default_output_interval_s")]
    pub output_interval_s: Real,
    /// Gravity, m/s^2 (default [0, 0, -9.81]: z is up).
    #[serde(default = "default_gravity")]
    pub gravity_m_s2: V3,
    /// Spacing of boundary particles on solid surfaces over dx (default 1).
    #[serde(default = "default_one")]
    pub boundary_spacing_over_dx: Real,
    /// Number of boundary particle layers, >= 1. Boundary particles are dummy particles
    /// [Adami2012] at the centres of cells one boundary spacing deep: layer k lies (k + 1/2)
    /// spacings into the solid, outward for containers (box, prism), behind planes, inward for
    /// cylinders; a rectangle becomes a plate `layers` spacings thick, centred on it. Default:
    /// enough to fill one support radius behind the wall, ceil(2h / boundary spacing) (3 at
    /// the default h/dx = 1.3 and spacing dx), as the solver's boundary expects.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boundary_layers: Option<u32>,
    /// A fluid lattice point closer than this times dx to a wall is dropped (default 0.5: the
    /// first fluid layer sits half a spacing from the wall).
    #[serde(default = "default_clearance")]
    pub fluid_clearance_over_dx: Real,
    /// The fluid's density and initial velocity.
    pub fluid: FluidSpec,
    /// Constitutive law, tagged by `model`.
    pub rheology: RheologyConfig,
    /// Visco-plastic wall slip at every wall; default: no slip.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_slip: Option<WallSlipSpec>,
    /// A settling phase before the rheology takes over (`[settling]`); default: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settling: Option<SettlingSpec>,
    /// Solver settings; every key optional (default: DFSPH with the solver's defaults).
    #[serde(default)]
    pub solver: SolverSpec,
    /// The simulation box; default: the bounding box of all solids and fluid blocks expanded
    /// by two support radii (4h) on every side.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub domain: Option<DomainSpec>,
    /// Stop conditions besides the end time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop: Option<StopSpec>,
    /// Solid bodies, `[[solid]]` tables.
    #[serde(default, rename = "solid", skip_serializing_if = "Vec::is_empty")]
    pub solids: Vec<SolidSpec>,
    /// Blocks of fluid at rest (or at the initial velocity), `[[fluid_block]]` tables.
    #[serde(default, rename = "fluid_block")]
    pub fluid_blocks: Vec<FluidBlockSpec>,
    /// Half-spaces that remove the fluid entering them, `[[outlet]]` tables.
    #[serde(default, rename = "outlet", skip_serializing_if = "Vec::is_empty")]
    pub outlets: Vec<OutletSpec>,
    /// Measurements sampled at each output, `[[probe]]` tables.
    #[serde(default, rename = "probe", skip_serializing_if = "Vec::is_empty")]
    pub probes: Vec<ProbeSpec>,
}

/// `[settling]`: until `until_s` the fluid is Newtonian with `viscosity_pa_s` and the
/// rheology's history is held at its initial state, so a lattice that does not fit its
/// container packs itself at rest density before the material's law acts
/// ([`crate::rheology::Settling`], which says why). Assumption of calib: an initial relaxation.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SettlingSpec {
    /// End of the phase, s (default 0: the opening of the gates). Has effect only when
    /// start_time_s < until_s.
    #[serde(default)]
    pub until_s: Real,
    /// Newtonian viscosity while settling, Pa s (> 0).
    pub viscosity_pa_s: Real,
}

/// `[wall_slip]`: the wall traction is tau_sy + eta_s v_slip once the material slips; below
/// tau_sy it sticks ([`crate::sph::WallLaw::YieldSlip`]).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WallSlipSpec {
    /// Wall slip yield stress tau_sy, Pa (>= 0).
    pub yield_stress_pa: Real,
    /// Wall slip viscosity eta_s, Pa s/m (>= 0).
    pub viscosity_pa_s_per_m: Real,
    /// Regularisation speed v_c of the stick branch, m/s (default 1e-3; > 0). Assumption of
    /// calib, not the paper's: below v_c the law is a drag of tau_sy / v_c per unit speed.
    #[serde(default = "default_creep_speed")]
    pub creep_speed_m_s: Real,
    /// What the strain rate of the particles next to a slip wall sees of the wall (default
    /// `one_sided`). An assumption of calib: the paper does not say.
    #[serde(default, skip_serializing_if = "is_default")]
    pub strain_rate: SlipWallStrainRate,
}

fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

/// `wall_slip.strain_rate`.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SlipWallStrainRate {
    /// The gradient from the fluid alone: the material slides along the wall, so no velocity is
    /// imposed there (consistent with the slip law, which sets the wall traction).
    #[default]
    OneSided,
    /// As at a no-slip wall: velocity extrapolated to zero on the wall surface. The material
    /// next to the wall then reads the shear of a no-slip wall while it slides (inconsistent
    /// with the slip law, but what a plain SPH sum with resting wall particles amounts to).
    NoSlip,
}

fn default_creep_speed() -> Real {
    1e-3
}

/// `[fluid]`
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FluidSpec {
    /// Rest density rho0, kg/m^3. Required, > 0.
    pub density_kg_m3: Real,
    /// How the particle mass is set (default `fill_volume`).
    #[serde(default)]
    pub particle_mass: ParticleMass,
    /// Initial velocity of all fluid, m/s (default: at rest).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_velocity_m_s: Option<V3>,
    /// A seeded perturbation of the initial positions (`fluid.jitter`); default: none, the
    /// particles at their lattice points. An ensemble's replicas differ only by it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jitter: Option<JitterSpec>,
}

/// `fluid.jitter = { seed = S, amplitude_over_dx = A }`: after the fluid lattice is placed
/// (which particles exist, and so the particle count and mass, are those of the unperturbed
/// scene), every fluid particle moves by an offset drawn independently per axis, uniform in
/// [-A dx, A dx], from a ChaCha8 stream seeded with S ([`super::jitter`]). The same seed
/// gives the same offsets on any machine and thread count.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JitterSpec {
    /// Seed of the generator.
    pub seed: u32,
    /// Amplitude over dx, 0 <= A <= 0.1 (a particle stays well inside its lattice cell).
    pub amplitude_over_dx: Real,
}

/// `fluid.particle_mass`: what the fluid particles' mass stands for.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ParticleMass {
    /// rho0 times the physical volume the fluid blocks fill (inside the containers, outside
    /// solid bodies, outlets and earlier blocks, walls' clearance gap included), shared by
    /// the particles placed in it: the fill holds the same mass at any dx.
    #[default]
    FillVolume,
    /// rho0 dx^3 per particle: the mass then depends on how many lattice points fit.
    Lattice,
}

/// `[solver]`: every key is optional; an omitted key takes the solver's default
/// (`crate::sph::SolverParams::default()` and friends). DFSPH-only keys are rejected with
/// `integrator = "wcsph"` and WCSPH-only keys with `"dfsph"`, so a key never silently does
/// nothing.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SolverSpec {
    /// `"dfsph"` (default) or `"wcsph"`.
    #[serde(default)]
    pub integrator: IntegratorKind,
    /// CFL number, dt = cfl dx / v_max (default 0.4).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cfl: Option<Real>,
    /// Largest time step, s (default 5e-3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_dt_s: Option<Real>,
    /// Smallest time step, s (default 1e-6); a run needing less has diverged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_dt_s: Option<Real>,
    /// Average relative density error counted as divergence (default 0.05).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_density_error: Option<Real>,
    /// Put fluid particles that a step carried behind a wall surface back onto it (default
    /// true); false only measures the penetration (`timeseries.csv`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_projection: Option<bool>,
    /// DFSPH: pressure-viscosity coupling passes per step (default 1; see
    /// `sph::setup::SolverParams::coupling_iterations`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coupling_iterations: Option<usize>,
    /// The last step's pressure acceleration in the viscosity solve, then the full pressure
    /// solve (default false; see `sph::setup::SolverParams::lagged_pressure`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lagged_pressure: Option<bool>,
    /// Rheology-viscosity passes per step with `lagged_pressure` (default 1; see
    /// `sph::setup::SolverParams::rheology_iterations`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rheology_iterations: Option<usize>,
    /// Time constant of the moving average of the pressure the rheology reads, s (default
    /// none; see `sph::setup::SolverParams::rheology_pressure_filter_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rheology_pressure_filter_s: Option<Real>,
    /// Linearise the wall-slip drag at the step's start velocity instead of the predicted one
    /// (default false; see `sph::setup::SolverParams::slip_drag_from_start_velocity`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slip_drag_from_start_velocity: Option<bool>,
    /// Viscosity solves per step under a wall-slip law, each after the first with the drag
    /// linearised at the last one's solution (default 1; see
    /// `sph::setup::SolverParams::slip_drag_passes`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slip_drag_passes: Option<usize>,
    /// With `lagged_pressure`: the strain rate from the velocity before the pressure correction
    /// (default false; see `sph::setup::SolverParams::rheology_from_viscous_velocity`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rheology_from_viscous_velocity: Option<bool>,
    /// The pressure of the wall's dummy particles: "mirror" (default), "hydrostatic" or
    /// "relative" (see `sph::setup::WallPressure`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_pressure: Option<WallPressureKind>,
    /// The rheology reads a kernel average of the pressure (default false; see
    /// `sph::setup::SolverParams::rheology_pressure_smoothing`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rheology_pressure_smoothing: Option<bool>,
    /// The most the time step may grow per step, a fraction > 0 (default 0.05; a large value
    /// such as 1e9 for no limit, the rule of stops 1-23; see
    /// `sph::setup::SolverParams::max_dt_growth`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_dt_growth: Option<Real>,
    /// Particles closer than this (m) to an outlet plane, upstream, do not count for the CFL
    /// limit (default: none; see `sph::setup::SolverParams::cfl_outlet_margin_m`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cfl_outlet_margin_m: Option<Real>,
    /// The largest viscous number dt mu_ref / (rho0 dx^2) of a step, > 0, with
    /// `viscous_reference_pa_s` = mu_ref (default: no limit; see
    /// `sph::setup::SolverParams::max_viscous_number`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_viscous_number: Option<Real>,
    /// The reference viscosity mu_ref of `max_viscous_number`, Pa s (> 0; both or neither).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscous_reference_pa_s: Option<Real>,
    /// Equal steps to each output time (default true; false: the last one or two steps share
    /// the rest, stops 1-23; see `sph::setup::SolverParams::even_output_steps`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub even_output_steps: Option<bool>,
    /// DFSPH: tolerance of the average relative density error (default 5e-4).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density_tolerance: Option<Real>,
    /// DFSPH: tolerance of the divergence solver (default 1e-3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub divergence_tolerance: Option<Real>,
    /// DFSPH: enable the divergence-free solver (default true).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub divergence_solver: Option<bool>,
    /// DFSPH: whether interior particles may carry tension in the density solve (default
    /// false since stop 20: only compressed particles enter it, SPlisHSPlasH's rule; true is
    /// the rule of stops 1-19).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density_tension: Option<bool>,
    /// DFSPH, without density tension: whether the density solve keeps kappa >= 0 (default
    /// true since stop 25, SPlisHSPlasH's clamp; false: the growing active set of stops
    /// 20-24; see `sph::setup::DfsphParams::density_clamp`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density_clamp: Option<bool>,
    /// DFSPH: whether the divergence-free solve also corrects expansion, so that the bulk may
    /// carry tension (default true; false: only compressing particles, SPlisHSPlasH's rule).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub divergence_tension: Option<bool>,
    /// DFSPH: with `divergence_tension = false`, the simulated time (s) until which the
    /// divergence solve keeps its tension all the same (e.g. 0.0: through a settling phase).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub divergence_tension_until_s: Option<Real>,
    /// DFSPH: project each boundary particle's term in the pressure systems onto its wall's
    /// normal, so that the dummy particles' corrugation does not act as a friction.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_normal_projection: Option<bool>,
    /// DFSPH, with `wall_normal_projection`: project each fluid particle's wall sum on the span
    /// of the normals of the walls it sees instead of each term on its own wall's normal
    /// (default false; see `sph::setup::DfsphParams::wall_projection_span`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_projection_span: Option<bool>,
    /// DFSPH, with `coupling_iterations` > 1: weight of the viscous (Cahouet-Chabard) term in
    /// each coupling pass's pressure update (default 0; see
    /// `sph::setup::DfsphParams::coupling_viscous_weight`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coupling_viscous_weight: Option<Real>,
    /// DFSPH, with `coupling_iterations` > 1: each pass solves the total pressure again
    /// (default false: an increment; see `sph::setup::DfsphParams::coupling_total_pressure`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coupling_total_pressure: Option<bool>,
    /// DFSPH: minimum pressure iterations (default 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_iterations: Option<usize>,
    /// DFSPH: maximum pressure iterations (default 100).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_iterations: Option<usize>,
    /// Relative residual tolerance of the implicit viscosity solve (default 1e-3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscosity_tolerance: Option<Real>,
    /// Iteration cap of the implicit viscosity solve (default 500).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscosity_max_iterations: Option<usize>,
    /// Viscosity towards walls over the particle's own (default 1 = no-slip).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscosity_boundary_factor: Option<Real>,
    /// The discrete viscous force: `"stress_divergence_deferred"` (default: the symmetric SPH
    /// divergence of the rheology's own stress 2 mu D by deferred correction on the Laplacian
    /// solve; `sph::viscosity::deferred_stress`), `"laplacian"` ([Weiler2018]) or
    /// `"stress_divergence"` (that divergence through the corrected strain-rate operator;
    /// `sph::viscosity::stress_divergence`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscosity_operator: Option<ViscosityOperatorKind>,
    /// The preconditioner of the Laplacian's conjugate gradient: `"block_jacobi"` (default)
    /// or `"two_level"` (plus an aggregate coarse-grid correction on stiff steps,
    /// `sph::coarse`). It changes the iterates within the tolerance, not the system.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscosity_preconditioner: Option<ViscosityPreconditionerKind>,
    /// Against zero-energy (odd-even) modes, dimensionless, >= 0. `"stress_divergence"`: the
    /// fraction of the Laplacian with the same viscosity blended into the operator (default
    /// `sph::viscosity::stress_divergence::DEFAULT_STABILISATION`); `"stress_divergence_deferred"`:
    /// the weight of its hourglass term (default
    /// `sph::viscosity::deferred_stress::DEFAULT_STABILISATION`). Other operators reject it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscosity_stabilisation: Option<Real>,
    /// WCSPH: artificial speed of sound c0, m/s (default 10 max(sqrt(2 |g| H), |v0|), H the
    /// domain's extent along gravity, v0 the initial velocity).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sound_speed_m_s: Option<Real>,
    /// WCSPH: delta-SPH diffusion coefficient (default 0.1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delta: Option<Real>,
    /// WCSPH: acoustic CFL number, dt <= cfl_acoustic h / c0 (default 0.25).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cfl_acoustic: Option<Real>,
}

/// `[domain]`
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DomainSpec {
    /// Lower corner of the simulation box, m (give both corners or neither).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_m: Option<V3>,
    /// Upper corner, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_m: Option<V3>,
    /// Periodic axes, e.g. `["x"]` (default none). Needs explicit corners, and a periodic length
    /// of at least three support radii (6h).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub periodic: Vec<Axis>,
}

/// `[stop]`
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StopSpec {
    /// Stop when no fluid is left (default: true when the scene has an outlet).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub when_fluid_gone: Option<bool>,
    /// Stop when the total kinetic energy drops below this, J (default: never).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kinetic_energy_below_j: Option<Real>,
    /// Stop when fewer than this fraction of the initial fluid particles remain, in (0, 1]
    /// (default: never).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fluid_fraction_below: Option<Real>,
    /// The two conditions above are not checked before this simulated time, s (default 0).
    #[serde(default)]
    pub min_time_s: Real,
}

/// `[[fluid_block]]`: filled with a cubic lattice at spacing dx, the first particle at
/// min + dx/2, so a block holds floor(extent/dx) particles per axis.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FluidBlockSpec {
    /// Lower corner, m.
    pub min_m: V3,
    /// Upper corner, m.
    pub max_m: V3,
}

/// `[[outlet]]`: fluid entering the half-space `(x - point) . normal > 0` is removed.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OutletSpec {
    /// A point on the outlet's plane, m.
    pub point_m: V3,
    /// Normal pointing into the outlet (away from the fluid), any non-zero length.
    pub normal: V3,
}

/// A `[[probe]]` table, tagged by `kind`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ProbeSpec {
    /// Number of fluid particles in the half-space `(x - point_m) . normal > 0`.
    CountPast {
        /// Unique, non-empty probe name (a column in the time series).
        name: String,
        point_m: V3,
        normal: V3,
    },
    /// The flow front: the largest `(x - origin_m) . direction` over fluid particles, m,
    /// optionally only over those in the half-space `(x - within_point_m) . within_normal > 0`.
    Front {
        /// Unique, non-empty probe name.
        name: String,
        origin_m: V3,
        /// Direction of travel (normalised when built).
        direction: V3,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        within_point_m: Option<V3>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        within_normal: Option<V3>,
    },
    /// Number of fluid particles inside the box [min_m, max_m] moving slower than
    /// `max_speed_m_s` (e.g. material stopped behind bars).
    CountSlow {
        /// Unique, non-empty probe name.
        name: String,
        min_m: V3,
        max_m: V3,
        /// Speed threshold, m/s (> 0).
        max_speed_m_s: Real,
    },
}

impl ProbeSpec {
    pub fn name(&self) -> &str {
        match self {
            ProbeSpec::CountPast { name, .. }
            | ProbeSpec::Front { name, .. }
            | ProbeSpec::CountSlow { name, .. } => name,
        }
    }
}
