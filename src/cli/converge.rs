//! `calib converge vfunnel|lbox|STUDY.toml [--ladder 0.02,0.015,0.01] [--times T,...]
//! [--restraint on|off|both] [the options of calib sim vfunnel|lbox] [--out DIR] [--cache DIR]`:
//! one case at a ladder of particle spacings, its quantities of interest, their observed order
//! and Richardson estimate (see [`crate::converge`]).

use super::concrete_sim::{case_from_args, ConcreteArgs, OnOff};
use super::Failure;
use crate::converge::{self, ConvergeError, ConvergeJob, Event};
use crate::study::{RestraintMode, Study};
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

fn bad(m: impl Into<String>) -> anyhow::Error {
    Failure::BadInput(m.into()).into()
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
    let test = a.test.to_str().unwrap_or_default();
    let mut job = if super::concrete_sim::is_concrete(&a.test) {
        if a.case.is_some() {
            return Err(bad("--case applies to a study file"));
        }
        let mut c = a.concrete.clone();
        let mode = match (c.restraint, c.delta_n) {
            (Some(OnOff::Both), _) | (None, true) => RestraintMode::Both,
            (Some(OnOff::Off), _) => RestraintMode::Off,
            // the paper's b unless told otherwise
            (Some(OnOff::On), _) | (None, false) => RestraintMode::On,
        };
        if c.restraint.is_none() && !c.delta_n {
            c.restraint = Some(OnOff::On);
        }
        let case = case_from_args(test, &c, Some(ladder[0]))?;
        ConvergeJob::of_case(test, case, mode, a.cache.clone())
    } else {
        if a.concrete.given() {
            return Err(bad(format!(
                "{}: --mix, --restraint, --columns, ... apply to `calib converge vfunnel` \
                 and `calib converge lbox`; a study file sets them in [base]",
                a.test.display()
            )));
        }
        let study = Study::load(&a.test)?;
        ConvergeJob::of_study(&study, &a.test, a.case, a.cache.clone())
            .map_err(|e| bad(e.to_string()))?
    };
    job.ladder_m = ladder;
    if times.is_some() {
        job.times_s = times;
    }
    job.validate().map_err(|e| match e {
        ConvergeError::BadJob(m) => bad(m),
        e => bad(format!("{}: {e}", a.test.display())),
    })?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(format!("converge-{}", job.name)));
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
            span_s,
        } => {
            pb.set_length((span_s * 1000.0).max(1.0) as u64);
            pb.set_position(0);
            pb.set_message(format!(
                "run {}/{total}: dx = {dx_m} m, restraint {}",
                index + 1,
                if restraint { "on" } else { "off" }
            ));
        }
        Event::Step { time_s } => pb.set_position((time_s * 1000.0) as u64),
        Event::Done { index, record } => {
            if !quiet {
                pb.suspend(|| eprintln!("{}", record.line(index)));
            }
        }
    };
    let report = converge::run(&job, &mut on_event).map_err(|e| match e {
        ConvergeError::BadJob(m) => bad(m),
        // a case refused before it runs (its scene, its size) is bad input; a divergence is not
        ConvergeError::Case(c) if !c.is_diverged() => bad(c.to_string()),
        e => anyhow::Error::new(e),
    })?;
    pb.finish_and_clear();
    converge::output::write(&out, &report).with_context(|| format!("writing {}", out.display()))?;
    if !a.quiet {
        eprint!("{}", converge::output::text_table(&report));
        eprintln!(
            "{} simulations run, {} from the cache, {:.1} s wall -> {}",
            report.provenance.simulations_run,
            report.provenance.simulations_cached,
            report.provenance.wall_s,
            out.display()
        );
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
