//! Runs one scene with a progress bar and writes its files ([`crate::output::run`]): what
//! `calib sim SCENE.toml` and `calib sim vfunnel|lbox` share.

use crate::case::{self, Hooks};
use crate::output::run::{write_run, Frames, StepLog};
use crate::scene::SceneSpec;
use anyhow::Context;
use std::path::Path;

/// Runs `spec` and writes timeseries.csv, steps.csv, scene.resolved.toml, manifest.json (and
/// with `vtk` the frames) into `out`, each atomically and only after the run.
pub fn run_scene(
    spec: &SceneSpec,
    out: &Path,
    vtk: bool,
    quiet: bool,
) -> anyhow::Result<case::Curves> {
    // impossible work is refused before the output folder exists
    spec.check_size()?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let span_ms = ((spec.end_time_s - spec.start_time_s) * 1000.0).max(1.0) as u64;
    let pb = super::progress(super::Bar::SimulatedMs, span_ms, quiet);
    let t_start = spec.start_time_s;
    let mut steps = StepLog::new();
    let mut frames = Frames::new(out, vtk);
    let mut on_step = |w: &crate::sph::World, r: &crate::sph::StepReport| {
        steps.record(r);
        pb.set_position(((w.time() - t_start) * 1000.0) as u64);
        pb.set_message(format!(
            "{} particles  dt {:.2e} s  cfl {:.2}",
            r.fluid_particles, r.dt, r.cfl
        ));
    };
    let mut on_sample = |w: &crate::sph::World, _s: &crate::sph::Sample| frames.write(w);
    let result = case::simulate(
        spec,
        Hooks {
            on_step: Some(&mut on_step),
            on_sample: Some(&mut on_sample),
        },
    );
    pb.finish_and_clear();
    let frames = frames.finish().context("writing VTK frames")?;
    let curves = result?;
    write_run(
        out,
        &spec.to_toml(),
        &curves.table.to_csv(),
        steps,
        &curves.manifest(spec, frames),
    )?;
    eprintln!("{}", curves.summary(&spec.name, out));
    Ok(curves)
}
