//! The command line. clap types stay in this module; each subcommand turns its arguments and
//! files into one typed job for the library.
//!
//! Exit codes: 0 ok, 2 bad input (files, keys, arguments), 3 simulation diverged, 1 anything else.

pub mod bench;
pub mod concrete_sim;
pub mod converge;
pub mod fit;
pub mod merge;
pub mod report;
mod runner;
pub mod sim;
pub mod sweep;

use crate::choice::Choice;
use clap::{Parser, Subcommand};
use std::ffi::OsString;
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "calib",
    version,
    about = "Calibrate and study fresh-concrete flow with an embedded 3D SPH solver"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// The most fluid particles one simulation may have (default: what fits in the memory
    /// available; a scene asking for more is refused before anything is allocated).
    #[arg(long, global = true, value_name = "N")]
    max_particles: Option<f64>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run one scene file and write its time series (and optionally particle frames).
    Sim(sim::SimArgs),
    /// Run the fixed benchmark scenes and print speed figures.
    Bench(bench::BenchArgs),
    /// Run a study's cases (a fan-out over parameters) and write its tables.
    Sweep(sweep::SweepArgs),
    /// Assemble a study's tables from its case files; name the missing cases.
    Merge(merge::MergeArgs),
    /// Fit the restraint's a and b to a V-funnel mass-time curve, with uncertainty.
    Fit(fit::FitArgs),
    /// Rerun the paper's results and check them: index.html, report.md, report.json.
    Report(report::ReportArgs),
    /// Run one case at a ladder of particle spacings: QoIs, observed order, Richardson.
    Converge(converge::ConvergeArgs),
}

/// Error kinds that decide the exit code.
#[derive(Debug, thiserror::Error)]
pub enum Failure {
    #[error("{0}")]
    BadInput(String),
}

/// Bad input (exit code 2) saying `m`.
pub(crate) fn bad(m: impl std::fmt::Display) -> anyhow::Error {
    Failure::BadInput(m.to_string()).into()
}

/// The clap parser of a library [`Choice`]: its names, each with its line of help.
pub(crate) fn pick<T: Choice>() -> impl clap::builder::TypedValueParser<Value = T> {
    use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
    PossibleValuesParser::new(T::choices().into_iter().map(|(_, name, help)| {
        let v = PossibleValue::new(name);
        if help.is_empty() {
            v
        } else {
            v.help(help)
        }
    }))
    .map(|name| T::named(&name).expect("the parser takes only the names of the choices"))
}

/// Runs the CLI with `args` (program name first).
pub fn run<I, T>(args: I) -> anyhow::Result<ExitCode>
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            e.print().ok();
            return Ok(ExitCode::from(code));
        }
    };
    if let Some(n) = cli.max_particles {
        crate::scene::build::set_max_particles(n).map_err(bad)?;
    }
    match cli.command {
        Command::Sim(a) => sim::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Merge(a) => merge::run(a),
        Command::Fit(a) => fit::run(a),
        Command::Report(a) => report::run(a),
        Command::Converge(a) => converge::run(a),
    }
}

/// The exit code for an error: 2 bad input, 3 diverged, 1 otherwise.
pub fn exit_code(e: &anyhow::Error) -> ExitCode {
    use crate::case::CaseError;
    use crate::sph::SphError;
    for cause in e.chain() {
        if cause.is::<crate::scene::SceneError>()
            || cause.is::<Failure>()
            || cause.is::<crate::study::StudyError>()
            || matches!(
                cause.downcast_ref(),
                Some(
                    crate::sweep::SweepError::NoStudy(_) | crate::sweep::SweepError::BadCase { .. }
                )
            )
            || matches!(cause.downcast_ref(), Some(CaseError::Scene(_)))
        {
            return ExitCode::from(2);
        }
        let sph = match cause.downcast_ref::<CaseError>() {
            Some(CaseError::Sph(s)) => Some(s),
            _ => cause.downcast_ref::<SphError>(),
        };
        if let Some(s) = sph {
            return ExitCode::from(match s {
                SphError::Diverged { .. } => 3,
                SphError::Setup(_) => 2,
            });
        }
    }
    ExitCode::from(1)
}

/// What a progress bar counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Bar {
    /// Milliseconds of simulated time (a run).
    SimulatedMs,
    /// Finished cases of a sweep, with an ETA.
    Cases,
    /// No count: a spinner and a message (a fit).
    Spinner,
}

/// The CLI's progress bar: on a terminal unless `quiet`, hidden otherwise.
pub(crate) fn progress(bar: Bar, len: u64, quiet: bool) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let template = match bar {
        Bar::SimulatedMs => {
            "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} ms simulated  {msg}"
        }
        Bar::Cases => "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} cases  {msg}  ETA {eta}",
        Bar::Spinner => "{spinner} {msg}",
    };
    let pb = match bar {
        Bar::Spinner => indicatif::ProgressBar::new_spinner(),
        _ => indicatif::ProgressBar::new(len),
    };
    if bar != Bar::Spinner {
        pb.set_style(
            indicatif::ProgressStyle::with_template(template)
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
    }
    if bar != Bar::SimulatedMs {
        pb.enable_steady_tick(std::time::Duration::from_millis(200));
    }
    pb
}
