//! `calib sweep STUDY.toml [--shard I/N] [--threads N] [--out DIR]`: runs a study's cases.

use super::Failure;
use crate::study::Study;
use crate::sweep::batch::{self, BatchJob, BatchKind, BatchOptions};
use crate::sweep::{self, Event, Parallelism, SweepJob};
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum ParallelArg {
    /// Runs fan out, one thread each (default).
    Cases,
    /// Runs fan out; idle threads help the running ones' particle loops.
    Nested,
    /// One run at a time, its particle loops parallel.
    Particles,
}

#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Study file (TOML), e.g. studies/bar_gap.toml.
    pub study: PathBuf,
    /// Results folder (default results/STUDY).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run only shard I of N (1-based); no tables: `calib merge` assembles them.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Threads (default: RAYON_NUM_THREADS or every core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// How the runs share the threads.
    #[arg(long, value_enum, default_value = "cases")]
    pub parallel: ParallelArg,
    /// No progress bar and no per-case lines.
    #[arg(long, short)]
    pub quiet: bool,
    /// Write batch scripts instead of running: `slurm` (an sbatch job array of shards and a
    /// dependent merge job) or `parallel` (a GNU parallel command line across hosts).
    #[arg(long, value_enum)]
    pub emit: Option<EmitArg>,
    /// Shards (array tasks) for --emit (default 4).
    #[arg(long, default_value_t = 4)]
    pub array_size: u32,
    /// Slurm partition for --emit slurm.
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm time limit per task for --emit slurm, e.g. 02:00:00.
    #[arg(long)]
    pub time: Option<String>,
    /// CPUs per array task for --emit slurm (default 1; each task runs its shard's cases on
    /// them).
    #[arg(long, default_value_t = 1)]
    pub cpus_per_task: u32,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum EmitArg {
    Slurm,
    Parallel,
}

impl SweepJob {
    pub fn from_args(a: SweepArgs) -> anyhow::Result<SweepJob> {
        let shard = a
            .shard
            .as_deref()
            .map(sweep::parse_shard)
            .transpose()
            .map_err(Failure::BadInput)?;
        if a.threads == Some(0) {
            return Err(Failure::BadInput("--threads 0: expected at least 1".into()).into());
        }
        let study = Study::load(&a.study)?;
        let out = a
            .out
            .unwrap_or_else(|| PathBuf::from("results").join(&study.name));
        Ok(SweepJob {
            study,
            out,
            shard,
            threads: a.threads,
            parallelism: match a.parallel {
                ParallelArg::Cases => Parallelism::Cases,
                ParallelArg::Nested => Parallelism::Nested,
                ParallelArg::Particles => Parallelism::Particles,
            },
            progress: !a.quiet,
            quiet: a.quiet,
        })
    }
}

pub fn run(a: SweepArgs) -> anyhow::Result<ExitCode> {
    if let Some(kind) = a.emit {
        return emit(kind, a);
    }
    let job = SweepJob::from_args(a)?;
    let bar = super::progress(super::Bar::Cases, 0, !job.progress);
    let terminal = !bar.is_hidden();
    let quiet = job.quiet;
    let on_event = |e: Event| {
        let line = job.event_line(&e);
        let say = match e {
            Event::Start {
                skipped, pending, ..
            } => {
                bar.set_length(pending as u64);
                bar.set_message(format!("{skipped} already done"));
                !quiet
            }
            Event::CaseDone {
                error,
                done,
                running,
                ..
            } => {
                bar.set_position(done as u64);
                bar.set_message(format!("{running} running"));
                !quiet && (!terminal || error.is_some())
            }
        };
        if say {
            bar.suspend(|| eprintln!("{line}"));
        }
    };
    let rep = sweep::run(&job, &on_event)?;
    bar.finish_and_clear();
    // machine-readable last line (tests and scripts read it)
    println!("{}", job.report_line(&rep));
    match &rep.merge {
        Some(m) => super::merge::print_report(&job.out, m),
        None => eprintln!(
            "shard done; `calib merge {}` assembles the tables once every shard has run",
            job.out.display()
        ),
    }
    Ok(ExitCode::SUCCESS)
}

/// `--emit slurm|parallel`: writes the batch scripts under OUT/batch/ and prints how to submit.
fn emit(kind: EmitArg, a: SweepArgs) -> anyhow::Result<ExitCode> {
    let n = a.array_size;
    let options = BatchOptions {
        kind: match kind {
            EmitArg::Slurm => BatchKind::Slurm,
            EmitArg::Parallel => BatchKind::Parallel,
        },
        array_size: n,
        shard_given: a.shard.is_some(),
        partition: a.partition,
        time: a.time,
        cpus_per_task: a.cpus_per_task,
    };
    options.check().map_err(Failure::BadInput)?;
    let study = Study::load(&a.study)?; // validates the study before anything is written
    let job = BatchJob::new(options, study, &a.study, a.out.as_deref())?;
    let written = batch::write(&job)?;
    let first = written.last().expect("batch::write writes a script");
    println!("{}", first.display());
    if job.kind == BatchKind::Slurm {
        eprintln!(
            "wrote {}/{{shards.sbatch,merge.sbatch,submit.sh}}: {} cases in {n} array tasks; \
             submit with {}",
            job.out.join("batch").display(),
            job.study.cases.len(),
            first.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
