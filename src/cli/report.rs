//! `calib report [--profile quick|nightly|paper] [--out DIR] [--accept] [--compare REF]`: reruns
//! (or takes from the caches) the fits of both series and the L-box studies, checks the
//! paper's claims and writes index.html, report.md and report.json.

use super::{bad, pick};
use crate::report::pipeline::{self, Profile};
use crate::report::{self, Report};
use anyhow::Context;
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct ReportArgs {
    #[arg(long, value_parser = pick::<Profile>(), default_value = "quick")]
    pub profile: Profile,
    /// Output folder (default results/report).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Make this report the accepted reference (results/reference/report.json).
    #[arg(long)]
    pub accept: bool,
    /// Compare with an accepted reference; exit 1 (naming them) on regressions.
    #[arg(long)]
    pub compare: Option<PathBuf>,
    /// Use this report.json instead of running (with --compare or --accept).
    #[arg(long)]
    pub current: Option<PathBuf>,
    /// Where --accept writes (default results/reference/report.json).
    #[arg(long, default_value = "results/reference/report.json")]
    pub reference: PathBuf,
    /// Simulation cache of the fits (default OUT/cache/fit; `calib fit` uses results/cache).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    #[arg(long, short)]
    pub quiet: bool,
}

fn read_report(p: &Path) -> anyhow::Result<Report> {
    pipeline::read(p).map_err(bad)
}

pub fn run(a: ReportArgs) -> anyhow::Result<ExitCode> {
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results/report"));
    let reference = a.compare.as_deref().map(read_report).transpose()?;
    let current = match &a.current {
        Some(p) => read_report(p)?,
        None => {
            let cache = a
                .cache
                .clone()
                .unwrap_or_else(|| out.join("cache").join("fit"));
            let r = pipeline::build(&a.profile, &out, &cache, a.quiet)?;
            pipeline::write_all(&r, &out)?;
            eprintln!("{}", pipeline::summary(&r, &out));
            r
        }
    };
    if a.accept {
        pipeline::write_json(&current, &a.reference)
            .with_context(|| format!("writing {}", a.reference.display()))?;
        eprintln!("accepted as the reference: {}", a.reference.display());
    }
    if let (Some(r), Some(file)) = (reference, &a.compare) {
        let (regressions, lines) =
            report::comparison(&current, &r, &file.display().to_string()).map_err(bad)?;
        for line in lines {
            eprintln!("{line}");
        }
        if regressions > 0 {
            return Ok(ExitCode::from(1));
        }
    }
    Ok(ExitCode::SUCCESS)
}
