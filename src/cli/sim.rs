//! `calib sim SCENE.toml [--dx D] [--out DIR] [--vtk]`

use crate::scene;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct SimArgs {
    /// Scene file (TOML), or a concrete test: `vfunnel` or `lbox` (see the options below).
    pub scene: PathBuf,
    #[command(flatten)]
    pub concrete: super::concrete_sim::ConcreteArgs,
    /// Override the particle spacing dx, m.
    #[arg(long)]
    pub dx: Option<f64>,
    /// Output folder (default results/sim-NAME).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write VTK particle frames at every output time.
    #[arg(long)]
    pub vtk: bool,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The typed job the engine runs.
pub struct SimJob {
    pub spec: scene::SceneSpec,
    pub out: PathBuf,
    pub vtk: bool,
    pub quiet: bool,
}

impl SimJob {
    pub fn from_args(a: SimArgs) -> anyhow::Result<SimJob> {
        super::concrete_sim::reject_for_scene(&a.concrete)?;
        let mut spec = scene::load(&a.scene)?;
        if let Some(dx) = a.dx {
            spec = spec.with_dx(dx);
            spec.validate()?;
        }
        // Build once up front so that bad input fails before anything is written.
        spec.build()?;
        let out = a
            .out
            .unwrap_or_else(|| PathBuf::from("results").join(format!("sim-{}", spec.name)));
        Ok(SimJob {
            spec,
            out,
            vtk: a.vtk,
            quiet: a.quiet,
        })
    }
}

pub fn run(a: SimArgs) -> anyhow::Result<ExitCode> {
    if super::concrete_sim::is_concrete(&a.scene) {
        let test = a.scene.to_str().unwrap_or_default();
        return super::concrete_sim::run(test, &a.concrete, a.dx, a.out, a.vtk, a.quiet);
    }
    let job = SimJob::from_args(a)?;
    super::runner::run_scene(&job.spec, &job.out, job.vtk, job.quiet)?;
    Ok(ExitCode::SUCCESS)
}
