//! `calib sim vfunnel|lbox --mix NAME --restraint on|off ...`: the paper's two tests;
//! `calib sim slump --mix NAME`: the slump flow of its Table 1.

use super::pick;
use super::runner::run_scene;
use crate::concrete::request::{CaseRequest, SimJob};
use crate::concrete::{ensemble, files, ConcreteCase, DeltaN, Material, Outcome, RestraintMode};
use crate::scene::schema::{ViscosityOperatorKind, ViscosityPreconditionerKind, WallPressureKind};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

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
    #[arg(long, value_parser = pick::<RestraintMode>())]
    pub restraint: Option<RestraintMode>,
    /// Geometry file (default: studies/geometry/vfunnel_jsce.toml, lbox.toml or slump.toml).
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
    #[arg(long, value_parser = pick::<Material>())]
    pub material: Option<Material>,
    /// No-slip walls instead of the mix's wall slip law.
    #[arg(long)]
    pub no_wall_slip: bool,
    /// Simulated time after the gate opens, s (default: the geometry file's).
    #[arg(long)]
    pub end_time: Option<f64>,
    /// Discrete viscous operator (default: the solver's, stress-divergence-deferred).
    #[arg(long, value_parser = pick::<ViscosityOperatorKind>())]
    pub viscosity_operator: Option<ViscosityOperatorKind>,
    /// Preconditioner of the viscosity solve (default: the solver's, block-jacobi).
    #[arg(long, value_parser = pick::<ViscosityPreconditionerKind>())]
    pub viscosity_preconditioner: Option<ViscosityPreconditionerKind>,
    /// The time step's cap, s (default: the solver's, 0.005). The V-funnel's outflow is not
    /// converged in it at the default (README, "Convergence under refinement").
    #[arg(long)]
    pub max_dt: Option<f64>,
    /// DFSPH's density solve with tension: interior particles may pull (calib's rule before
    /// stop 20). The default lets only compressed particles in, as SPlisHSPlasH does; with
    /// tension the V-funnel is not converged in the time step (README, "Convergence under
    /// refinement").
    #[arg(long)]
    pub density_tension: bool,
    /// DFSPH's density solve without its kappa >= 0 clamp: the active set of stops 20-24,
    /// which starts from the compressed particles only and only grows (`[solver]
    /// density_clamp = false`).
    #[arg(long)]
    pub no_density_clamp: bool,
    /// The pressure of the walls' dummy particles (default: the solver's, mirror):
    /// hydrostatic or relative extrapolate it into the wall (`[solver] wall_pressure`).
    #[arg(long, value_parser = pick::<WallPressureKind>())]
    pub wall_pressure: Option<WallPressureKind>,
    /// The rheology reads a kernel (Shepard) average of the pressure over the particle's
    /// neighbours instead of its own (`[solver] rheology_pressure_smoothing`).
    #[arg(long)]
    pub rheology_pressure_smoothing: bool,
    /// The most the time step may grow from one step to the next, a fraction (default: the
    /// solver's, 0.05; 1e9 for no limit, the rule before stop 24; `[solver] max_dt_growth`).
    #[arg(long)]
    pub max_dt_growth: Option<f64>,
    /// Particles within this distance (m) upstream of an outlet plane do not count for the
    /// CFL limit (default: all count; `[solver] cfl_outlet_margin_m`; in the V-funnel 0.06
    /// leaves out the jet below the door).
    #[arg(long)]
    pub cfl_outlet_margin: Option<f64>,
    /// The largest viscous number dt mu_ref / (rho0 dx^2) a step may have, mu_ref from
    /// --viscous-reference (default: no limit; `[solver] max_viscous_number`): a step cap
    /// that falls as dx^2 along a ladder.
    #[arg(long)]
    pub max_viscous_number: Option<f64>,
    /// The reference viscosity mu_ref of --max-viscous-number, Pa s
    /// (`[solver] viscous_reference_pa_s`).
    #[arg(long)]
    pub viscous_reference: Option<f64>,
    /// Pressure-viscosity coupling passes per step, at most (default 1; `[solver]
    /// coupling_iterations`).
    #[arg(long)]
    pub coupling_iterations: Option<usize>,
    /// The weight of the viscous (Cahouet-Chabard) term in each coupling pass's pressure
    /// update (default 0; `[solver] coupling_viscous_weight`; 1 with --coupling-iterations 6:
    /// the coupled split of stop 30).
    #[arg(long)]
    pub coupling_viscous_weight: Option<f64>,
    /// Each coupling pass solves the total pressure again (`[solver] coupling_total_pressure
    /// = true`; default: an increment, stop 30).
    #[arg(long)]
    pub coupling_total_pressure: bool,
    /// The last one or two steps before each output share what is left (the rule before stop
    /// 24) instead of equal steps over the interval (`[solver] even_output_steps = false`).
    #[arg(long)]
    pub uneven_output_steps: bool,
}

impl ConcreteArgs {
    /// The library's request of these options.
    pub fn request(&self) -> CaseRequest {
        CaseRequest {
            mix: self.mix.clone(),
            mixes: self.mixes.clone(),
            restraint: self.restraint,
            geometry: self.geometry.clone(),
            preset: self.preset.clone(),
            columns: self.columns,
            rows: self.rows,
            gap_m: self.gap,
            delta_n: self.delta_n,
            material: self.material,
            no_wall_slip: self.no_wall_slip,
            end_time_s: self.end_time,
            viscosity_operator: self.viscosity_operator,
            viscosity_preconditioner: self.viscosity_preconditioner,
            max_dt_s: self.max_dt,
            density_tension: self.density_tension,
            no_density_clamp: self.no_density_clamp,
            wall_pressure: self.wall_pressure,
            rheology_pressure_smoothing: self.rheology_pressure_smoothing,
            max_dt_growth: self.max_dt_growth,
            cfl_outlet_margin: self.cfl_outlet_margin,
            max_viscous_number: self.max_viscous_number,
            viscous_reference: self.viscous_reference,
            coupling_iterations: self.coupling_iterations,
            coupling_viscous_weight: self.coupling_viscous_weight,
            coupling_total_pressure: self.coupling_total_pressure,
            uneven_output_steps: self.uneven_output_steps,
        }
    }
}

/// `calib sim vfunnel|lbox`: the job's case run into its folder; with both restraint settings
/// into b/ and nb/, and `delta_n.csv`; as an ensemble (`--replicas R`, R > 1) each replica
/// into `replica-K/` and the bands.
pub fn run(job: &SimJob, vtk: bool, quiet: bool) -> anyhow::Result<ExitCode> {
    if job.replicas > 1 {
        return run_ensemble(job, vtk, quiet);
    }
    if job.both {
        let b = run_one(
            &job.case.with_restraint(true),
            &job.out.join("b"),
            vtk,
            quiet,
        )?;
        let nb = run_one(
            &job.case.with_restraint(false),
            &job.out.join("nb"),
            vtk,
            quiet,
        )?;
        let line = files::write_delta_n(&DeltaN::of(&b, &nb), &job.out.join("delta_n.csv"))?;
        eprintln!("{line}");
    } else {
        run_one(&job.case, &job.out, vtk, quiet)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// `--replicas R`: replica K of the case (both runs with `both`) into `out/replica-K/`, then
/// the bands: `delta_n.csv` (both), `outflow_ensemble.csv` (V-funnel) or `n_pass_ensemble.csv`.
fn run_ensemble(job: &SimJob, vtk: bool, quiet: bool) -> anyhow::Result<ExitCode> {
    let mut pairs = vec![];
    let mut runs = vec![];
    for k in 0..job.replicas {
        let (rc, dir) = (job.case.replica(k), job.out.join(format!("replica-{k}")));
        if job.both {
            let b = run_one(&rc.with_restraint(true), &dir.join("b"), vtk, quiet)?;
            let nb = run_one(&rc.with_restraint(false), &dir.join("nb"), vtk, quiet)?;
            pairs.push(DeltaN::of(&b, &nb));
        } else {
            runs.push(run_one(&rc, &dir, vtk, quiet)?);
        }
    }
    let out = &job.out;
    let line = if job.both {
        ensemble::write_delta_n_bands(&pairs, &out.join("delta_n.csv"))?
    } else if job.case.test.kind() == "vfunnel" {
        ensemble::write_outflow_bands(&runs, &out.join("outflow_ensemble.csv"))?
    } else {
        ensemble::write_n_pass_bands(&runs, &out.join("n_pass_ensemble.csv"))?
    };
    eprintln!("{line}");
    Ok(ExitCode::SUCCESS)
}

/// Runs one case into `out`: the generic outputs plus the test's own tables and case.json.
fn run_one(case: &ConcreteCase, out: &Path, vtk: bool, quiet: bool) -> anyhow::Result<Outcome> {
    let curves = run_scene(&case.scene()?, out, vtk, quiet)?;
    let (o, line) = files::write_outcome(case, &curves, out)?;
    if let Some(line) = line {
        eprintln!("{line}");
    }
    Ok(o)
}
