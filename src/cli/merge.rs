//! `calib merge results/STUDY`: assembles the tables from the case files that exist and says
//! which cases are missing.

use crate::sweep::{self, MergeReport};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// A study's results folder (holding study.json and cases/).
    pub dir: PathBuf,
}

pub fn print_report(dir: &Path, m: &MergeReport) {
    for line in m.lines(dir) {
        eprintln!("{line}");
    }
}

pub fn run(a: MergeArgs) -> anyhow::Result<ExitCode> {
    let m = sweep::merge(&a.dir)?;
    print_report(&a.dir, &m);
    println!("{}", m.counts_line());
    Ok(ExitCode::SUCCESS)
}
