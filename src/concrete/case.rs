//! One concrete test case (test geometry, mix, material model, restraint on/off, resolution)
//! and what it gives back: the curves fit and sweep work with. `ConcreteCase::run` is the only
//! way calibration and studies reach the solver (through [`crate::case::simulate`]).

use super::geometry::{GeometryError, TestSpec};
use super::mix::NamedMix;
use crate::case::{simulate, CaseError, Curves, Hooks};
use crate::rheology::{Regularisation, Restraint, RheologyConfig, VgmParams};
use crate::scene::{self, SceneSpec};
use crate::sph::world::StopReason;
use crate::sph::Real;
use serde::{Deserialize, Serialize};

/// The constitutive law of a case.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Material {
    /// [Li2019]'s VGM with the mix's Table 2 values (and the restraint when on).
    #[default]
    Vgm,
    /// The Bingham baseline ([`super::mix::Mix::bingham`]); the restraint does not apply.
    Bingham,
}

impl crate::choice::Choice for Material {
    fn choices() -> Vec<(Material, &'static str, &'static str)> {
        vec![
            (Material::Vgm, "vgm", ""),
            (Material::Bingham, "bingham", ""),
        ]
    }
}

/// Which runs a case has: the paper's b (restraint on) and nb (off).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum RestraintMode {
    /// b and nb, and Delta N = N_pass,nb - N_pass,b.
    #[default]
    Both,
    On,
    Off,
}

impl RestraintMode {
    /// The restraint flags of the runs, in run order (b first).
    pub fn runs(self) -> &'static [bool] {
        match self {
            RestraintMode::Both => &[true, false],
            RestraintMode::On => &[true],
            RestraintMode::Off => &[false],
        }
    }

    /// The paper's name of the runs: b, nb, or both.
    pub fn tag(self) -> &'static str {
        match self {
            RestraintMode::On => "b",
            RestraintMode::Off => "nb",
            RestraintMode::Both => "both",
        }
    }
}

impl crate::choice::Choice for RestraintMode {
    fn choices() -> Vec<(RestraintMode, &'static str, &'static str)> {
        vec![
            (
                RestraintMode::On,
                "on",
                "With the restraint (the paper's b)",
            ),
            (RestraintMode::Off, "off", "Without it (nb)"),
            (
                RestraintMode::Both,
                "both",
                "Both runs: on the L-box the same as --delta-n; `calib converge` takes it for \
                 either test",
            ),
        ]
    }
}

fn default_h() -> Real {
    1.3
}
fn yes() -> bool {
    true
}

/// Everything that determines a run. Serialised (JSON) it is the key of the caches.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ConcreteCase {
    pub test: TestSpec,
    pub mix: NamedMix,
    #[serde(default)]
    pub material: Material,
    /// Boundary restraint on (the paper's "b") or off ("nb").
    pub restraint: bool,
    /// Wall slip (spec section 4) with the mix's tau_sy, eta_s; off = no-slip walls.
    #[serde(default = "yes")]
    pub wall_slip: bool,
    /// Particle spacing, m.
    pub dx_m: Real,
    #[serde(default = "default_h")]
    pub h_over_dx: Real,
    /// Viscosity solver tolerance (default: the solver's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscosity_tolerance: Option<Real>,
    /// The discrete viscous operator (default: the solver's, the deferred stress divergence); absent from the
    /// JSON (and so from the case key) when not set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscosity_operator: Option<crate::scene::schema::ViscosityOperatorKind>,
    /// The viscosity solve's preconditioner (default: the solver's); absent from the JSON
    /// (and so from the case key) when not set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscosity_preconditioner: Option<crate::scene::schema::ViscosityPreconditionerKind>,
    /// The seeded perturbation of the initial positions of an ensemble's replica
    /// ([`ConcreteCase::replica`]); absent from the JSON (and so from the case key) when not
    /// set, so replica 0, the unperturbed case, keeps the key it had before ensembles.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jitter: Option<crate::scene::schema::JitterSpec>,
    /// The time step's cap, s (default: the solver's, 5 ms); absent from the JSON (and so from
    /// the case key) when not set. The V-funnel's outflow depends on it (issue 12, stop 19:
    /// series 1 at 20 mm empties at 6.26 s with 5 ms and has passed 12.3 of 22.3 kg at 20 s
    /// with 2.5 ms; `concrete::vfunnel_outflow_converges_in_the_time_step`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_dt_s: Option<Real>,
    /// Whether DFSPH's density solve lets interior particles carry tension (default: the
    /// solver's, false; `sph::setup::DfsphParams::density_tension`); absent from the JSON (and
    /// so from the case key) when not set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density_tension: Option<bool>,
    /// Whether DFSPH's density solve keeps kappa >= 0 (default: the solver's, true;
    /// `sph::setup::DfsphParams::density_clamp`); absent from the JSON (and so from the case
    /// key) when not set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density_clamp: Option<bool>,
    /// The wall's dummy-particle pressure (default: the solver's, mirror;
    /// `sph::setup::WallPressure`); absent from the JSON (and so from the case key) when not
    /// set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_pressure: Option<crate::scene::schema::WallPressureKind>,
    /// The rheology reads a kernel average of the pressure
    /// (`sph::setup::SolverParams::rheology_pressure_smoothing`); absent from the JSON (and so
    /// from the case key) when not set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rheology_pressure_smoothing: Option<bool>,
    /// The most the time step may grow per step (`sph::setup::SolverParams::max_dt_growth`,
    /// default 0.05); absent from the JSON (and so from the case key) when not set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_dt_growth: Option<Real>,
    /// Particles within this distance upstream of the outlet do not count for the CFL limit
    /// (`sph::setup::SolverParams::cfl_outlet_margin_m`); absent from the JSON when unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cfl_outlet_margin_m: Option<Real>,
    /// The largest viscous number of a step (`sph::setup::SolverParams::max_viscous_number`);
    /// absent from the JSON (and so from the case key) when unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_viscous_number: Option<Real>,
    /// Its reference viscosity, Pa s (`[solver] viscous_reference_pa_s`); absent when unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscous_reference_pa_s: Option<Real>,
    /// Pressure-viscosity coupling passes per step (`sph::setup::SolverParams::
    /// coupling_iterations`); absent from the JSON (and so from the case key) when unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coupling_iterations: Option<usize>,
    /// The viscous term's weight in them (`sph::setup::DfsphParams::coupling_viscous_weight`);
    /// absent when unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coupling_viscous_weight: Option<Real>,
    /// `sph::setup::DfsphParams::coupling_total_pressure`; absent when unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coupling_total_pressure: Option<bool>,
    /// Equal steps to each output time (`sph::setup::SolverParams::even_output_steps`,
    /// default true); absent from the JSON (and so from the case key) when not set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub even_output_steps: Option<bool>,
}

/// What a case run gives back, on the output grid (every 0.1 s from the gate opening).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Outcome {
    pub test: String,
    /// Time since the gate opened, s.
    pub time_s: Vec<Real>,
    /// V-funnel: mass out of the outlet, kg.
    pub outflow_mass_kg: Vec<Real>,
    /// L-box: particles past the first bar row.
    pub n_pass: Vec<Real>,
    /// L-box: flow front in the trough, m beyond the gate.
    pub front_m: Vec<Real>,
    /// L-box: particles stopped between the gate and the first row.
    pub stopped: Vec<Real>,
    /// Mass of material at the start, kg.
    pub fill_mass_kg: Real,
    /// Its volume at rest density, m^3.
    #[serde(default)]
    pub fill_volume_m3: Real,
    /// The deepest fluid particle centre behind a wall or bar surface at any output time, m,
    /// and how many particles a step carried behind one and the solver put back (see
    /// `sph::SolverParams::wall_projection`), with the deepest of those, m.
    #[serde(default)]
    pub wall_penetration_max_m: Real,
    #[serde(default)]
    pub wall_corrections: u64,
    #[serde(default)]
    pub wall_correction_max_m: Real,
    /// V-funnel: the time the last particle left, s (None if it did not empty).
    pub outflow_time_s: Option<Real>,
    /// Slump flow: the spread diameter over time, T500 and the final spread.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slump: Option<super::slump::SpreadCurve>,
    /// Why the run stopped: "end_time", "fluid_gone", "kinetic_energy", "fluid_fraction".
    pub stop: String,
    pub fluid_particles: usize,
    pub boundary_particles: usize,
    pub steps: u64,
    pub wall_s: f64,
}

impl Outcome {
    /// Linear interpolation of `values` at time `t` (clamped to the last value after the end:
    /// a finished V-funnel stays empty).
    pub fn at(&self, values: &[Real], t: Real) -> Real {
        interp(&self.time_s, values, t)
    }

    /// One of the outcome's columns (`outflow_mass_kg`, `n_pass`, ...) as a time curve.
    pub fn curve(&self, values: &[Real]) -> TimeCurve {
        TimeCurve {
            time_s: self.time_s.clone(),
            value: values.to_vec(),
        }
    }
}

/// A quantity sampled in time: `value[k]` at `time_s[k]` (s), times increasing. The one type of
/// a time curve in calib (outcome columns, Delta N, the report's and the fit's curves).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct TimeCurve {
    pub time_s: Vec<Real>,
    pub value: Vec<Real>,
}

impl TimeCurve {
    /// The value at `t` by linear interpolation, clamped at both ends ([`interp`]).
    pub fn at(&self, t: Real) -> Real {
        interp(&self.time_s, &self.value, t)
    }
    pub fn points(&self) -> Vec<(Real, Real)> {
        self.time_s
            .iter()
            .copied()
            .zip(self.value.iter().copied())
            .collect()
    }
}

/// N_pass of the two runs of an L-box case and Delta N = N_pass,nb - N_pass,b, on one grid.
#[derive(Clone, Debug, PartialEq)]
pub struct DeltaN {
    /// Time since the gate opened, s.
    pub time_s: Vec<Real>,
    pub n_pass_nb: Vec<Real>,
    pub n_pass_b: Vec<Real>,
}

impl DeltaN {
    /// Delta N(t) = N_pass,nb(t) - N_pass,b(t) of the runs with (`b`) and without (`nb`) the
    /// restraint, the one definition every table, plot and check uses.
    ///
    /// Unequal time grids: Delta N is given on the longer of the two grids (both start at the
    /// opening and step by the output interval, so the shorter is a prefix of the longer), each
    /// run's N_pass interpolated there and held at its last value after its end. A run stops
    /// early only on a stop condition (at rest, emptied), and its N_pass then stays what it
    /// was, so holding it is the physics; truncating at the shorter grid would drop the times
    /// at which the other run still moves, and with them the late maximum of Delta N. On equal
    /// grids this is the plain difference, sample by sample.
    pub fn of(b: &Outcome, nb: &Outcome) -> DeltaN {
        let time_s = if nb.time_s.len() > b.time_s.len() {
            nb.time_s.clone()
        } else {
            b.time_s.clone()
        };
        DeltaN {
            n_pass_nb: time_s.iter().map(|&t| nb.at(&nb.n_pass, t)).collect(),
            n_pass_b: time_s.iter().map(|&t| b.at(&b.n_pass, t)).collect(),
            time_s,
        }
    }

    /// Delta N at each time.
    pub fn values(&self) -> Vec<Real> {
        self.n_pass_nb
            .iter()
            .zip(&self.n_pass_b)
            .map(|(nb, b)| nb - b)
            .collect()
    }

    /// Delta N as a time curve.
    pub fn curve(&self) -> TimeCurve {
        TimeCurve {
            time_s: self.time_s.clone(),
            value: self.values(),
        }
    }

    /// The first maximum of Delta N and its time (NaN time when there are no samples).
    pub fn max(&self) -> (Real, Real) {
        let mut max = (Real::NEG_INFINITY, Real::NAN);
        for (&t, d) in self.time_s.iter().zip(self.values()) {
            if d > max.0 {
                max = (d, t);
            }
        }
        max
    }
}

/// Linear interpolation in a table sorted by `x`, clamped at both ends.
pub fn interp(x: &[Real], y: &[Real], t: Real) -> Real {
    if x.is_empty() {
        return Real::NAN;
    }
    if t <= x[0] {
        return y[0];
    }
    let k = x.partition_point(|&v| v <= t);
    if k >= x.len() {
        return y[x.len() - 1];
    }
    let (x0, x1, y0, y1) = (x[k - 1], x[k], y[k - 1], y[k]);
    if x1 == x0 {
        y1
    } else {
        y0 + (y1 - y0) * (t - x0) / (x1 - x0)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ConcreteError {
    #[error("{0}")]
    Geometry(#[from] GeometryError),
    #[error(transparent)]
    Case(#[from] CaseError),
}

impl ConcreteError {
    /// Whether the run diverged ([`CaseError::is_diverged`]), rather than could not start.
    pub fn is_diverged(&self) -> bool {
        matches!(self, ConcreteError::Case(e) if e.is_diverged())
    }
}

impl ConcreteCase {
    /// A case with the preset geometry of `test` ("vfunnel", "efnarc", "lbox", "slump").
    pub fn new(test: TestSpec, mix: NamedMix, restraint: bool, dx_m: Real) -> ConcreteCase {
        ConcreteCase {
            test,
            mix,
            material: Material::Vgm,
            restraint,
            wall_slip: true,
            dx_m,
            h_over_dx: default_h(),
            viscosity_tolerance: None,
            viscosity_operator: None,
            viscosity_preconditioner: None,
            jitter: None,
            max_dt_s: None,
            density_tension: None,
            density_clamp: None,
            wall_pressure: None,
            rheology_pressure_smoothing: None,
            max_dt_growth: None,
            cfl_outlet_margin_m: None,
            max_viscous_number: None,
            viscous_reference_pa_s: None,
            coupling_iterations: None,
            coupling_viscous_weight: None,
            coupling_total_pressure: None,
            even_output_steps: None,
        }
    }

    /// The same case with the restraint switched.
    pub fn with_restraint(&self, on: bool) -> ConcreteCase {
        ConcreteCase {
            restraint: on,
            ..self.clone()
        }
    }

    /// A stable hex key of everything that determines the result: the case and calib's
    /// version and source hash (blake3 of its JSON).
    pub fn key(&self) -> String {
        // versioned by the source's hash, not the commit: see `output::source_hash`
        let (v, c) = (crate::output::version().0, crate::output::source_hash());
        let json = serde_json::to_string(self).expect("cases serialise");
        let mut h = blake3::Hasher::new();
        h.update(b"calib case v2\n");
        h.update(v.as_bytes());
        h.update(b"\n");
        h.update(c.as_bytes());
        h.update(b"\n");
        h.update(json.as_bytes());
        h.finalize().to_hex().to_string()
    }

    /// The scene this case runs: geometry at dx, the mix's density, rheology and wall slip.
    pub fn scene(&self) -> Result<SceneSpec, ConcreteError> {
        self.test.validate()?;
        crate::check::positive("dx_m", self.dx_m).map_err(GeometryError::from)?;
        let (dx, h) = (self.dx_m, self.h_over_dx);
        let mut s = match &self.test {
            TestSpec::Vfunnel(v) => v.scene(dx, h, self.material(v.restraint_zone())),
            TestSpec::Lbox(l) => {
                let lay = l.layout()?;
                l.scene(dx, h, &lay, self.material(l.restraint_zone(&lay)))
            }
            // no opening, so no restraint zone: with the restraint on, sigma_n = sigma_n0
            TestSpec::Slump(sl) => sl.scene(dx, h, self.material(vec![])),
        };
        s.origin = format!(
            "{} ({}, restraint {})",
            self.test.kind(),
            self.mix.name,
            if self.restraint { "on" } else { "off" }
        );
        s.solver.viscosity_tolerance = self.viscosity_tolerance.or(s.solver.viscosity_tolerance);
        s.solver.viscosity_operator = self.viscosity_operator.or(s.solver.viscosity_operator);
        s.solver.viscosity_preconditioner = self
            .viscosity_preconditioner
            .or(s.solver.viscosity_preconditioner);
        s.solver.max_dt_s = self.max_dt_s.or(s.solver.max_dt_s);
        s.solver.density_tension = self.density_tension.or(s.solver.density_tension);
        s.solver.density_clamp = self.density_clamp.or(s.solver.density_clamp);
        s.solver.wall_pressure = self.wall_pressure.or(s.solver.wall_pressure);
        s.solver.rheology_pressure_smoothing = self
            .rheology_pressure_smoothing
            .or(s.solver.rheology_pressure_smoothing);
        s.solver.max_dt_growth = self.max_dt_growth.or(s.solver.max_dt_growth);
        s.solver.cfl_outlet_margin_m = self.cfl_outlet_margin_m.or(s.solver.cfl_outlet_margin_m);
        s.solver.max_viscous_number = self.max_viscous_number.or(s.solver.max_viscous_number);
        s.solver.viscous_reference_pa_s = self
            .viscous_reference_pa_s
            .or(s.solver.viscous_reference_pa_s);
        s.solver.coupling_iterations = self.coupling_iterations.or(s.solver.coupling_iterations);
        s.solver.coupling_viscous_weight = self
            .coupling_viscous_weight
            .or(s.solver.coupling_viscous_weight);
        s.solver.coupling_total_pressure = self
            .coupling_total_pressure
            .or(s.solver.coupling_total_pressure);
        s.solver.even_output_steps = self.even_output_steps.or(s.solver.even_output_steps);
        s.fluid.jitter = self.jitter;
        s.validate().map_err(CaseError::from)?;
        Ok(s)
    }

    /// The mix as the scene's material: its density, the law of [`ConcreteCase::material`]
    /// (VGM with the restraint in `zones` when on, or Bingham) and its wall slip when on.
    fn material(&self, zones: Vec<crate::rheology::ZoneBox>) -> scene::Material {
        let m = &self.mix.mix;
        let rheology = match self.material {
            Material::Vgm => RheologyConfig::Vgm(VgmParams {
                restraint: self.restraint.then_some(Restraint {
                    enabled: true,
                    a_pa: m.restraint.a_pa,
                    b_pa: m.restraint.b_pa,
                    strain_limit: m.restraint.strain_limit,
                    zones,
                }),
                ..m.vgm.clone()
            }),
            Material::Bingham => {
                let b = m.bingham();
                RheologyConfig::Bingham {
                    yield_stress_pa: b.yield_stress_pa,
                    plastic_viscosity_pa_s: b.plastic_viscosity_pa_s,
                    regularisation: Regularisation::default(),
                }
            }
        };
        scene::Material {
            density_kg_m3: m.density(),
            rheology,
            wall_slip: self.wall_slip.then(|| m.wall_slip.clone()),
        }
    }

    /// Runs the case.
    pub fn run(&self, hooks: Hooks<'_>) -> Result<Outcome, ConcreteError> {
        let scene = self.scene()?;
        let curves = simulate(&scene, hooks)?;
        Ok(self.outcome(&curves))
    }

    /// The outcome of a finished run of [`ConcreteCase::scene`].
    pub fn outcome(&self, curves: &Curves) -> Outcome {
        let samples: Vec<_> = curves.samples.iter().filter(|s| s.time >= -1e-9).collect();
        let col = |k: usize| -> Vec<Real> {
            samples
                .iter()
                .map(|s| s.probes.get(k).copied().unwrap_or(0.0))
                .collect()
        };
        let is_lbox = matches!(self.test, TestSpec::Lbox(_));
        let fill = curves.fluid_particles as Real * curves.particle_mass_kg;
        let stop = match curves.stop {
            StopReason::EndTime => "end_time",
            StopReason::FluidGone => "fluid_gone",
            StopReason::KineticEnergy => "kinetic_energy",
            StopReason::FluidFraction => "fluid_fraction",
        };
        // output times are k * interval; rounding to 1e-9 s writes 0.3, not 0.30000000000000004
        let time_s: Vec<Real> = samples
            .iter()
            .map(|s| (s.time.max(0.0) * 1e9).round() / 1e9)
            .collect();
        let outflow_time_s = (curves.stop == StopReason::FluidGone)
            .then(|| time_s.last().copied())
            .flatten();
        let slump = matches!(self.test, TestSpec::Slump(_)).then(|| {
            let fronts: Vec<Vec<Real>> = samples.iter().map(|s| s.probes.clone()).collect();
            super::slump::SpreadCurve::of(&time_s, &fronts, self.dx_m)
        });
        Outcome {
            test: self.test.kind().to_string(),
            outflow_mass_kg: samples.iter().map(|s| s.outflow_mass).collect(),
            n_pass: if is_lbox { col(0) } else { vec![] },
            front_m: if is_lbox { col(1) } else { vec![] },
            stopped: if is_lbox { col(2) } else { vec![] },
            time_s,
            fill_mass_kg: fill,
            fill_volume_m3: curves.fill_volume_m3,
            wall_penetration_max_m: curves.max_wall_penetration_m(),
            wall_corrections: curves.samples.last().map_or(0, |s| s.wall_corrections),
            wall_correction_max_m: curves
                .samples
                .last()
                .map_or(0.0, |s| s.wall_correction_max_m),
            outflow_time_s,
            slump,
            stop: stop.to_string(),
            fluid_particles: curves.fluid_particles,
            boundary_particles: curves.boundary_particles,
            steps: curves.counters.steps,
            wall_s: curves.wall_s,
        }
    }
}
