//! `calib sim vfunnel|lbox --mix NAME --restraint on|off ...`: the paper's two tests.

use super::runner::run_scene;
use super::Failure;
use crate::concrete::{
    ConcreteCase, DeltaN, LBoxSpec, Material, MixBook, Outcome, TestSpec, VFunnelSpec,
};
use crate::output;
use crate::scene::schema::ViscosityOperatorKind;
use anyhow::Context;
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
}

impl ConcreteArgs {
    /// Whether any option was given.
    pub fn given(&self) -> bool {
        self.mix.is_some()
            || self.mixes.is_some()
            || self.restraint.is_some()
            || self.geometry.is_some()
            || self.preset.is_some()
            || self.columns.is_some()
            || self.rows.is_some()
            || self.gap.is_some()
            || self.delta_n
            || self.material.is_some()
            || self.no_wall_slip
            || self.end_time.is_some()
            || self.viscosity_operator.is_some()
    }
}

/// Whether `scene` names a concrete test rather than a scene file.
pub fn is_concrete(scene: &Path) -> bool {
    matches!(scene.to_str(), Some("vfunnel") | Some("lbox"))
}

fn bad(m: impl Into<String>) -> anyhow::Error {
    Failure::BadInput(m.into()).into()
}

/// The case the arguments describe (restraint as given; `--delta-n` flips it later).
pub fn case_from_args(
    test: &str,
    c: &ConcreteArgs,
    dx: Option<f64>,
) -> anyhow::Result<ConcreteCase> {
    let book = match &c.mixes {
        Some(p) => MixBook::load(p).map_err(|e| bad(e.to_string()))?,
        None => MixBook::shipped(),
    };
    let mix_name = c.mix.as_deref().unwrap_or("series2");
    let mix = book.get(mix_name).map_err(|e| bad(e.to_string()))?;
    let mut spec = match &c.geometry {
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
            let preset = match (test, c.preset.as_deref()) {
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
            c.geometry
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
            spec.kind()
        )));
    }
    match &mut spec {
        TestSpec::Vfunnel(VFunnelSpec { end_time_s, .. }) => {
            if c.columns.is_some() || c.rows.is_some() || c.gap.is_some() || c.delta_n {
                return Err(bad(
                    "--columns, --rows, --gap and --delta-n apply to lbox only",
                ));
            }
            if let Some(t) = c.end_time {
                *end_time_s = t;
            }
        }
        TestSpec::Lbox(LBoxSpec {
            end_time_s, bars, ..
        }) => {
            if let Some(t) = c.end_time {
                *end_time_s = t;
            }
            if let Some(n) = c.columns {
                bars.columns = Some(n);
                if c.gap.is_none() {
                    bars.gap_m = None;
                }
            }
            if let Some(g) = c.gap {
                bars.gap_m = Some(g);
                if c.columns.is_none() {
                    bars.columns = None;
                }
            }
            if let Some(r) = c.rows {
                bars.rows = r;
            }
        }
    }
    let restraint = match c.restraint {
        Some(OnOff::On) | Some(OnOff::Both) => true,
        Some(OnOff::Off) => false,
        None if c.delta_n => true,
        None => return Err(bad("--restraint on|off is required (the paper's b and nb)")),
    };
    let mut case = ConcreteCase::new(spec, mix, restraint, dx.unwrap_or(0.01));
    case.material = match c.material {
        Some(MaterialArg::Bingham) => Material::Bingham,
        _ => Material::Vgm,
    };
    case.wall_slip = !c.no_wall_slip;
    case.viscosity_operator = c.viscosity_operator.map(|o| match o {
        ViscosityOperatorArg::Laplacian => ViscosityOperatorKind::Laplacian,
        ViscosityOperatorArg::StressDivergence => ViscosityOperatorKind::StressDivergence,
        ViscosityOperatorArg::StressDivergenceDeferred => {
            ViscosityOperatorKind::StressDivergenceDeferred
        }
    });
    case.scene().map_err(|e| bad(format!("{test}: {e}")))?;
    Ok(case)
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
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record([
            "time [s]",
            "n_pass_nb [particles]",
            "n_pass_b [particles]",
            "delta_n [particles]",
        ])?;
        let d = DeltaN::of(&b, &nb);
        let values = d.values();
        let mut max = (0.0, 0.0);
        for (k, &dk) in values.iter().enumerate() {
            if dk > max.0 {
                max = (dk, d.time_s[k]);
            }
            w.write_record([
                d.time_s[k].to_string(),
                d.n_pass_nb[k].to_string(),
                d.n_pass_b[k].to_string(),
                dk.to_string(),
            ])?;
        }
        output::write_atomic(&out.join("delta_n.csv"), &w.into_inner()?)?;
        eprintln!(
            "delta N: max {} at t = {:.1} s, final {} -> {}",
            max.0,
            max.1,
            values.last().copied().unwrap_or(f64::NAN),
            out.join("delta_n.csv").display()
        );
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
    let mut w = csv::Writer::from_writer(Vec::new());
    match o.test.as_str() {
        "vfunnel" => {
            w.write_record(["time [s]", "outflow mass [kg]", "outflow fraction [-]"])?;
            for (t, m) in o.time_s.iter().zip(&o.outflow_mass_kg) {
                w.write_record([
                    t.to_string(),
                    m.to_string(),
                    (m / o.fill_mass_kg).to_string(),
                ])?;
            }
            output::write_atomic(&out.join("outflow.csv"), &w.into_inner()?)?;
            // the paper's 0.5 s weighing
            let mut w = csv::Writer::from_writer(Vec::new());
            w.write_record(["time [s]", "outflow mass [kg]"])?;
            let end = o.time_s.last().copied().unwrap_or(0.0);
            let mut k = 0;
            loop {
                // up to the first weighing at or after the end (a finished funnel stays empty)
                let t = 0.5 * k as f64;
                w.write_record([t.to_string(), o.at(&o.outflow_mass_kg, t).to_string()])?;
                if t >= end - 1e-9 {
                    break;
                }
                k += 1;
            }
            output::write_atomic(&out.join("outflow_0.5s.csv"), &w.into_inner()?)?;
            match o.outflow_time_s {
                Some(t) => eprintln!("V-funnel outflow time {t:.2} s ({:.2} kg)", o.fill_mass_kg),
                None => eprintln!(
                    "V-funnel did not empty: {:.2} of {:.2} kg out at t = {:.2} s ({})",
                    o.outflow_mass_kg.last().copied().unwrap_or(0.0),
                    o.fill_mass_kg,
                    end,
                    o.stop
                ),
            }
        }
        _ => {
            w.write_record([
                "time [s]",
                "n_pass [particles]",
                "front [m]",
                "stopped behind bars [particles]",
            ])?;
            for k in 0..o.time_s.len() {
                w.write_record([
                    o.time_s[k].to_string(),
                    o.n_pass[k].to_string(),
                    o.front_m[k].to_string(),
                    o.stopped[k].to_string(),
                ])?;
            }
            output::write_atomic(&out.join("lbox.csv"), &w.into_inner()?)?;
        }
    }
    let summary = serde_json::json!({ "case": case, "case_key": case.key(), "outcome": o });
    output::write_atomic(
        &out.join("case.json"),
        serde_json::to_string_pretty(&summary)
            .context("case.json")?
            .as_bytes(),
    )?;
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
