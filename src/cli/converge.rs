//! `calib converge vfunnel|lbox|STUDY.toml [--ladder 0.02,0.015,0.01] [--times T,...]
//! [--replicas R] [--restraint on|off|both] [the options of calib sim vfunnel|lbox] [--out DIR] [--cache DIR]`:
//! one case at a ladder of particle spacings, its quantities of interest, their observed order
//! and Richardson estimate (see [`crate::converge`]).

use super::bad;
use super::concrete_sim::ConcreteArgs;
use crate::concrete::request::test_name;
use crate::converge::{self, ConvergeError, ConvergeJob, Event};
use crate::study::Study;
use anyhow::Context;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct ConvergeArgs {
    /// `vfunnel` or `lbox` (with the options below), or a study file (its case --case K).
    pub test: PathBuf,
    #[command(flatten)]
    pub concrete: ConcreteArgs,
    /// Particle spacings, m, comma-separated (run coarsest first; three or more for an order).
    #[arg(long, default_value = "0.02,0.015,0.01")]
    pub ladder: String,
    /// Times of the QoIs, s after the opening, comma-separated (default: every 0.5 s to the
    /// end of the shortest run; a study file: its delta_n_at_s and front_at_s).
    #[arg(long)]
    pub times: Option<String>,
    /// Study file: the case to run, 0-based in expansion order (needed with several).
    #[arg(long)]
    pub case: Option<usize>,
    /// Replicas of every run (seeded jitters of 1e-3 dx, as ensembles use): each QoI is
    /// their mean, with its spread, and spacings whose means differ by less than the 95 %
    /// half width of a mean count as within noise (default 1: single runs).
    #[arg(long, default_value_t = 1)]
    pub replicas: u32,
    /// Output folder (default results/converge-NAME).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Simulation cache folder (the one `calib fit` uses by default).
    #[arg(long, default_value = "results/cache")]
    pub cache: PathBuf,
    /// No progress and no summary table.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The job the arguments describe, and its output folder (nothing is simulated; bad input is
/// exit code 2).
fn job_from_args(a: &ConvergeArgs) -> anyhow::Result<(ConvergeJob, PathBuf)> {
    let ladder = converge::parse_ladder(&a.ladder).map_err(bad)?;
    let times = a
        .times
        .as_deref()
        .map(converge::parse_times)
        .transpose()
        .map_err(bad)?;
    let request = a.concrete.request();
    let mut job = match test_name(&a.test) {
        Some(test) => {
            if a.case.is_some() {
                return Err(bad("--case applies to a study file"));
            }
            ConvergeJob::of_request(test, &request, ladder[0], a.cache.clone()).map_err(bad)?
        }
        None => {
            request.for_study_file(&a.test).map_err(bad)?;
            let study = Study::load(&a.test)?;
            ConvergeJob::of_study(&study, &a.test, a.case, a.cache.clone()).map_err(bad)?
        }
    };
    job.ladder_m = ladder;
    job.replicas = a.replicas;
    if times.is_some() {
        job.times_s = times;
    }
    job.validate().map_err(|e| match e {
        ConvergeError::BadJob(m) => bad(m),
        e => bad(format!("{}: {e}", a.test.display())),
    })?;
    let out = a.out.clone().unwrap_or_else(|| job.default_out());
    Ok((job, out))
}

pub fn run(a: ConvergeArgs) -> anyhow::Result<ExitCode> {
    let (job, out) = job_from_args(&a)?;
    let pb = super::progress(super::Bar::SimulatedMs, 1, a.quiet);
    let quiet = a.quiet;
    let mut on_event = |e: Event| match e {
        Event::Start {
            index,
            total,
            dx_m,
            restraint,
            replica,
            span_s,
        } => {
            pb.set_length((span_s * 1000.0).max(1.0) as u64);
            pb.set_position(0);
            pb.set_message(format!(
                "run {}/{total}: dx = {dx_m} m, restraint {}{}",
                index + 1,
                if restraint { "on" } else { "off" },
                converge::replica_text(replica)
            ));
        }
        Event::Step { time_s } => pb.set_position((time_s * 1000.0) as u64),
        Event::Done { index, record } => {
            if !quiet {
                pb.suspend(|| eprintln!("{}", record.line(index)));
            }
        }
    };
    let report = converge::run(&job, &mut on_event).map_err(|e| match e.is_bad_input() {
        true => bad(e),
        false => anyhow::Error::new(e),
    })?;
    pb.finish_and_clear();
    converge::output::write(&out, &report).with_context(|| format!("writing {}", out.display()))?;
    if !a.quiet {
        eprint!("{}", converge::output::summary(&report, &out));
    }
    let diverged = report.diverged();
    if !diverged.is_empty() {
        for r in &diverged {
            eprintln!("{}", r.divergence_line());
        }
        return Ok(ExitCode::from(3));
    }
    Ok(ExitCode::SUCCESS)
}
