//! `calib report [--profile quick|nightly|paper] [--out DIR] [--accept] [--compare REF]`: reruns
//! (or takes from the caches) the fits of both series and the L-box studies, checks the
//! paper's claims and writes index.html, report.md and report.json.

use super::Failure;
use crate::report::pipeline::{self, Profile};
use crate::report::{self, Report};
use anyhow::Context;
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum ProfileArg {
    /// Minutes, coarse (dx = 25-30 mm): for the test suite and a first look.
    Quick,
    /// Under 60 minutes on 2 cores (dx = 15 mm).
    Nightly,
    /// The paper's resolution (dx = 10 mm): hours.
    Paper,
}

#[derive(Args, Debug)]
pub struct ReportArgs {
    #[arg(long, value_enum, default_value = "quick")]
    pub profile: ProfileArg,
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

fn bad(m: impl Into<String>) -> anyhow::Error {
    Failure::BadInput(m.into()).into()
}

fn read_report(p: &Path) -> anyhow::Result<Report> {
    pipeline::read(p).map_err(|e| bad(e.to_string()))
}

pub fn run(a: ReportArgs) -> anyhow::Result<ExitCode> {
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results/report"));
    let reference = match &a.compare {
        Some(p) => Some(read_report(p)?),
        None => None,
    };
    let current = match &a.current {
        Some(p) => read_report(p)?,
        None => {
            let cache = a
                .cache
                .clone()
                .unwrap_or_else(|| out.join("cache").join("fit"));
            let r = pipeline::build(
                &match a.profile {
                    ProfileArg::Quick => Profile::quick(),
                    ProfileArg::Nightly => Profile::nightly(),
                    ProfileArg::Paper => Profile::paper(),
                },
                &out,
                &cache,
                a.quiet,
            )?;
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
    if let Some(r) = reference {
        let file = a
            .compare
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        report::comparable(&current, &r, &file).map_err(bad)?;
        let regs = report::compare(&current, &r);
        if !regs.is_empty() {
            eprintln!("{} regression(s) against {file}:", regs.len());
            for g in &regs {
                eprintln!("  {}: {}", g.id, g.what);
            }
            return Ok(ExitCode::from(1));
        }
        eprintln!("no regression against the reference");
    }
    Ok(ExitCode::SUCCESS)
}
