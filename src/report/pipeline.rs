//! The report's pipeline: the stages of a [`Profile`] (the fits of both series, the L-box
//! studies, the V-funnel convergence ladders, the slump flows), run through `calibrate`,
//! `sweep` and `converge` with caches under the output folder, each timed, into the [`Report`]
//! of checks; and the writer of its files.

use super::{lbox, vfunnel, Counts, Provenance, Report, ReportInputs, Stage};
use crate::calibrate;
use crate::concrete::MixBook;
use crate::converge::{self, ConvergeJob};
use crate::output::{self, write_atomic};
use crate::sweep;
use std::path::Path;
use std::time::Instant;

/// The quick profile's V-funnel ladder stops here, s: three weighings (0.5, 1.0, 1.5 s) at
/// a few seconds of simulation per series.
const QUICK_CONVERGE_END_S: f64 = 1.5;

/// The quick profile's slump flows stop here, s: a look at the spread, not its final value.
const QUICK_SLUMP_END_S: f64 = 5.0;

/// The resolution and effort of a profile.
#[derive(Clone, Debug)]
pub struct Profile {
    pub name: &'static str,
    pub vfunnel_dx_m: f64,
    pub lbox_dx_m: f64,
    pub lbox_end_s: f64,
    pub heat_theta_f: Vec<f64>,
    pub heat_phi: Vec<f64>,
    /// The V-funnel convergence ladder (both series, restraint on), m.
    pub converge_ladder_m: Vec<f64>,
    /// Its simulated time, s (None: the preset's, to the funnel's emptying).
    pub converge_end_s: Option<f64>,
    /// The slump flow of both series, m.
    pub slump_dx_m: f64,
    /// Its simulated time, s (None: the preset's, until the spread is at rest).
    pub slump_end_s: Option<f64>,
    /// The replicas of every L-box case and of the V-funnel at the fitted a, b (1: single
    /// runs); the checks on them read the bands ([`super::verdict`]). The fits and the
    /// ladders are not replicated, nor are the slump flows (single runs: pass or fail).
    pub replicas: u32,
}

impl Profile {
    /// Minutes, coarse (dx = 25-30 mm): for the test suite and a first look.
    pub fn quick() -> Profile {
        Profile {
            name: "quick",
            vfunnel_dx_m: 0.025,
            lbox_dx_m: 0.03,
            lbox_end_s: 2.0,
            heat_theta_f: vec![0.22, 0.32],
            heat_phi: vec![0.15, 0.25],
            converge_ladder_m: vec![0.03, 0.025, 0.02],
            converge_end_s: Some(QUICK_CONVERGE_END_S),
            slump_dx_m: 0.03,
            slump_end_s: Some(QUICK_SLUMP_END_S),
            // the fewest that make a band: the test suite exercises the bands, for about 50 s more
            replicas: 2,
        }
    }

    /// dx = 15 mm: meant for under an hour on 2 cores, measured 132 min (stop 26, loaded machine).
    pub fn nightly() -> Profile {
        Profile {
            name: "nightly",
            vfunnel_dx_m: 0.015,
            lbox_dx_m: 0.015,
            lbox_end_s: 3.0,
            heat_theta_f: vec![0.22, 0.27, 0.32],
            heat_phi: vec![0.15, 0.20, 0.25],
            converge_ladder_m: converge::LADDER_M.to_vec(),
            converge_end_s: None,
            slump_dx_m: 0.015,
            slump_end_s: None,
            replicas: 4,
        }
    }

    /// The paper's resolution (dx = 10 mm): hours. The nightly's grid, ladder, times and
    /// replicas, at 10 mm.
    pub fn paper() -> Profile {
        Profile {
            name: "paper",
            vfunnel_dx_m: 0.01,
            lbox_dx_m: 0.01,
            slump_dx_m: 0.01,
            ..Profile::nightly()
        }
    }
}

impl crate::choice::Choice for Profile {
    fn choices() -> Vec<(Profile, &'static str, &'static str)> {
        vec![
            (
                Profile::quick(),
                "quick",
                "Minutes, coarse (dx = 25-30 mm): for the test suite and a first look",
            ),
            (
                Profile::nightly(),
                "nightly",
                "dx = 15 mm: about 2 hours on 2 cores (132 min measured; an hour is the aim)",
            ),
            (
                Profile::paper(),
                "paper",
                "The paper's resolution (dx = 10 mm): hours",
            ),
        ]
    }
}

/// Why a stage of the report (or writing it) failed; each the error of the layer it came from,
/// shown as that layer shows it.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(transparent)]
    Data(#[from] calibrate::DataError),
    #[error(transparent)]
    Mix(#[from] crate::concrete::MixError),
    #[error(transparent)]
    Fit(#[from] calibrate::FitError),
    #[error(transparent)]
    Study(#[from] crate::study::StudyError),
    #[error(transparent)]
    Sweep(#[from] sweep::SweepError),
    #[error(transparent)]
    Converge(#[from] converge::ConvergeError),
    #[error(transparent)]
    Concrete(#[from] crate::concrete::ConcreteError),
    /// A run that diverged where the report needs its result.
    #[error("{0}")]
    Diverged(String),
    #[error(transparent)]
    Io(#[from] std::io::Error),
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// A report.json that cannot be read (the message names the file).
    #[error("{0}")]
    Read(String),
}

/// An error and its sources, joined by ": " (a failed stage's status).
fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut source = e.source();
    while let Some(c) = source {
        s += &format!(": {c}");
        source = c.source();
    }
    s
}

/// Reads a report.json (`--compare`, `--current`).
pub fn read(p: &Path) -> Result<Report, ReportError> {
    let text = std::fs::read(p)
        .map_err(|e| ReportError::Read(format!("{}: cannot read: {e}", p.display())))?;
    serde_json::from_slice(&text)
        .map_err(|e| ReportError::Read(format!("{}: not a calib report.json: {e}", p.display())))
}

/// Writes `r` as JSON to `path` (report.json, or the accepted reference).
pub fn write_json(r: &Report, path: &Path) -> Result<(), ReportError> {
    Ok(write_atomic(path, &serde_json::to_vec_pretty(r)?)?)
}

/// The line a written report prints: how many checks reproduce the paper, fail and are not
/// resolved, and where it is.
pub fn summary(r: &Report, out: &Path) -> String {
    format!(
        "report: {} -> {}",
        Counts::of(&r.checks).text(),
        out.join("index.html").display()
    )
}

/// Writes index.html, report.md and report.json into `out`.
pub fn write_all(r: &Report, out: &Path) -> Result<(), ReportError> {
    write_json(r, &out.join("report.json"))?;
    write_atomic(&out.join("report.md"), super::markdown(r).as_bytes())?;
    write_atomic(&out.join("index.html"), super::html::render(r).as_bytes())?;
    Ok(())
}

fn timed<T>(
    stages: &mut Vec<Stage>,
    name: &str,
    f: impl FnOnce() -> Result<(T, String), ReportError>,
) -> Option<T> {
    let t0 = Instant::now();
    let r = f();
    let wall_s = t0.elapsed().as_secs_f64();
    match r {
        Ok((v, status)) => {
            stages.push(Stage {
                name: name.into(),
                wall_s,
                status,
            });
            Some(v)
        }
        Err(e) => {
            stages.push(Stage {
                name: name.into(),
                wall_s,
                status: format!("failed: {}", chain(&e)),
            });
            None
        }
    }
}

/// Runs the stages of `p` (fits, studies) with caches under `out` and checks the results.
pub fn build(p: &Profile, out: &Path, cache: &Path, quiet: bool) -> Result<Report, ReportError> {
    let t0 = Instant::now();
    let book = MixBook::shipped();
    let mut stages = Vec::new();
    let mut vfunnel = Vec::new();
    for mix in ["series1", "series2"] {
        let got = timed(
            &mut stages,
            &format!("fit {mix} (dx = {} m)", p.vfunnel_dx_m),
            || vfunnel::fit_stage(p, &book, mix, cache, quiet),
        );
        let Some(mut f) = got else {
            continue;
        };
        // the ensemble at the optimum (sharing the fits' cache)
        if p.replicas > 1 {
            let runs = timed(
                &mut stages,
                &format!(
                    "V-funnel ensemble {mix} (R = {}, dx = {} m)",
                    p.replicas, p.vfunnel_dx_m
                ),
                || vfunnel::ensemble_stage(p, &f, cache),
            );
            f.series.replicas = runs.unwrap_or_default();
        }
        vfunnel.push(f.series);
    }
    // L-box: series 1 and 2, 2 and 3 columns
    let lbox = timed(
        &mut stages,
        &format!(
            "L-box series x columns (R = {}, dx = {} m)",
            p.replicas, p.lbox_dx_m
        ),
        || lbox::series_stage(p, &out.join("studies").join("series"), quiet),
    )
    .unwrap_or_default();
    let heat_map = timed(
        &mut stages,
        &format!(
            "L-box theta_f x phi (R = {}, dx = {} m)",
            p.replicas, p.lbox_dx_m
        ),
        || lbox::heat_map_stage(p, out, quiet),
    );
    // V-funnel ladders, both series, restraint on (sharing the fits' cache)
    let mut convergence = Vec::new();
    for mix in ["series1", "series2"] {
        let got = timed(
            &mut stages,
            &format!("V-funnel ladder {mix} (dx = {:?} m)", p.converge_ladder_m),
            || ladder_stage(p, &book, mix, out, cache),
        );
        if let Some(r) = got {
            convergence.push(r);
        }
    }
    // slump flows, both series: a prediction of the shipped parameters (sharing the cache)
    let mut slump = Vec::new();
    for mix in ["series1", "series2"] {
        let got = timed(
            &mut stages,
            &format!("slump flow {mix} (dx = {} m)", p.slump_dx_m),
            || super::slump::stage(p, &book, mix, cache),
        );
        if let Some(s) = got {
            slump.push(s);
        }
    }
    let inputs = ReportInputs {
        profile: p.name.into(),
        dx_m: p.vfunnel_dx_m,
        vfunnel,
        lbox,
        heat_map,
        stages,
        convergence,
        slump,
    };
    Ok(Report {
        provenance: Provenance {
            made: output::Stamp::now(),
            profile: p.name.into(),
            total_wall_s: t0.elapsed().as_secs_f64(),
        },
        checks: super::checks(&inputs),
        inputs,
    })
}

/// The V-funnel ladder of one series, restraint on: run through `cache`, written under
/// `out/converge/MIX`.
fn ladder_stage(
    p: &Profile,
    book: &MixBook,
    mix: &str,
    out: &Path,
    cache: &Path,
) -> Result<(converge::ConvergeReport, String), ReportError> {
    let job = ConvergeJob::vfunnel(
        book.get(mix)?,
        p.converge_ladder_m.clone(),
        p.converge_end_s,
        cache,
    );
    let r = converge::run(&job, &mut |_| {})?;
    converge::output::write(&out.join("converge").join(mix), &r)?;
    let status = format!(
        "{} simulations run, {} from the cache",
        r.provenance.simulations_run, r.provenance.simulations_cached
    );
    Ok((r, status))
}
