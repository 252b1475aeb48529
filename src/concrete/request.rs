//! A concrete test as a person asks for it (a mix name, a preset or geometry file, bar
//! options): plain values that [`CaseRequest::case`] checks and turns into a [`ConcreteCase`].
//! `calib sim vfunnel|lbox` and `calib converge` fill it from their arguments.

use super::case::{ConcreteCase, Material};
use super::geometry::{LBoxSpec, TestSpec, VFunnelSpec};
use super::mix::MixBook;
use crate::scene::schema::{ViscosityOperatorKind, ViscosityPreconditionerKind};
use crate::sph::Real;
use std::path::PathBuf;

/// What the options of a concrete test say; `None` is the default of each.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CaseRequest {
    /// Mix name in the mixes file (default series2).
    pub mix: Option<String>,
    /// Mixes file (default: the shipped data/mixes.toml).
    pub mixes: Option<PathBuf>,
    /// Restraint on (b) or off (nb); required unless `delta_n` (which starts with b).
    pub restraint: Option<bool>,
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
}

/// A request that does not describe a case; the message says which option is at fault.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct RequestError(pub String);

fn bad(m: impl Into<String>) -> RequestError {
    RequestError(m.into())
}

impl CaseRequest {
    /// The case of `test` ("vfunnel" or "lbox") at spacing `dx_m` (default 10 mm), its scene
    /// built once so that bad input fails here (restraint as given; `delta_n` flips it later).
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
            Some(on) => on,
            None if self.delta_n => true,
            None => return Err(bad("--restraint on|off is required (the paper's b and nb)")),
        };
        let mut case = ConcreteCase::new(spec, mix, restraint, dx_m.unwrap_or(0.01));
        case.material = self.material.unwrap_or(Material::Vgm);
        case.wall_slip = !self.no_wall_slip;
        case.viscosity_operator = self.viscosity_operator;
        case.viscosity_preconditioner = self.viscosity_preconditioner;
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
            TestSpec::Vfunnel(VFunnelSpec { end_time_s, .. }) => {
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
