//! The files of one scene run (`calib sim`): `steps.csv` (every step), VTK frames (every
//! output time, optional), and after the run `scene.resolved.toml`, `timeseries.csv` and
//! `manifest.json`, each written atomically and only once the run has finished.

use super::{version, vtk, write_atomic};
use crate::sph::world::{StepReport, World};
use crate::sph::Real;
use std::path::{Path, PathBuf};

/// `steps.csv`, a row per step, kept in memory until the run ends.
pub struct StepLog {
    w: csv::Writer<Vec<u8>>,
}

impl Default for StepLog {
    fn default() -> Self {
        StepLog::new()
    }
}

impl StepLog {
    pub fn new() -> StepLog {
        let mut w = csv::Writer::from_writer(Vec::new());
        let _ = w.write_record([
            "time [s]",
            "dt [s]",
            "cfl [-]",
            "pressure iterations [-]",
            "divergence iterations [-]",
            "viscosity iterations [-]",
            "density error [-]",
            "fluid particles [-]",
        ]);
        StepLog { w }
    }

    /// Adds the row of a finished step.
    pub fn record(&mut self, r: &StepReport) {
        let _ = self.w.write_record([
            r.time.to_string(),
            r.dt.to_string(),
            r.cfl.to_string(),
            r.pressure_iterations.to_string(),
            r.divergence_iterations.to_string(),
            r.viscosity_iterations.to_string(),
            r.density_error.to_string(),
            r.fluid_particles.to_string(),
        ]);
    }

    fn into_bytes(self) -> std::io::Result<Vec<u8>> {
        self.w
            .into_inner()
            .map_err(|e| std::io::Error::other(e.to_string()))
    }
}

/// VTK particle frames `frames/fluid_NNNNN.vtk` under the output folder (or none).
pub struct Frames {
    dir: Option<PathBuf>,
    count: usize,
    error: Option<std::io::Error>,
}

impl Frames {
    /// Frames into `out/frames` when `enabled`.
    pub fn new(out: &Path, enabled: bool) -> Frames {
        Frames {
            dir: enabled.then(|| out.join("frames")),
            count: 0,
            error: None,
        }
    }

    /// Writes the next frame of `world` (after a first error, none: it is reported by
    /// [`Frames::finish`]).
    pub fn write(&mut self, world: &World) {
        let Some(dir) = &self.dir else { return };
        if self.error.is_none() {
            if let Err(e) =
                vtk::write_frame(world, &dir.join(format!("fluid_{:05}.vtk", self.count)))
            {
                self.error = Some(e);
            }
            self.count += 1;
        }
    }

    /// The number of frames written, or the first error.
    pub fn finish(self) -> std::io::Result<usize> {
        match self.error {
            Some(e) => Err(e),
            None => Ok(self.count),
        }
    }
}

/// What `manifest.json` records of a finished run besides calib's version and the threads.
#[derive(Clone, Debug)]
pub struct RunManifest {
    /// The scene's file (or origin) and name, its spacing dx, m.
    pub scene: String,
    pub name: String,
    pub dx_m: Real,
    pub fluid_particles: usize,
    pub boundary_particles: usize,
    pub particle_mass_kg: Real,
    pub fill_mass_kg: Real,
    pub fill_volume_m3: Real,
    pub wall_penetration_max_m: Real,
    pub wall_corrections: u64,
    pub wall_correction_max_m: Real,
    /// Why the run stopped (`Debug` of the solver's reason).
    pub stop: String,
    pub steps: u64,
    pub wall_s: f64,
    pub vtk_frames: usize,
}

/// Writes the files of a finished run into `out`: the resolved scene, the time series, the
/// step log and the manifest.
pub fn write_run(
    out: &Path,
    scene_toml: &str,
    timeseries_csv: &[u8],
    steps: StepLog,
    m: &RunManifest,
) -> std::io::Result<()> {
    write_atomic(&out.join("scene.resolved.toml"), scene_toml.as_bytes())?;
    write_atomic(&out.join("timeseries.csv"), timeseries_csv)?;
    write_atomic(&out.join("steps.csv"), &steps.into_bytes()?)?;
    let (calib_version, commit) = version();
    let manifest = serde_json::json!({
        "calib_version": calib_version,
        "git_commit": commit,
        "scene": m.scene,
        "name": m.name,
        "dx_m": m.dx_m,
        "threads": rayon::current_num_threads(),
        "fluid_particles": m.fluid_particles,
        "boundary_particles": m.boundary_particles,
        "particle_mass_kg": m.particle_mass_kg,
        "fill_mass_kg": m.fill_mass_kg,
        "fill_volume_m3": m.fill_volume_m3,
        "wall_penetration_max_m": m.wall_penetration_max_m,
        "wall_corrections": m.wall_corrections,
        "wall_correction_max_m": m.wall_correction_max_m,
        "stop": m.stop,
        "steps": m.steps,
        "wall_s": m.wall_s,
        "vtk_frames": m.vtk_frames,
        "outputs": ["timeseries.csv", "steps.csv", "scene.resolved.toml"],
    });
    write_atomic(
        &out.join("manifest.json"),
        serde_json::to_string_pretty(&manifest)
            .map_err(std::io::Error::other)?
            .as_bytes(),
    )
}
