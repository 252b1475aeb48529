//! `calib bench`: fixed scenes, speed figures (medians of several runs).
//!
//! The scenes (issue #2, and `scripts/peer/` runs the same one in SPlisHSPlasH): a closed box
//! 0.60 m long (x), 0.22 m deep (y), 0.40 m high (z); a fluid block 0.21 x 0.21 m in plan and
//! 0.26 m high in one corner; dx = 10 mm; rho = 2300 kg/m^3; g = 9.81; 2.0 s simulated.
//! (1) viscous collapse, mu = 460 Pa s; (2) mu = 4600 Pa s; (3) water-like, mu = 1e-3 Pa s.

use crate::case::{self, Hooks};
use crate::rheology::RheologyConfig;
use crate::scene;
use clap::Args;
use std::process::ExitCode;

/// The benchmark scene file, embedded (also at studies/scenes/dam_break.toml).
pub const DAM_BREAK: &str = include_str!("../../studies/scenes/dam_break.toml");

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Scenes to run: 1 (460 Pa s), 2 (4600 Pa s), 3 (1e-3 Pa s).
    #[arg(long, value_delimiter = ',', default_values_t = vec![1u8, 2, 3])]
    pub scenes: Vec<u8>,
    /// Runs per scene (the median is reported).
    #[arg(long, default_value_t = 3)]
    pub runs: usize,
    /// Override h/dx (default: the scene's, 1.3).
    #[arg(long)]
    pub h_over_dx: Option<f64>,
    /// Override the simulated time, s (default 2.0).
    #[arg(long)]
    pub end_time: Option<f64>,
    /// Override dx, m.
    #[arg(long)]
    pub dx: Option<f64>,
    /// Print one JSON object per scene as well.
    #[arg(long)]
    pub json: bool,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

pub fn run(a: BenchArgs) -> anyhow::Result<ExitCode> {
    let (version, commit) = crate::output::version();
    println!(
        "calib {version} ({commit}) bench: {} threads, {} logical cpus, {}; {} runs per scene, median reported",
        rayon::current_num_threads(),
        std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        cpu_model(),
        a.runs
    );
    println!(
        "{:<28} {:>8} {:>8} {:>6} {:>9} {:>6} {:>6} {:>6} {:>12} {:>9} {:>10}",
        "scene",
        "fluid",
        "bound.",
        "steps",
        "mean dt",
        "p it",
        "d it",
        "v it",
        "part-steps/s",
        "wall s",
        "wall/sim s"
    );
    for &k in &a.scenes {
        let mu = match k {
            1 => 460.0,
            2 => 4600.0,
            3 => 1e-3,
            _ => {
                return Err(super::Failure::BadInput(format!(
                    "--scenes: unknown scene {k}; expected 1, 2 or 3"
                ))
                .into())
            }
        };
        let mut spec = scene::parse_str(DAM_BREAK, "studies/scenes/dam_break.toml (embedded)")?;
        spec.rheology = RheologyConfig::Newtonian { viscosity_pa_s: mu };
        if let Some(h) = a.h_over_dx {
            spec.h_over_dx = h;
        }
        if let Some(t) = a.end_time {
            spec.end_time_s = t;
        }
        if let Some(dx) = a.dx {
            spec = spec.with_dx(dx);
            spec.validate()?;
        }
        spec.output_interval_s = spec.end_time_s - spec.start_time_s;
        let mut walls = Vec::new();
        let mut last = None;
        for _ in 0..a.runs.max(1) {
            let c = case::simulate(&spec, Hooks::default())?;
            walls.push(c.wall_s);
            last = Some(c);
        }
        let c = last.expect("at least one run");
        let sim = spec.end_time_s - spec.start_time_s;
        let wall = median(walls.clone());
        let st = c.counters.steps.max(1) as f64;
        let name = format!("({k}) mu {mu} Pa s, h/dx {}", spec.h_over_dx);
        println!(
            "{:<28} {:>8} {:>8} {:>6} {:>9.2e} {:>6.1} {:>6.1} {:>6.1} {:>12.3e} {:>9.2} {:>10.2}",
            name,
            c.fluid_particles,
            c.boundary_particles,
            c.counters.steps,
            sim / st,
            c.counters.pressure_iterations as f64 / st,
            c.counters.divergence_iterations as f64 / st,
            c.counters.viscosity_iterations as f64 / st,
            c.counters.particle_steps as f64 / wall,
            wall,
            wall / sim
        );
        let stages: Vec<String> = c
            .counters
            .stages()
            .iter()
            .map(|(n, t)| format!("{n} {t:.2}s"))
            .collect();
        println!(
            "    stages (last run): {}; runs: {:?}",
            stages.join(", "),
            walls.iter().map(|w| format!("{w:.2}")).collect::<Vec<_>>()
        );
        if a.json {
            let front = c.samples.last().and_then(|s| s.probes.first().copied());
            println!(
                "{}",
                serde_json::json!({"scene": k, "viscosity_pa_s": mu, "h_over_dx": spec.h_over_dx, "fluid_particles": c.fluid_particles,
                  "boundary_particles": c.boundary_particles, "steps": c.counters.steps, "mean_dt_s": sim / st,
                  "wall_s_median": wall, "wall_s_runs": walls, "wall_s_per_sim_s": wall / sim, "front_x_m": front,
                  "particle_steps_per_s": c.counters.particle_steps as f64 / wall})
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
