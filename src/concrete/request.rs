//! A concrete test as a person asks for it (a mix name, a preset or geometry file, bar
//! options): plain values that [`CaseRequest::case`] checks and turns into a [`ConcreteCase`].
//! `calib sim vfunnel|lbox|slump` and `calib converge` fill it from their arguments.

use super::case::{ConcreteCase, Material, RestraintMode};
use super::geometry::{LBoxSpec, SlumpSpec, TestSpec, VFunnelSpec};
use super::mix::MixBook;
use crate::scene::schema::{ViscosityOperatorKind, ViscosityPreconditionerKind};
use crate::sph::Real;
use std::path::{Path, PathBuf};

/// What the options of a concrete test say; `None` is the default of each.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CaseRequest {
    /// Mix name in the mixes file (default series2).
    pub mix: Option<String>,
    /// Mixes file (default: the shipped data/mixes.toml).
    pub mixes: Option<PathBuf>,
    /// Restraint on (b), off (nb) or both (b and nb; a case starts with b); required unless
    /// `delta_n` (which starts with b), except for the slump flow, which has no opening and so
    /// no restraint zone (always off, the option refused).
    pub restraint: Option<RestraintMode>,
    /// Geometry file (default: the test's preset).
    pub geometry: Option<PathBuf>,
    /// V-funnel preset: jsce (default) or efnarc.
    pub preset: Option<String>,
    /// L-box: bar columns across the width.
    pub columns: Option<u32>,
    /// L-box: bar rows along the flow.
    pub rows: Option<u32>,
    /// L-box: clear gap between bars, m.
    pub gap_m: Option<Real>,
    /// L-box: both restraint settings and Delta N.
    pub delta_n: bool,
    /// Constitutive law (default VGM).
    pub material: Option<Material>,
    /// No-slip walls instead of the mix's wall slip law.
    pub no_wall_slip: bool,
    /// Simulated time after the gate opens, s (default: the geometry's).
    pub end_time_s: Option<Real>,
    /// Discrete viscous operator (default: the solver's).
    pub viscosity_operator: Option<ViscosityOperatorKind>,
    /// Preconditioner of the viscosity solve (default: the solver's).
    pub viscosity_preconditioner: Option<ViscosityPreconditionerKind>,
    /// The time step's cap, s (default: the solver's).
    pub max_dt_s: Option<Real>,
    /// DFSPH's density solve with tension (interior particles may pull: the rule of stops
    /// 1-19, not converged in the time step in the V-funnel).
    pub density_tension: bool,
    /// DFSPH's density solve without its kappa >= 0 clamp (the growing active set of stops
    /// 20-24).
    pub no_density_clamp: bool,
    /// The wall's dummy-particle pressure (default: the solver's).
    pub wall_pressure: Option<crate::scene::schema::WallPressureKind>,
    /// The rheology reads a kernel average of the pressure.
    pub rheology_pressure_smoothing: bool,
    /// The most the time step may grow per step (default: the solver's, 0.05).
    pub max_dt_growth: Option<Real>,
    /// Particles within this distance (m) upstream of an outlet do not count for the CFL.
    pub cfl_outlet_margin: Option<Real>,
    /// The largest viscous number dt mu_ref / (rho0 dx^2) of a step (default: no limit).
    pub max_viscous_number: Option<Real>,
    /// Its reference viscosity mu_ref, Pa s (with `max_viscous_number`).
    pub viscous_reference: Option<Real>,
    /// Pressure-viscosity coupling passes per step (default: the solver's, 1).
    pub coupling_iterations: Option<usize>,
    /// The viscous term's weight in the coupling passes (default: the solver's, 0).
    pub coupling_viscous_weight: Option<Real>,
    /// Each coupling pass solves the total pressure again (default false: an increment).
    pub coupling_total_pressure: bool,
    /// The last one or two steps before an output share the rest (stops 1-23) instead of
    /// equal steps over the interval.
    pub uneven_output_steps: bool,
}

/// A request that does not describe a case; the message says which option is at fault.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct RequestError(pub String);

fn bad(m: impl Into<String>) -> RequestError {
    RequestError(m.into())
}

/// The test `name` names (`vfunnel`, `lbox` or `slump`), where it names one rather than a
/// scene file.
pub fn test_name(name: &Path) -> Option<&'static str> {
    match name.to_str() {
        Some("vfunnel") => Some("vfunnel"),
        Some("lbox") => Some("lbox"),
        Some("slump") => Some("slump"),
        _ => None,
    }
}

/// `calib sim vfunnel|lbox|slump`: the case, whether it runs with and without the restraint
/// (and Delta N), and the output folder.
#[derive(Clone, Debug)]
pub struct SimJob {
    pub case: ConcreteCase,
    pub both: bool,
    pub out: PathBuf,
    /// Replicas of an ensemble (`--replicas`, default 1: the case alone), see
    /// [`super::ensemble`].
    pub replicas: u32,
}

impl SimJob {
    /// The job as an ensemble of `replicas` (None: as it is); 0 is refused naming the option.
    pub fn with_replicas(self, replicas: Option<u32>) -> Result<SimJob, RequestError> {
        match replicas {
            None => Ok(self),
            Some(0) => Err(bad("--replicas 0: expected an integer >= 1")),
            Some(r) => Ok(SimJob {
                replicas: r,
                ..self
            }),
        }
    }
}

impl CaseRequest {
    /// Whether any option was given.
    pub fn given(&self) -> bool {
        *self != CaseRequest::default()
    }

    /// Refuses these options for a scene file (`calib sim SCENE.toml`): they describe a test.
    pub fn for_scene_file(&self) -> Result<(), RequestError> {
        if self.given() {
            return Err(bad(
                "--mix, --restraint, --columns, ... apply to `calib sim vfunnel` and `calib sim \
                 lbox`, not to a scene file",
            ));
        }
        Ok(())
    }

    /// Refuses these options for a study file (`calib converge STUDY.toml`): its `[base]`
    /// sets them.
    pub fn for_study_file(&self, file: &Path) -> Result<(), RequestError> {
        if self.given() {
            return Err(bad(format!(
                "{}: --mix, --restraint, --columns, ... apply to `calib converge vfunnel` \
                 and `calib converge lbox`; a study file sets them in [base]",
                file.display()
            )));
        }
        Ok(())
    }

    /// Whether both restraint settings run (`delta_n` or restraint both).
    pub fn both(&self) -> bool {
        self.delta_n || self.restraint == Some(RestraintMode::Both)
    }

    /// The runs `calib converge` makes at each spacing: the restraint setting given (delta_n
    /// alone: both), else the paper's b.
    pub fn mode(&self) -> RestraintMode {
        match (self.restraint, self.delta_n) {
            (Some(mode), _) => mode,
            (None, true) => RestraintMode::Both,
            (None, false) => RestraintMode::On,
        }
    }

    /// `calib sim`'s job of `test` at `dx_m`, into `out` (default
    /// results/sim-TEST-MIX[-b|-nb], the slump flow without the suffix; with both restraint
    /// settings, b/ and nb/ in it).
    pub fn sim_job(
        &self,
        test: &str,
        dx_m: Option<Real>,
        out: Option<PathBuf>,
    ) -> Result<SimJob, RequestError> {
        let case = self.case(test, dx_m)?;
        let both = self.both();
        if both && test == "vfunnel" {
            return Err(bad(
                "--restraint both: `calib sim vfunnel` runs one restraint setting (on or off); \
                 `calib converge vfunnel` takes both",
            ));
        }
        let out = out.unwrap_or_else(|| {
            let runs = match (both, case.restraint) {
                _ if test == "slump" => "",
                (true, _) => "",
                (false, true) => "-b",
                (false, false) => "-nb",
            };
            PathBuf::from("results").join(format!("sim-{test}-{}{runs}", case.mix.name))
        });
        Ok(SimJob {
            case,
            both,
            out,
            replicas: 1,
        })
    }

    /// The case of `test` ("vfunnel", "lbox" or "slump") at spacing `dx_m` (default 10 mm),
    /// its scene built once so that bad input fails here (restraint as given; `delta_n` flips
    /// it later).
    pub fn case(&self, test: &str, dx_m: Option<Real>) -> Result<ConcreteCase, RequestError> {
        let book = match &self.mixes {
            Some(p) => MixBook::load(p).map_err(|e| bad(e.to_string()))?,
            None => MixBook::shipped(),
        };
        let mix_name = self.mix.as_deref().unwrap_or("series2");
        let mix = book.get(mix_name).map_err(|e| bad(e.to_string()))?;
        let mut spec = self.test_spec(test)?;
        self.apply_options(&mut spec)?;
        let restraint = match self.restraint {
            _ if test == "slump" && self.restraint.is_some() => {
                return Err(bad(
                    "--restraint: the slump flow has no opening, so the restraint (spec \
                     section 3) has no zone there; leave the option out",
                ))
            }
            _ if test == "slump" => false,
            Some(mode) => mode != RestraintMode::Off,
            None if self.delta_n => true,
            None => return Err(bad("--restraint on|off is required (the paper's b and nb)")),
        };
        let mut case = ConcreteCase::new(spec, mix, restraint, dx_m.unwrap_or(0.01));
        case.material = self.material.unwrap_or(Material::Vgm);
        case.wall_slip = !self.no_wall_slip;
        case.viscosity_operator = self.viscosity_operator;
        case.viscosity_preconditioner = self.viscosity_preconditioner;
        if let Some(dt) = self.max_dt_s {
            crate::check::positive("--max-dt", dt).map_err(|e| bad(format!("{e} (s)")))?;
        }
        case.max_dt_s = self.max_dt_s;
        if self.density_tension {
            case.density_tension = Some(true);
        }
        if self.no_density_clamp {
            case.density_clamp = Some(false);
        }
        case.wall_pressure = self.wall_pressure;
        if self.rheology_pressure_smoothing {
            case.rheology_pressure_smoothing = Some(true);
        }
        if let Some(g) = self.max_dt_growth {
            if !(g > 0.0) {
                return Err(bad(format!(
                    "--max-dt-growth = {g}: expected a fraction > 0 (1e9 for no limit)"
                )));
            }
        }
        case.max_dt_growth = self.max_dt_growth;
        if let Some(m) = self.cfl_outlet_margin {
            if !(m >= 0.0) {
                return Err(bad(format!(
                    "--cfl-outlet-margin = {m}: expected a distance >= 0 (m)"
                )));
            }
        }
        case.cfl_outlet_margin_m = self.cfl_outlet_margin;
        for (flag, v) in [
            ("--max-viscous-number", self.max_viscous_number),
            ("--viscous-reference", self.viscous_reference),
        ] {
            if let Some(d) = v {
                if !(d > 0.0 && d.is_finite()) {
                    return Err(bad(format!("{flag} = {d}: expected a finite number > 0")));
                }
            }
        }
        if self.max_viscous_number.is_some() != self.viscous_reference.is_some() {
            return Err(bad(
                "--max-viscous-number and --viscous-reference go together (the number dt mu / \
                 (rho dx^2) at the viscosity mu, Pa s)"
                    .to_string(),
            ));
        }
        case.max_viscous_number = self.max_viscous_number;
        case.viscous_reference_pa_s = self.viscous_reference;
        if self.coupling_iterations == Some(0) {
            return Err(bad(
                "--coupling-iterations = 0: expected an integer >= 1 (1: the split alone)"
                    .to_string(),
            ));
        }
        case.coupling_iterations = self.coupling_iterations;
        if let Some(w) = self.coupling_viscous_weight {
            if !(w >= 0.0 && w.is_finite()) {
                return Err(bad(format!(
                    "--coupling-viscous-weight = {w}: expected a finite number >= 0"
                )));
            }
        }
        case.coupling_viscous_weight = self.coupling_viscous_weight;
        case.coupling_total_pressure = self.coupling_total_pressure.then_some(true);
        if self.uneven_output_steps {
            case.even_output_steps = Some(false);
        }
        case.scene().map_err(|e| bad(format!("{test}: {e}")))?;
        Ok(case)
    }

    /// The geometry: the file's, else the test's preset; it must be of the test run.
    fn test_spec(&self, test: &str) -> Result<TestSpec, RequestError> {
        let spec = match &self.geometry {
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|e| {
                    bad(format!(
                        "{}: cannot read the geometry file: {e}",
                        p.display()
                    ))
                })?;
                TestSpec::parse(&text).map_err(|e| bad(format!("{}: {e}", p.display())))?
            }
            None => {
                let preset = match (test, self.preset.as_deref()) {
                    ("vfunnel", None) => "jsce",
                    ("vfunnel", Some(p @ ("jsce" | "efnarc"))) => p,
                    ("vfunnel", Some(p)) => {
                        return Err(bad(format!("--preset {p}: expected jsce or efnarc")))
                    }
                    (_, Some(_)) => return Err(bad("--preset applies to vfunnel only")),
                    ("slump", None) => "slump",
                    _ => "lbox",
                };
                TestSpec::preset(preset).expect("known preset")
            }
        };
        if spec.kind() != test {
            return Err(bad(format!(
                "{}: test = \"{}\", but the command runs {test}",
                self.geometry
                    .as_ref()
                    .map(|p| p.display().to_string())
                    .unwrap_or_default(),
                spec.kind()
            )));
        }
        Ok(spec)
    }

    /// The end time and the L-box's bar options onto `spec`.
    fn apply_options(&self, spec: &mut TestSpec) -> Result<(), RequestError> {
        match spec {
            TestSpec::Vfunnel(VFunnelSpec { end_time_s, .. })
            | TestSpec::Slump(SlumpSpec { end_time_s, .. }) => {
                if self.columns.is_some()
                    || self.rows.is_some()
                    || self.gap_m.is_some()
                    || self.delta_n
                {
                    return Err(bad(
                        "--columns, --rows, --gap and --delta-n apply to lbox only",
                    ));
                }
                if let Some(t) = self.end_time_s {
                    *end_time_s = t;
                }
            }
            TestSpec::Lbox(LBoxSpec {
                end_time_s, bars, ..
            }) => {
                if let Some(t) = self.end_time_s {
                    *end_time_s = t;
                }
                if let Some(n) = self.columns {
                    bars.columns = Some(n);
                    if self.gap_m.is_none() {
                        bars.gap_m = None;
                    }
                }
                if let Some(g) = self.gap_m {
                    bars.gap_m = Some(g);
                    if self.columns.is_none() {
                        bars.columns = None;
                    }
                }
                if let Some(r) = self.rows {
                    bars.rows = r;
                }
            }
        }
        Ok(())
    }
}
