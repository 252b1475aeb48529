//! `calib fit DATA.csv [--mix NAME] [--fidelity coarse|paper] [--method nelder-mead|pso]
//! [--bounds a=LO:HI,b=LO:HI] [--out DIR]`: fits the restraint's a and b to a V-funnel curve.
//! With `--generate`, writes DATA.csv from a simulation instead (the shipped recovery data).

use super::{bad, pick};
use crate::calibrate::request::{FitRequest, ResolvedFit};
use crate::calibrate::{self, Fidelity, Method};
use anyhow::Context;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct FitArgs {
    /// The data file: time_s,mass_kg (with `#` comment lines), or a WebPlotDigitizer export.
    pub data: PathBuf,
    /// Mix name in the mixes file (default: `# mix:` in the data file's header).
    #[arg(long)]
    pub mix: Option<String>,
    /// Mixes file (default: the shipped data/mixes.toml).
    #[arg(long)]
    pub mixes: Option<PathBuf>,
    /// Resolution of the simulations (default: the data file's `# dx_m`, else the paper's
    /// 10 mm).
    #[arg(long, value_parser = pick::<Fidelity>())]
    pub fidelity: Option<Fidelity>,
    /// Particle spacing, m (overrides the fidelity's and the data's).
    #[arg(long)]
    pub dx: Option<f64>,
    /// Optimiser.
    #[arg(long, value_parser = pick::<Method>(), default_value = "multilevel")]
    pub method: Method,
    /// Multilevel: the coarse level's spacing, m (at or above the fit's spacing: one level).
    #[arg(long, default_value_t = 0.02)]
    pub coarse_dx: f64,
    /// Multilevel: the start (and, unless the data tell, held) vertex b / (2 a gamma_f) of
    /// Eq. 12's parabola (> 0.5).
    #[arg(long, default_value_t = 1.0)]
    pub vertex: f64,
    /// Multilevel: adopt the vertex the coarse profile prefers (default: report it, hold
    /// --vertex).
    #[arg(long)]
    pub fit_vertex: bool,
    /// Multilevel: the coarse grid's number of d_sigma points (>= 3).
    #[arg(long, default_value_t = 7)]
    pub grid: usize,
    /// Multilevel: the most simulations at the fit's spacing.
    #[arg(long, default_value_t = 5)]
    pub max_fine: usize,
    /// Bounds of a and b, Pa.
    #[arg(long, default_value = "a=0:3000,b=0:3000")]
    pub bounds: String,
    /// Start a=A,b=B, Pa (default: the centre of the bounds).
    #[arg(long)]
    pub start: Option<String>,
    /// Iteration cap of the optimiser.
    #[arg(long, default_value_t = 20)]
    pub max_iters: u64,
    /// Nelder-Mead: stop when the simplex costs' standard deviation is below this, kg.
    #[arg(long, default_value_t = 0.01)]
    pub tolerance: f64,
    /// PSO: swarm size.
    #[arg(long, default_value_t = 8)]
    pub particles: usize,
    /// PSO: random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Simulated time after the opening, s (default: the data's last time + 0.2 s; with
    /// --generate, the geometry preset's).
    #[arg(long)]
    pub end_time: Option<f64>,
    /// Output folder (default: results/fit-NAME, NAME the data file's stem).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Simulation cache folder.
    #[arg(long, default_value = "results/cache")]
    pub cache: PathBuf,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
    /// Write DATA from a simulation (restraint on) instead of fitting it; refuses to overwrite.
    #[arg(long)]
    pub generate: bool,
    /// --generate: a, Pa (default: the mix's Table 2 value).
    #[arg(long)]
    pub a: Option<f64>,
    /// --generate: b, Pa (default: the mix's Table 2 value).
    #[arg(long)]
    pub b: Option<f64>,
    /// --generate: weighing interval, s.
    #[arg(long, default_value_t = 0.5)]
    pub sample: f64,
}

impl FitArgs {
    /// The library's request of these arguments.
    fn request(&self) -> FitRequest {
        FitRequest {
            data: self.data.clone(),
            mix: self.mix.clone(),
            mixes: self.mixes.clone(),
            fidelity: self.fidelity,
            dx_m: self.dx,
            method: self.method,
            coarse_dx_m: self.coarse_dx,
            vertex: self.vertex,
            fit_vertex: self.fit_vertex,
            grid: self.grid,
            max_fine: self.max_fine,
            bounds: self.bounds.clone(),
            start: self.start.clone(),
            max_iters: self.max_iters,
            tolerance_kg: self.tolerance,
            particles: self.particles,
            seed: self.seed,
            end_time_s: self.end_time,
            out: self.out.clone(),
            cache: self.cache.clone(),
            a_pa: self.a,
            b_pa: self.b,
            sample_s: self.sample,
            command: format!(
                "calib {}",
                std::env::args().skip(1).collect::<Vec<_>>().join(" ")
            ),
        }
    }
}

pub fn run(a: FitArgs) -> anyhow::Result<ExitCode> {
    let request = a.request();
    if a.generate {
        let job = request.generate_job().map_err(bad)?;
        let t0 = Instant::now();
        calibrate::data::generate(&job)?;
        if !a.quiet {
            eprintln!(
                "wrote {} ({:.1} s wall)",
                a.data.display(),
                t0.elapsed().as_secs_f64()
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    let ResolvedFit { job, name, out } = request
        .job(&mut |w| eprintln!("warning: {w}"))
        .map_err(bad)?;
    let pb = super::progress(super::Bar::Spinner, 0, a.quiet);
    let lines = !a.quiet && pb.is_hidden();
    let pb2 = pb.clone();
    let t0 = Instant::now();
    if !a.quiet {
        eprintln!("{}", calibrate::output::spacing_line(&name, &job));
    }
    let mut last_line = String::new();
    let (report, curves) = calibrate::fit(&job, move |p| {
        let msg = p.line();
        if lines {
            // line-oriented: a step that changes nothing is not printed again
            if msg != last_line {
                eprintln!("{msg}");
                last_line = msg;
            }
        } else {
            pb2.set_message(msg);
        }
    })
    .map_err(|e| match e.is_bad_input() {
        true => bad(e),
        false => anyhow::Error::new(e),
    })?;
    pb.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    calibrate::output::write(&out, &report, &curves)
        .with_context(|| format!("writing {}", out.display()))?;
    if !a.quiet {
        eprint!("{}", calibrate::output::summary(&name, &report, wall, &out));
    }
    Ok(ExitCode::SUCCESS)
}
