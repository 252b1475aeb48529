//! The scene file: serde types mirroring the TOML one to one, and their validation.
//!
//! Every struct denies unknown keys; kinds are tagged enums (`kind = "box"`). Keys carry their
//! unit (`_m`, `_s`, `_kg_m3`, `_pa_s`, `_m_s2`); vectors are `[x, y, z]` with z up.
//! Each field's doc gives its meaning, unit and default.

use super::error::{Reporter, SceneError};
use super::geometry::{polygon_crossing, polygon_signed_area};
use crate::check::{self, BadValue};
use crate::rheology::RheologyConfig;
use crate::sph::Real;
use serde::{Deserialize, Serialize};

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
fn default_true() -> bool {
    true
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

/// The pressure integrator, `solver.integrator`.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum IntegratorKind {
    /// Divergence-free SPH [BK17] (the default).
    #[default]
    Dfsph,
    /// Weakly compressible SPH with delta-SPH, the independent reference.
    Wcsph,
}

/// `[solver] viscosity_operator`.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ViscosityOperatorKind {
    /// The [Weiler2018] Laplacian (the default).
    #[default]
    Laplacian,
    /// The divergence of the rheology's stress through the corrected strain-rate operator.
    StressDivergence,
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
    /// DFSPH: tolerance of the average relative density error (default 5e-4).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density_tolerance: Option<Real>,
    /// DFSPH: tolerance of the divergence solver (default 1e-3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub divergence_tolerance: Option<Real>,
    /// DFSPH: enable the divergence-free solver (default true).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub divergence_solver: Option<bool>,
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
    /// The discrete viscous force: `"laplacian"` (default, [Weiler2018]) or
    /// `"stress_divergence"` (the divergence of the rheology's own stress 2 mu D through the
    /// corrected strain-rate operator; `sph::viscosity::stress_divergence`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscosity_operator: Option<ViscosityOperatorKind>,
    /// `"stress_divergence"` only: fraction of the Laplacian with the same viscosity added to
    /// damp zero-energy modes (dimensionless, >= 0; default
    /// `sph::viscosity::stress_divergence::DEFAULT_STABILISATION`).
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

/// A coordinate axis, `"x"`, `"y"` or `"z"`.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, PartialOrd, Ord)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    /// 0, 1 or 2.
    pub fn index(self) -> usize {
        self as usize
    }
    pub fn name(self) -> &'static str {
        ["x", "y", "z"][self.index()]
    }
}

/// A face of a box, `"-x"`, `"+x"`, ..., `"+z"`.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
pub enum Face {
    #[serde(rename = "-x")]
    MinusX,
    #[serde(rename = "+x")]
    PlusX,
    #[serde(rename = "-y")]
    MinusY,
    #[serde(rename = "+y")]
    PlusY,
    #[serde(rename = "-z")]
    MinusZ,
    #[serde(rename = "+z")]
    PlusZ,
}

impl Face {
    /// 2 axis + (0 for the min side, 1 for the max side).
    pub fn index(self) -> usize {
        self as usize
    }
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

/// A `[[solid]]` table, tagged by `kind`. Every kind takes `name` (default `"solid N"`, N its
/// 0-based index) and `remove_at_s` (the solid is a gate removed at that simulated time;
/// default: permanent).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SolidSpec {
    /// A container: fluid is inside the box; its faces, less the open ones, are walls. Extra
    /// boundary layers go outward.
    Box {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        remove_at_s: Option<Real>,
        /// Lower corner, m.
        min_m: V3,
        /// Upper corner, m.
        max_m: V3,
        /// Faces that are not walls, from "-x", "+x", "-y", "+y", "-z", "+z" (default none).
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        open_faces: Vec<Face>,
    },
    /// An infinite wall through `point_m`; the half-space behind it (against `normal`) is
    /// solid. Sampled over the domain's extent. Extra layers go behind.
    Plane {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        remove_at_s: Option<Real>,
        /// A point on the plane, m.
        point_m: V3,
        /// Normal pointing into the fluid (any non-zero length).
        normal: V3,
    },
    /// A plate (a gate, a baffle): the rectangle spanned by two perpendicular edges from a
    /// corner is its mid-plane, and it is `boundary_layers` boundary spacings thick (one sheet
    /// of boundary particles per layer), so its faces lie half that thickness either side of
    /// the rectangle. Its whole surface is wall.
    Rectangle {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        remove_at_s: Option<Real>,
        /// One corner, m.
        corner_m: V3,
        /// First edge from the corner, m.
        edge1_m: V3,
        /// Second edge from the corner, m, perpendicular to the first.
        edge2_m: V3,
    },
    /// A solid bar along a coordinate axis. Its lateral surface is a wall (the end caps are
    /// not: bars are expected to end in walls); fluid may not be inside. Extra layers go
    /// inward.
    Cylinder {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        remove_at_s: Option<Real>,
        /// The bar's axis, "x", "y" or "z".
        axis: Axis,
        /// A point on the axis, m (its coordinate along the axis is ignored).
        center_m: V3,
        /// Radius, m, > 0.
        radius_m: Real,
        /// Extent along the axis, m: from_m < to_m.
        from_m: Real,
        to_m: Real,
    },
    /// A container: a simple polygon extruded along `axis` between `from_m` and `to_m`; fluid is
    /// inside it (V-funnel, L-box). Its edges (less the open ones) and, with `caps`, its two end
    /// faces are walls. Extra layers go outward.
    Prism {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        remove_at_s: Option<Real>,
        /// The extrusion axis, "x", "y" or "z".
        axis: Axis,
        /// Vertices `[u, v]` in m, in order around the polygon (either orientation), in the two
        /// other coordinates in increasing order: (y, z) for axis "x", (x, z) for axis "y",
        /// (x, y) for axis "z". At least 3, non-zero area, not self-intersecting.
        polygon_m: Vec<[Real; 2]>,
        /// Extent along the axis, m: from_m < to_m.
        from_m: Real,
        to_m: Real,
        /// Indices of the edges that are not walls; edge k joins vertex k and k+1 (mod n)
        /// (default none).
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        open_edges: Vec<usize>,
        /// Whether the two end faces are walls (default true).
        #[serde(default = "default_true")]
        caps: bool,
    },
}

impl SolidSpec {
    /// The kind as written in the file.
    pub fn kind(&self) -> &'static str {
        match self {
            SolidSpec::Box { .. } => "box",
            SolidSpec::Plane { .. } => "plane",
            SolidSpec::Rectangle { .. } => "rectangle",
            SolidSpec::Cylinder { .. } => "cylinder",
            SolidSpec::Prism { .. } => "prism",
        }
    }
    /// The name given in the file, if any.
    pub fn given_name(&self) -> Option<&str> {
        match self {
            SolidSpec::Box { name, .. }
            | SolidSpec::Plane { name, .. }
            | SolidSpec::Rectangle { name, .. }
            | SolidSpec::Cylinder { name, .. }
            | SolidSpec::Prism { name, .. } => name.as_deref(),
        }
    }
    /// The name, or `"solid {index}"` when none is given.
    pub fn name_or_default(&self, index: usize) -> String {
        self.given_name()
            .map_or_else(|| format!("solid {index}"), str::to_string)
    }
    pub(crate) fn name_mut(&mut self) -> &mut Option<String> {
        match self {
            SolidSpec::Box { name, .. }
            | SolidSpec::Plane { name, .. }
            | SolidSpec::Rectangle { name, .. }
            | SolidSpec::Cylinder { name, .. }
            | SolidSpec::Prism { name, .. } => name,
        }
    }
    /// The removal (gate opening) time, s, if any.
    pub fn remove_at_s(&self) -> Option<Real> {
        match self {
            SolidSpec::Box { remove_at_s, .. }
            | SolidSpec::Plane { remove_at_s, .. }
            | SolidSpec::Rectangle { remove_at_s, .. }
            | SolidSpec::Cylinder { remove_at_s, .. }
            | SolidSpec::Prism { remove_at_s, .. } => *remove_at_s,
        }
    }
    /// Whether fluid must be inside it (box, prism).
    pub fn is_container(&self) -> bool {
        matches!(self, SolidSpec::Box { .. } | SolidSpec::Prism { .. })
    }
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

/// Validation helpers: each returns an error naming the key.
struct Check<'a> {
    r: Reporter<'a>,
}

fn fmt_v3(v: &V3) -> String {
    format!("[{}, {}, {}]", v[0], v[1], v[2])
}

impl Check<'_> {
    /// [`crate::check`]'s error with the file.
    fn wrap(&self, r: Result<Real, BadValue>) -> Result<(), SceneError> {
        r.map(|_| ())
            .map_err(|b| self.r.value(&b.key, &b.value, &b.expected))
    }
    fn positive(&self, key: &str, v: Real) -> Result<(), SceneError> {
        self.wrap(check::positive(key, v))
    }
    fn non_negative(&self, key: &str, v: Real) -> Result<(), SceneError> {
        self.wrap(check::non_negative(key, v))
    }
    fn finite(&self, key: &str, v: Real) -> Result<(), SceneError> {
        self.wrap(check::finite(key, v))
    }
    fn finite3(&self, key: &str, v: &V3) -> Result<(), SceneError> {
        if v.iter().all(|c| c.is_finite()) {
            Ok(())
        } else {
            Err(self.r.value(key, fmt_v3(v), "three finite numbers"))
        }
    }
    fn direction(&self, key: &str, v: &V3) -> Result<(), SceneError> {
        self.finite3(key, v)?;
        if v.iter().any(|c| *c != 0.0) {
            Ok(())
        } else {
            Err(self.r.value(
                key,
                fmt_v3(v),
                "a non-zero vector (its length does not matter)",
            ))
        }
    }
    fn corners(&self, key: &str, min: &V3, max: &V3) -> Result<(), SceneError> {
        self.finite3(&format!("{key}.min_m"), min)?;
        self.finite3(&format!("{key}.max_m"), max)?;
        for a in 0..3 {
            if max[a] <= min[a] {
                return Err(self.r.other(
                    &format!("{key}.max_m"),
                    format!(
                        "{key}.max_m = {}: expected each coordinate > {key}.min_m = {} (axis {})",
                        fmt_v3(max),
                        fmt_v3(min),
                        ["x", "y", "z"][a]
                    ),
                ));
            }
        }
        Ok(())
    }
    fn opt_positive(&self, key: &str, v: Option<Real>) -> Result<(), SceneError> {
        v.map_or(Ok(()), |v| self.positive(key, v))
    }
}

impl SceneSpec {
    /// Boundary particle spacing, m: `boundary_spacing_over_dx * dx_m`.
    pub fn boundary_spacing_m(&self) -> Real {
        self.boundary_spacing_over_dx * self.dx_m
    }

    /// Smoothing length h, m: `h_over_dx * dx_m`.
    pub fn smoothing_length_m(&self) -> Real {
        self.h_over_dx * self.dx_m
    }

    /// `boundary_layers`, or its default ceil(2h / boundary spacing), at least 1.
    pub fn boundary_layer_count(&self) -> usize {
        match self.boundary_layers {
            Some(n) => n as usize,
            None => {
                let ratio = 2.0 * self.smoothing_length_m() / self.boundary_spacing_m();
                ((ratio - 1e-9).ceil() as usize).max(1)
            }
        }
    }

    /// Checks every range and combination; the error names the file and the key.
    pub fn validate(&self) -> Result<(), SceneError> {
        let c = Check {
            r: Reporter { file: &self.origin },
        };
        let r = c.r;
        if self.name.trim().is_empty() {
            return Err(r.value("name", "\"\"", "a non-empty scene name"));
        }
        c.positive("dx_m", self.dx_m)?;
        c.positive("h_over_dx", self.h_over_dx)?;
        c.finite("start_time_s", self.start_time_s)?;
        c.finite("end_time_s", self.end_time_s)?;
        if self.end_time_s <= self.start_time_s {
            return Err(r.value(
                "end_time_s",
                self.end_time_s,
                &format!("a time > start_time_s = {}", self.start_time_s),
            ));
        }
        c.positive("output_interval_s", self.output_interval_s)?;
        c.finite3("gravity_m_s2", &self.gravity_m_s2)?;
        c.positive("boundary_spacing_over_dx", self.boundary_spacing_over_dx)?;
        if self.boundary_layers == Some(0) {
            return Err(r.value(
                "boundary_layers",
                0,
                "an integer >= 1 (or no key for the default)",
            ));
        }
        c.non_negative("fluid_clearance_over_dx", self.fluid_clearance_over_dx)?;
        c.positive("fluid.density_kg_m3", self.fluid.density_kg_m3)?;
        if let Some(v) = &self.fluid.initial_velocity_m_s {
            c.finite3("fluid.initial_velocity_m_s", v)?;
        }
        self.rheology
            .validate()
            .map_err(|m| r.other("rheology", m))?;
        if let Some(w) = &self.wall_slip {
            c.non_negative("wall_slip.yield_stress_pa", w.yield_stress_pa)?;
            c.non_negative("wall_slip.viscosity_pa_s_per_m", w.viscosity_pa_s_per_m)?;
            c.positive("wall_slip.creep_speed_m_s", w.creep_speed_m_s)?;
        }
        self.validate_solver(&c)?;
        self.validate_domain(&c)?;
        self.validate_stop(&c)?;
        for (i, s) in self.solids.iter().enumerate() {
            validate_solid(&c, &format!("solid[{i}]"), s)?;
        }
        if self.fluid_blocks.is_empty() {
            return Err(r.other(
                "fluid_block",
                "the scene has no fluid: add a [[fluid_block]] table with min_m and max_m".into(),
            ));
        }
        for (i, b) in self.fluid_blocks.iter().enumerate() {
            c.corners(&format!("fluid_block[{i}]"), &b.min_m, &b.max_m)?;
        }
        for (i, o) in self.outlets.iter().enumerate() {
            c.finite3(&format!("outlet[{i}].point_m"), &o.point_m)?;
            c.direction(&format!("outlet[{i}].normal"), &o.normal)?;
        }
        let mut names: Vec<&str> = Vec::new();
        for (i, p) in self.probes.iter().enumerate() {
            let key = format!("probe[{i}]");
            let name = p.name();
            if name.trim().is_empty() {
                return Err(r.value(&format!("{key}.name"), "\"\"", "a non-empty probe name"));
            }
            if names.contains(&name) {
                return Err(r.value(
                    &format!("{key}.name"),
                    format!("{name:?}"),
                    "a name no other probe has",
                ));
            }
            names.push(name);
            match p {
                ProbeSpec::CountPast {
                    point_m, normal, ..
                } => {
                    c.finite3(&format!("{key}.point_m"), point_m)?;
                    c.direction(&format!("{key}.normal"), normal)?;
                }
                ProbeSpec::CountSlow {
                    min_m,
                    max_m,
                    max_speed_m_s,
                    ..
                } => {
                    c.corners(&key, min_m, max_m)?;
                    c.positive(&format!("{key}.max_speed_m_s"), *max_speed_m_s)?;
                }
                ProbeSpec::Front {
                    origin_m,
                    direction,
                    within_point_m,
                    within_normal,
                    ..
                } => {
                    c.finite3(&format!("{key}.origin_m"), origin_m)?;
                    c.direction(&format!("{key}.direction"), direction)?;
                    match (within_point_m, within_normal) {
                        (Some(p), Some(n)) => {
                            c.finite3(&format!("{key}.within_point_m"), p)?;
                            c.direction(&format!("{key}.within_normal"), n)?;
                        }
                        (None, None) => {}
                        (Some(_), None) | (None, Some(_)) => {
                            return Err(r.other(
                                &format!("{key}.within_normal"),
                                format!(
                                    "{key}: within_point_m and within_normal go together: give \
                                     both or neither"
                                ),
                            ))
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn validate_solver(&self, c: &Check) -> Result<(), SceneError> {
        let s = &self.solver;
        c.opt_positive("solver.cfl", s.cfl)?;
        c.opt_positive("solver.max_dt_s", s.max_dt_s)?;
        c.opt_positive("solver.min_dt_s", s.min_dt_s)?;
        let defaults = crate::sph::SolverParams::default();
        let (min_dt, max_dt) = (
            s.min_dt_s.unwrap_or(defaults.min_dt_s),
            s.max_dt_s.unwrap_or(defaults.max_dt_s),
        );
        if min_dt > max_dt {
            return Err(c.r.value(
                "solver.min_dt_s",
                min_dt,
                &format!("a step <= solver.max_dt_s = {max_dt}"),
            ));
        }
        c.opt_positive("solver.max_density_error", s.max_density_error)?;
        c.opt_positive("solver.viscosity_tolerance", s.viscosity_tolerance)?;
        if s.viscosity_max_iterations == Some(0) {
            return Err(c
                .r
                .value("solver.viscosity_max_iterations", 0, "an integer >= 1"));
        }
        if let Some(f) = s.viscosity_boundary_factor {
            c.non_negative("solver.viscosity_boundary_factor", f)?;
        }
        if let Some(f) = s.viscosity_stabilisation {
            if s.viscosity_operator != Some(ViscosityOperatorKind::StressDivergence) {
                return Err(c.r.other(
                    "solver.viscosity_stabilisation",
                    "solver.viscosity_stabilisation applies to viscosity_operator = \
                     \"stress_divergence\" only: remove the key or set \
                     solver.viscosity_operator = \"stress_divergence\""
                        .to_string(),
                ));
            }
            c.non_negative("solver.viscosity_stabilisation", f)?;
        }
        let dfsph_keys = [
            ("density_tolerance", s.density_tolerance.is_some()),
            ("divergence_tolerance", s.divergence_tolerance.is_some()),
            ("divergence_solver", s.divergence_solver.is_some()),
            ("min_iterations", s.min_iterations.is_some()),
            ("max_iterations", s.max_iterations.is_some()),
        ];
        let wcsph_keys = [
            ("sound_speed_m_s", s.sound_speed_m_s.is_some()),
            ("delta", s.delta.is_some()),
            ("cfl_acoustic", s.cfl_acoustic.is_some()),
        ];
        let (foreign, own, other) = match s.integrator {
            IntegratorKind::Dfsph => (&wcsph_keys[..], "dfsph", "wcsph"),
            IntegratorKind::Wcsph => (&dfsph_keys[..], "wcsph", "dfsph"),
        };
        if let Some((k, _)) = foreign.iter().find(|(_, set)| *set) {
            return Err(c.r.other(
                &format!("solver.{k}"),
                format!(
                    "solver.{k} applies to integrator = \"{other}\" only, but the integrator is \
                     \"{own}\": remove the key or set solver.integrator = \"{other}\""
                ),
            ));
        }
        c.opt_positive("solver.density_tolerance", s.density_tolerance)?;
        c.opt_positive("solver.divergence_tolerance", s.divergence_tolerance)?;
        let d = crate::sph::DfsphParams::default();
        let (lo, hi) = (
            s.min_iterations.unwrap_or(d.min_iterations),
            s.max_iterations.unwrap_or(d.max_iterations),
        );
        if hi == 0 {
            return Err(c.r.value("solver.max_iterations", hi, "an integer >= 1"));
        }
        if lo > hi {
            return Err(c.r.value(
                "solver.min_iterations",
                lo,
                &format!("an integer <= solver.max_iterations = {hi}"),
            ));
        }
        c.opt_positive("solver.sound_speed_m_s", s.sound_speed_m_s)?;
        if let Some(v) = s.delta {
            c.non_negative("solver.delta", v)?;
        }
        c.opt_positive("solver.cfl_acoustic", s.cfl_acoustic)?;
        Ok(())
    }

    fn validate_domain(&self, c: &Check) -> Result<(), SceneError> {
        let Some(d) = &self.domain else { return Ok(()) };
        let axes: Vec<&str> = d.periodic.iter().map(|a| a.name()).collect();
        for (i, a) in d.periodic.iter().enumerate() {
            if d.periodic[..i].contains(a) {
                return Err(c.r.value(
                    "domain.periodic",
                    format!("{axes:?}"),
                    "each axis at most once",
                ));
            }
        }
        match (&d.min_m, &d.max_m) {
            (Some(min), Some(max)) => {
                c.corners("domain", min, max)?;
                let support = 2.0 * self.h_over_dx * self.dx_m;
                for a in &d.periodic {
                    let len = max[a.index()] - min[a.index()];
                    if len < 3.0 * support * (1.0 - 1e-12) {
                        return Err(c.r.other(
                            "domain.periodic",
                            format!(
                                "domain.periodic: the periodic length along {} is {len} m, \
                                 expected >= 3 support radii = {} m (6 h); enlarge the domain or \
                                 reduce dx_m",
                                a.name(),
                                3.0 * support
                            ),
                        ));
                    }
                }
                Ok(())
            }
            (None, None) if !d.periodic.is_empty() => Err(c.r.other(
                "domain.periodic",
                format!(
                    "domain.periodic = {axes:?} needs an explicit domain: set domain.min_m and \
                     domain.max_m"
                ),
            )),
            (None, None) => Ok(()),
            (Some(_), None) => Err(c.r.other(
                "domain.max_m",
                "domain.max_m is missing: give both domain.min_m and domain.max_m, or neither \
                 for the automatic box"
                    .into(),
            )),
            (None, Some(_)) => Err(c.r.other(
                "domain.min_m",
                "domain.min_m is missing: give both domain.min_m and domain.max_m, or neither \
                 for the automatic box"
                    .into(),
            )),
        }
    }

    fn validate_stop(&self, c: &Check) -> Result<(), SceneError> {
        let Some(s) = &self.stop else { return Ok(()) };
        if let Some(e) = s.kinetic_energy_below_j {
            c.non_negative("stop.kinetic_energy_below_j", e)?;
        }
        if let Some(f) = s.fluid_fraction_below {
            if !(f.is_finite() && f > 0.0 && f <= 1.0) {
                return Err(c
                    .r
                    .value("stop.fluid_fraction_below", f, "a fraction in (0, 1]"));
            }
        }
        c.finite("stop.min_time_s", s.min_time_s)
    }
}

fn validate_solid(c: &Check, key: &str, s: &SolidSpec) -> Result<(), SceneError> {
    let k = |name: &str| format!("{key}.{name}");
    if let Some(t) = s.remove_at_s() {
        c.finite(&k("remove_at_s"), t)?;
    }
    match s {
        SolidSpec::Box {
            min_m,
            max_m,
            open_faces,
            ..
        } => {
            c.corners(key, min_m, max_m)?;
            let mut open = [false; 6];
            for f in open_faces {
                open[f.index()] = true;
            }
            if open.iter().all(|o| *o) {
                return Err(c.r.other(
                    &k("open_faces"),
                    format!("{key}.open_faces: all six faces are open, so the box has no wall"),
                ));
            }
        }
        SolidSpec::Plane {
            point_m, normal, ..
        } => {
            c.finite3(&k("point_m"), point_m)?;
            c.direction(&k("normal"), normal)?;
        }
        SolidSpec::Rectangle {
            corner_m,
            edge1_m,
            edge2_m,
            ..
        } => {
            c.finite3(&k("corner_m"), corner_m)?;
            c.direction(&k("edge1_m"), edge1_m)?;
            c.direction(&k("edge2_m"), edge2_m)?;
            let dot: Real = (0..3).map(|a| edge1_m[a] * edge2_m[a]).sum();
            let n1: Real = edge1_m.iter().map(|x| x * x).sum::<Real>().sqrt();
            let n2: Real = edge2_m.iter().map(|x| x * x).sum::<Real>().sqrt();
            if dot.abs() > 1e-6 * n1 * n2 {
                return Err(c.r.value(
                    &k("edge2_m"),
                    fmt_v3(edge2_m),
                    &format!("an edge perpendicular to edge1_m = {}", fmt_v3(edge1_m)),
                ));
            }
        }
        SolidSpec::Cylinder {
            center_m,
            radius_m,
            from_m,
            to_m,
            ..
        } => {
            c.finite3(&k("center_m"), center_m)?;
            c.positive(&k("radius_m"), *radius_m)?;
            extent(c, key, *from_m, *to_m)?;
        }
        SolidSpec::Prism {
            polygon_m,
            from_m,
            to_m,
            open_edges,
            caps,
            ..
        } => {
            extent(c, key, *from_m, *to_m)?;
            let n = polygon_m.len();
            if n < 3 {
                return Err(c.r.value(
                    &k("polygon_m"),
                    format!("a list of {n} vertices"),
                    "at least 3 vertices [u, v]",
                ));
            }
            for (i, v) in polygon_m.iter().enumerate() {
                if !(v[0].is_finite() && v[1].is_finite()) {
                    return Err(c.r.value(
                        &format!("{key}.polygon_m[{i}]"),
                        format!("[{}, {}]", v[0], v[1]),
                        "two finite numbers",
                    ));
                }
                let w = polygon_m[(i + 1) % n];
                if *v == w {
                    return Err(c.r.other(
                        &k("polygon_m"),
                        format!(
                            "{key}.polygon_m: vertices {i} and {} coincide: remove the duplicate",
                            (i + 1) % n
                        ),
                    ));
                }
            }
            let area = polygon_signed_area(polygon_m);
            let (mut lo, mut hi) = ([Real::INFINITY; 2], [Real::NEG_INFINITY; 2]);
            for v in polygon_m {
                for a in 0..2 {
                    lo[a] = lo[a].min(v[a]);
                    hi[a] = hi[a].max(v[a]);
                }
            }
            let diag2 = (hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2);
            if area.abs() <= 1e-12 * diag2 {
                return Err(c.r.other(
                    &k("polygon_m"),
                    format!("{key}.polygon_m has zero area: its vertices are collinear"),
                ));
            }
            if let Some((a, b)) = polygon_crossing(polygon_m) {
                return Err(c.r.other(
                    &k("polygon_m"),
                    format!(
                        "{key}.polygon_m intersects itself (edges {a} and {b} cross): list the \
                         vertices in order around the polygon"
                    ),
                ));
            }
            if let Some(e) = open_edges.iter().find(|e| **e >= n) {
                return Err(c.r.value(
                    &k("open_edges"),
                    e,
                    &format!("edge indices < {n} (the polygon has {n} edges)"),
                ));
            }
            if !caps && (0..n).all(|e| open_edges.contains(&e)) {
                return Err(c.r.other(
                    &k("open_edges"),
                    format!("{key}: every edge is open and caps = false, so the prism has no wall"),
                ));
            }
        }
    }
    Ok(())
}

fn extent(c: &Check, key: &str, from: Real, to: Real) -> Result<(), SceneError> {
    c.finite(&format!("{key}.from_m"), from)?;
    c.finite(&format!("{key}.to_m"), to)?;
    if to > from {
        Ok(())
    } else {
        Err(c.r.value(
            &format!("{key}.to_m"),
            to,
            &format!("a coordinate > from_m = {from}"),
        ))
    }
}
