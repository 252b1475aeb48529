//! `calib sim vfunnel|lbox --mix NAME --restraint on|off ...`: the paper's two tests.

use super::runner::run_scene;
use super::Failure;
use crate::concrete::request::CaseRequest;
use crate::concrete::{files, ConcreteCase, DeltaN, Material, Outcome};
use crate::scene::schema::{ViscosityOperatorKind, ViscosityPreconditionerKind};
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum OnOff {
    /// With the restraint (the paper's b).
    On,
    /// Without it (nb).
    Off,
    /// Both runs: on the L-box the same as --delta-n; `calib converge` takes it for either test.
    Both,
}

/// `--viscosity-operator`.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum ViscosityOperatorArg {
    /// The Weiler 2018 Laplacian (the solver's default).
    Laplacian,
    /// The divergence of the rheology's stress (`[solver] viscosity_operator`).
    StressDivergence,
    /// The rheology's stress divergence by deferred correction on the Laplacian solve.
    StressDivergenceDeferred,
}

/// `--viscosity-preconditioner`.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum ViscosityPreconditionerArg {
    /// The 3x3 diagonal block of each particle (the solver's default).
    BlockJacobi,
    /// Block Jacobi plus an aggregate coarse-grid correction (`[solver] viscosity_preconditioner`).
    TwoLevel,
}

impl ViscosityPreconditionerArg {
    pub fn kind(self) -> ViscosityPreconditionerKind {
        match self {
            ViscosityPreconditionerArg::BlockJacobi => ViscosityPreconditionerKind::BlockJacobi,
            ViscosityPreconditionerArg::TwoLevel => ViscosityPreconditionerKind::TwoLevel,
        }
    }
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum MaterialArg {
    Vgm,
    Bingham,
}

/// Options of the concrete tests (`calib sim vfunnel`, `calib sim lbox`, `calib converge`).
#[derive(Args, Clone, Debug, Default)]
pub struct ConcreteArgs {
    /// Mix name in the mixes file (series1, series2, ...).
    #[arg(long)]
    pub mix: Option<String>,
    /// Mixes file (default: the shipped data/mixes.toml).
    #[arg(long)]
    pub mixes: Option<PathBuf>,
    /// Boundary restraint (the paper's b = on, nb = off; both = b and nb).
    #[arg(long, value_enum)]
    pub restraint: Option<OnOff>,
    /// Geometry file (default: studies/geometry/vfunnel_jsce.toml or lbox.toml).
    #[arg(long)]
    pub geometry: Option<PathBuf>,
    /// V-funnel preset: jsce (default) or efnarc.
    #[arg(long)]
    pub preset: Option<String>,
    /// L-box: bar columns across the width (equal gaps).
    #[arg(long)]
    pub columns: Option<u32>,
    /// L-box: bar rows along the flow.
    #[arg(long)]
    pub rows: Option<u32>,
    /// L-box: clear gap between bars, m (columns follow unless given).
    #[arg(long)]
    pub gap: Option<f64>,
    /// L-box: run with and without restraint and write Delta N(t) = N_nb - N_b.
    #[arg(long)]
    pub delta_n: bool,
    /// Constitutive law: vgm (default) or the bingham baseline.
    #[arg(long, value_enum)]
    pub material: Option<MaterialArg>,
    /// No-slip walls instead of the mix's wall slip law.
    #[arg(long)]
    pub no_wall_slip: bool,
    /// Simulated time after the gate opens, s (default: the geometry file's).
    #[arg(long)]
    pub end_time: Option<f64>,
    /// Discrete viscous operator (default: the solver's, laplacian).
    #[arg(long, value_enum)]
    pub viscosity_operator: Option<ViscosityOperatorArg>,
    /// Preconditioner of the viscosity solve (default: the solver's, block-jacobi).
    #[arg(long, value_enum)]
    pub viscosity_preconditioner: Option<ViscosityPreconditionerArg>,
}

impl ConcreteArgs {
    /// Whether any option was given.
    pub fn given(&self) -> bool {
        self.request() != CaseRequest::default()
    }
}

/// Whether `scene` names a concrete test rather than a scene file.
pub fn is_concrete(scene: &Path) -> bool {
    matches!(scene.to_str(), Some("vfunnel") | Some("lbox"))
}

fn bad(m: impl Into<String>) -> anyhow::Error {
    Failure::BadInput(m.into()).into()
}

impl ConcreteArgs {
    /// The library's request of these options (`--restraint both` as on).
    pub fn request(&self) -> CaseRequest {
        CaseRequest {
            mix: self.mix.clone(),
            mixes: self.mixes.clone(),
            restraint: self.restraint.map(|r| r != OnOff::Off),
            geometry: self.geometry.clone(),
            preset: self.preset.clone(),
            columns: self.columns,
            rows: self.rows,
            gap_m: self.gap,
            delta_n: self.delta_n,
            material: self.material.map(|m| match m {
                MaterialArg::Vgm => Material::Vgm,
                MaterialArg::Bingham => Material::Bingham,
            }),
            no_wall_slip: self.no_wall_slip,
            end_time_s: self.end_time,
            viscosity_operator: self.viscosity_operator.map(|o| match o {
                ViscosityOperatorArg::Laplacian => ViscosityOperatorKind::Laplacian,
                ViscosityOperatorArg::StressDivergence => ViscosityOperatorKind::StressDivergence,
                ViscosityOperatorArg::StressDivergenceDeferred => {
                    ViscosityOperatorKind::StressDivergenceDeferred
                }
            }),
            viscosity_preconditioner: self.viscosity_preconditioner.map(|p| p.kind()),
        }
    }
}

/// The case the arguments describe (restraint as given; `--delta-n` flips it later).
pub fn case_from_args(
    test: &str,
    c: &ConcreteArgs,
    dx: Option<f64>,
) -> anyhow::Result<ConcreteCase> {
    c.request().case(test, dx).map_err(|e| bad(e.0))
}

/// `calib sim vfunnel|lbox`: the case of the options, run into `out` (default
/// results/sim-TEST-MIX[-b|-nb]); with both restraint settings also `delta_n.csv`.
pub fn run(
    test: &str,
    c: &ConcreteArgs,
    dx: Option<f64>,
    out: Option<PathBuf>,
    vtk: bool,
    quiet: bool,
) -> anyhow::Result<ExitCode> {
    let case = case_from_args(test, c, dx)?;
    let both = c.delta_n || c.restraint == Some(OnOff::Both);
    if both && test == "vfunnel" {
        return Err(bad(
            "--restraint both: `calib sim vfunnel` runs one restraint setting (on or off); \
             `calib converge vfunnel` takes both",
        ));
    }
    let out = out.unwrap_or_else(|| {
        PathBuf::from("results").join(format!(
            "sim-{test}-{}{}",
            case.mix.name,
            if both {
                String::new()
            } else {
                format!("-{}", if case.restraint { "b" } else { "nb" })
            }
        ))
    });
    if both {
        let b = run_one(&case.with_restraint(true), &out.join("b"), vtk, quiet)?;
        let nb = run_one(&case.with_restraint(false), &out.join("nb"), vtk, quiet)?;
        let line = files::write_delta_n(&DeltaN::of(&b, &nb), &out.join("delta_n.csv"))?;
        eprintln!("{line}");
    } else {
        run_one(&case, &out, vtk, quiet)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs one case into `out`: the generic outputs plus the test's own tables and case.json.
fn run_one(case: &ConcreteCase, out: &Path, vtk: bool, quiet: bool) -> anyhow::Result<Outcome> {
    let scene = case.scene()?;
    let curves = run_scene(&scene, out, vtk, quiet)?;
    let o = case.outcome(&curves);
    files::write_outcome(case, &o, out)?;
    if o.test == "vfunnel" {
        eprintln!("{}", files::vfunnel_summary(&o));
    }
    Ok(o)
}

/// Rejects concrete-test options given with a scene file.
pub fn reject_for_scene(c: &ConcreteArgs) -> anyhow::Result<()> {
    if c.given() {
        return Err(bad(
            "--mix, --restraint, --columns, ... apply to `calib sim vfunnel` and `calib sim lbox`, \
             not to a scene file",
        ));
    }
    Ok(())
}
