//! `calib sim SCENE.toml [--dx D] [--out DIR] [--vtk]`

use crate::case::{self, Hooks};
use crate::output::{self, vtk};
use crate::scene;
use anyhow::Context;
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
        return super::concrete_sim::run(a);
    }
    let job = SimJob::from_args(a)?;
    run_scene(&job.spec, &job.out, job.vtk, job.quiet)?;
    Ok(ExitCode::SUCCESS)
}

/// Runs one scene and writes timeseries.csv, steps.csv, scene.resolved.toml, manifest.json
/// (and VTK frames) into `out`, each atomically and only after the run.
pub fn run_scene(
    spec: &scene::SceneSpec,
    out: &std::path::Path,
    vtk_frames: bool,
    quiet: bool,
) -> anyhow::Result<case::Curves> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let span_ms = ((spec.end_time_s - spec.start_time_s) * 1000.0).max(1.0) as u64;
    let pb = super::progress(super::Bar::SimulatedMs, span_ms, quiet);
    let t_start = spec.start_time_s;
    let mut frame = 0usize;
    let mut frame_err: Option<std::io::Error> = None;
    let frames_dir = out.join("frames");
    let mut steps = csv::Writer::from_writer(Vec::new());
    steps.write_record([
        "time [s]",
        "dt [s]",
        "cfl [-]",
        "pressure iterations [-]",
        "divergence iterations [-]",
        "viscosity iterations [-]",
        "density error [-]",
        "fluid particles [-]",
    ])?;
    let mut on_step = |w: &crate::sph::World, r: &crate::sph::StepReport| {
        let _ = steps.write_record([
            r.time.to_string(),
            r.dt.to_string(),
            r.cfl.to_string(),
            r.pressure_iterations.to_string(),
            r.divergence_iterations.to_string(),
            r.viscosity_iterations.to_string(),
            r.density_error.to_string(),
            r.fluid_particles.to_string(),
        ]);
        pb.set_position(((w.time() - t_start) * 1000.0) as u64);
        pb.set_message(format!(
            "{} particles  dt {:.2e} s  cfl {:.2}",
            r.fluid_particles, r.dt, r.cfl
        ));
    };
    let mut on_sample = |w: &crate::sph::World, _s: &crate::sph::Sample| {
        if vtk_frames && frame_err.is_none() {
            if let Err(e) = vtk::write_frame(w, &frames_dir.join(format!("fluid_{frame:05}.vtk"))) {
                frame_err = Some(e);
            }
            frame += 1;
        }
    };
    let result = case::simulate(
        spec,
        Hooks {
            on_step: Some(&mut on_step),
            on_sample: Some(&mut on_sample),
        },
    );
    pb.finish_and_clear();
    if let Some(e) = frame_err {
        return Err(e).context("writing VTK frames");
    }
    let curves = result?;
    // Outputs are written only once the run has finished, each atomically.
    output::write_atomic(&out.join("scene.resolved.toml"), spec.to_toml().as_bytes())?;
    output::write_atomic(&out.join("timeseries.csv"), &curves.table.to_csv())?;
    output::write_atomic(&out.join("steps.csv"), &steps.into_inner()?)?;
    let (version, commit) = output::version();
    let manifest = serde_json::json!({
        "calib_version": version,
        "git_commit": commit,
        "scene": spec.origin,
        "name": spec.name,
        "dx_m": spec.dx_m,
        "threads": rayon::current_num_threads(),
        "fluid_particles": curves.fluid_particles,
        "boundary_particles": curves.boundary_particles,
        "particle_mass_kg": curves.particle_mass_kg,
        "fill_mass_kg": curves.fill_mass_kg(),
        "fill_volume_m3": curves.fill_volume_m3,
        "wall_penetration_max_m": curves.max_wall_penetration_m(),
        "wall_corrections": curves.samples.last().map_or(0, |s| s.wall_corrections),
        "wall_correction_max_m": curves.samples.last().map_or(0.0, |s| s.wall_correction_max_m),
        "stop": format!("{:?}", curves.stop),
        "steps": curves.counters.steps,
        "wall_s": curves.wall_s,
        "vtk_frames": if vtk_frames { frame } else { 0 },
        "outputs": ["timeseries.csv", "steps.csv", "scene.resolved.toml"],
    });
    output::write_atomic(
        &out.join("manifest.json"),
        serde_json::to_string_pretty(&manifest)?.as_bytes(),
    )?;
    eprintln!(
        "{}: {} particles, {} steps, stopped by {:?} at t = {:.3} s, {:.1} s wall -> {}",
        spec.name,
        curves.fluid_particles,
        curves.counters.steps,
        curves.stop,
        curves.samples.last().map(|s| s.time).unwrap_or(0.0),
        curves.wall_s,
        out.display()
    );
    Ok(curves)
}
