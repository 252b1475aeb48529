//! One runnable case: a resolved scene in, curves out. This is the only door `fit`, `sweep`
//! and `report` use into the solver ("simulate(case) -> curves").

use crate::output::timeseries::Table;
use crate::scene::{SceneError, SceneSpec};
use crate::sph::counters::Counters;
use crate::sph::world::{Sample, StepReport, StopReason, World};
use crate::sph::{Real, SphError};
use std::time::Instant;

#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Sph(#[from] SphError),
}

impl CaseError {
    /// Whether the simulation diverged (a result, which the optimiser penalises and the CLI
    /// exits 3 on), rather than failed to start (bad input).
    pub fn is_diverged(&self) -> bool {
        matches!(self, CaseError::Sph(SphError::Diverged { .. }))
    }
}

/// What a finished run gives back.
#[derive(Clone, Debug)]
pub struct Curves {
    pub samples: Vec<Sample>,
    pub table: Table,
    pub probe_names: Vec<String>,
    pub stop: StopReason,
    pub wall_s: f64,
    pub counters: Counters,
    pub fluid_particles: usize,
    pub boundary_particles: usize,
    pub particle_mass_kg: Real,
    /// The physical volume of the initial fluid (its mass over the rest density), m^3.
    pub fill_volume_m3: Real,
}

impl Curves {
    /// The line a finished run of the scene `name` (its files in `out`) prints.
    pub fn summary(&self, name: &str, out: &std::path::Path) -> String {
        format!(
            "{}: {} particles, {} steps, stopped by {:?} at t = {:.3} s, {:.1} s wall -> {}",
            name,
            self.fluid_particles,
            self.counters.steps,
            self.stop,
            self.samples.last().map(|s| s.time).unwrap_or(0.0),
            self.wall_s,
            out.display()
        )
    }

    /// What `manifest.json` records of this run of `spec` (with `vtk_frames` frames written).
    pub fn manifest(&self, spec: &SceneSpec, vtk_frames: usize) -> crate::output::run::RunManifest {
        crate::output::run::RunManifest {
            scene: spec.origin.clone(),
            name: spec.name.clone(),
            dx_m: spec.dx_m,
            fluid_particles: self.fluid_particles,
            boundary_particles: self.boundary_particles,
            particle_mass_kg: self.particle_mass_kg,
            fill_mass_kg: self.fill_mass_kg(),
            fill_volume_m3: self.fill_volume_m3,
            wall_penetration_max_m: self.max_wall_penetration_m(),
            wall_corrections: self.samples.last().map_or(0, |s| s.wall_corrections),
            wall_correction_max_m: self.samples.last().map_or(0.0, |s| s.wall_correction_max_m),
            stop: format!("{:?}", self.stop),
            steps: self.counters.steps,
            wall_s: self.wall_s,
            vtk_frames,
        }
    }

    pub fn fill_mass_kg(&self) -> Real {
        self.fluid_particles as Real * self.particle_mass_kg
    }
    /// The deepest fluid particle centre behind a wall surface at any sample, m.
    pub fn max_wall_penetration_m(&self) -> Real {
        self.samples
            .iter()
            .map(|s| s.wall_penetration_m)
            .fold(0.0, Real::max)
    }
}

/// Called after every step.
pub type StepHook<'a> = &'a mut dyn FnMut(&World, &StepReport);
/// Called at every output sample.
pub type SampleHook<'a> = &'a mut dyn FnMut(&World, &Sample);

/// Hooks a caller may attach (progress, frames). All optional.
#[derive(Default)]
pub struct Hooks<'a> {
    /// Called after every step.
    pub on_step: Option<StepHook<'a>>,
    /// Called at every output sample (after it was recorded).
    pub on_sample: Option<SampleHook<'a>>,
}

/// Builds the world of `spec` and runs it to its end time or stop condition.
pub fn simulate(spec: &SceneSpec, hooks: Hooks<'_>) -> Result<Curves, CaseError> {
    let setup = spec.build()?;
    let mut world = World::new(setup)?;
    let probe_names: Vec<String> = world.probes().iter().map(|p| p.name.clone()).collect();
    let mut table = Table::new(world.probes());
    let mut samples = Vec::new();
    let t0 = Instant::now();
    let Hooks {
        mut on_step,
        mut on_sample,
    } = hooks;
    let stop = world.run(
        spec.end_time_s,
        spec.output_interval_s,
        &mut |w, s| {
            table.push(s, w.last_step());
            samples.push(s.clone());
            if let Some(f) = on_sample.as_mut() {
                f(w, s);
            }
        },
        &mut |w, r| {
            if let Some(f) = on_step.as_mut() {
                f(w, r);
            }
        },
    )?;
    Ok(Curves {
        samples,
        table,
        probe_names,
        stop,
        wall_s: t0.elapsed().as_secs_f64(),
        counters: world.counters.clone(),
        fluid_particles: world.initial_particles(),
        boundary_particles: world.boundary_positions().len(),
        particle_mass_kg: world.mass(),
        fill_volume_m3: world.initial_particles() as Real * world.mass() / world.rest_density(),
    })
}
