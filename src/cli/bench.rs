//! `calib bench`: fixed scenes, speed figures (medians of several runs); the scenes and
//! figures are [`crate::bench`]'s.

use crate::bench::{self, Overrides};
use crate::scene::schema::ViscosityPreconditionerKind;
use clap::Args;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Scenes to run: 1 (460 Pa s), 2 (4600 Pa s), 3 (1e-3 Pa s), 4 (V-funnel, series 2,
    /// 10 mm, to empty), 5 (L-box, series 2, 2 columns, 10 mm, 3 s).
    #[arg(long, value_delimiter = ',', default_values_t = vec![1u8, 2, 3])]
    pub scenes: Vec<u8>,
    /// Runs per scene (the median is reported).
    #[arg(long, default_value_t = 3)]
    pub runs: usize,
    /// Override h/dx (default: the scene's, 1.3).
    #[arg(long)]
    pub h_over_dx: Option<f64>,
    /// Override the simulated time, s (default 2.0; scenes 4 and 5: after the gate opens,
    /// default to empty and 3 s).
    #[arg(long)]
    pub end_time: Option<f64>,
    /// Override dx, m.
    #[arg(long)]
    pub dx: Option<f64>,
    /// Preconditioner of the viscosity solve (default: the solver's, block-jacobi).
    #[arg(long, value_parser = super::pick::<ViscosityPreconditionerKind>())]
    pub viscosity_preconditioner: Option<ViscosityPreconditionerKind>,
    /// DFSPH's density solve without its kappa >= 0 clamp (the rule of stops 20-24;
    /// `[solver] density_clamp = false`), to time it against the default.
    #[arg(long)]
    pub no_density_clamp: bool,
    /// Print one JSON object per scene as well.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: BenchArgs) -> anyhow::Result<ExitCode> {
    println!("{}", bench::preamble(a.runs));
    println!("{}", bench::header());
    let overrides = Overrides {
        h_over_dx: a.h_over_dx,
        end_time_s: a.end_time,
        dx_m: a.dx,
        viscosity_preconditioner: a.viscosity_preconditioner,
        density_clamp: a.no_density_clamp.then_some(false),
    };
    for &k in &a.scenes {
        let (mu, spec) = bench::scene_of(k, overrides).ok_or_else(|| {
            super::bad(format!(
                "--scenes: unknown scene {k}; expected one of {:?}",
                bench::SCENES
            ))
        })??;
        let figures = bench::run(k, mu, spec, a.runs)?;
        for line in figures.lines(a.json) {
            println!("{line}");
        }
    }
    Ok(ExitCode::SUCCESS)
}
