//! The report's V-funnel stages: the fit of one series (`calibrate::fit`), and the ensemble at
//! its optimum: replicas 1 to R - 1 of the fitted case and of the no-restraint case
//! ([`ConcreteCase::replica`]), through the report's simulation cache, for the checks that
//! read the curves (misfit, outflow time, nb's excess).

use super::pipeline::{Profile, ReportError};
use super::{DSigmaFit, FitSummary, VfunnelRun, VfunnelSeries};
use crate::calibrate::cache::Run;
use crate::calibrate::multilevel::coords_of;
use crate::calibrate::objective::case_at;
use crate::calibrate::{self, FitJob, Method, Series, SimCache};
use crate::concrete::{ConcreteCase, MixBook};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// A fitted series (its curves are replica 0's) and its two cases: with restraint at the
/// fitted a, b (the case of the fit's own optimum), and without restraint.
pub(super) struct Fitted {
    pub series: VfunnelSeries,
    pub cases: [ConcreteCase; 2],
}

/// The fit stage of one series: `data/MIX.csv` fitted at the profile's resolution, the fitted
/// and no-restraint curves (replica 0), their cases, and the stage's status line.
pub(super) fn fit_stage(
    p: &Profile,
    book: &MixBook,
    mix: &'static str,
    cache: &Path,
    quiet: bool,
) -> Result<(Fitted, String), ReportError> {
    let data_path = PathBuf::from(format!("data/{mix}.csv"));
    let data = Series::load(&data_path)?;
    let m = book.get(mix)?;
    let (ta, tb) = (m.mix.restraint.a_pa, m.mix.restraint.b_pa);
    let mut job = FitJob::new(data.clone(), m, cache.to_path_buf());
    job.dx_m = p.vfunnel_dx_m;
    // The method of `calib fit`, the main job: d_sigma on coarse runs, then the profile's
    // spacing. Nelder-Mead in (a, b), the report's method until stop 27, spent 38 and 44
    // simulations at 15 mm on the nightly (845 and 1995 s of its 7927 s, stop 26's reference)
    // walking a direction the V-funnel does not determine.
    job.method = Method::Multilevel;
    let quiet_line = quiet;
    let (rep, curves) = calibrate::fit(&job, move |pr: &calibrate::Progress| {
        if !quiet_line {
            eprintln!(
                "  fit {mix}: iteration {} evaluations {} best cost {:.4} kg",
                pr.iteration, pr.evaluations, pr.best_cost_kg
            );
        }
    })?;
    let u = rep.uncertainty.as_ref();
    let fit = FitSummary {
        a_pa: rep.a_pa,
        b_pa: rep.b_pa,
        se_a_pa: u.and_then(|u| u.standard_error_a_pa),
        se_b_pa: u.and_then(|u| u.standard_error_b_pa),
        correlation: u.and_then(|u| u.correlation),
        identifiability: u.map_or_else(
            || {
                rep.multilevel
                    .as_ref()
                    .map(|m| m.verdict.clone())
                    .or_else(|| rep.uncertainty_error.clone())
                    .unwrap_or_default()
            },
            |u| u.verdict.clone(),
        ),
        cost_kg: rep.cost_kg,
        evaluations: rep.evaluations as usize,
        table_a_pa: ta,
        table_b_pa: tb,
        d_sigma: rep.multilevel.as_ref().map(|ml| DSigmaFit {
            d_sigma_pa: ml.d_sigma_pa,
            se_pa: ml.d_sigma_se_pa,
            resolution_pa: ml.d_sigma_resolution_pa,
            strain_limit: ml.strain_limit,
            table_d_sigma_pa: coords_of([ta, tb], ml.strain_limit).0,
            levels: ml.levels.iter().map(|l| l.name.clone()).collect(),
            level_points: ml.levels.iter().map(|l| l.points.len()).collect(),
        }),
    };
    let status = format!(
        "{} simulations run, {} from the cache",
        rep.simulations_run, rep.simulations_cached
    );
    let series = VfunnelSeries {
        mix: mix.into(),
        data: data.mass.clone(),
        data_source: data
            .header
            .get("source")
            .cloned()
            .unwrap_or_else(|| data_path.display().to_string()),
        b: curves.fitted.curve(&curves.fitted.outflow_mass_kg),
        nb: curves
            .no_restraint
            .curve(&curves.no_restraint.outflow_mass_kg),
        fill_mass_kg: curves.fitted.fill_mass_kg,
        outflow_time_b_s: curves.fitted.outflow_time_s,
        outflow_time_nb_s: curves.no_restraint.outflow_time_s,
        fit: Some(fit),
        replicas: vec![],
    };
    let base = job.base_case();
    let cases = [
        case_at(&base, [rep.a_pa, rep.b_pa]),
        base.with_restraint(false),
    ];
    Ok((Fitted { series, cases }, status))
}

/// Replicas 1 to `p.replicas` - 1 of both cases of `f` (b and nb of a replica share its
/// seed), run in parallel through `cache`; a replica either of whose runs diverged is left
/// out, and the status line says so.
pub(super) fn ensemble_stage(
    p: &Profile,
    f: &Fitted,
    cache: &Path,
) -> Result<(Vec<VfunnelRun>, String), ReportError> {
    let cases: Vec<ConcreteCase> = (1..p.replicas.max(1))
        .flat_map(|r| f.cases.iter().map(move |c| c.replica(r)))
        .collect();
    let store = SimCache::new(cache);
    let runs = cases
        .par_iter()
        .map(|c| {
            store.get_or_run(c, || -> Result<Run, ReportError> {
                Ok(Run::simulate(c, crate::case::Hooks::default())?)
            })
        })
        .collect::<Result<Vec<Run>, ReportError>>()?;
    let mut out = Vec::new();
    let mut diverged = Vec::new();
    for (k, pair) in runs.chunks(2).enumerate() {
        let replica = k as u32 + 1;
        match pair {
            [Run::Finished { outcome: b }, Run::Finished { outcome: nb }] => out.push(VfunnelRun {
                replica,
                b: b.curve(&b.outflow_mass_kg),
                nb: nb.curve(&nb.outflow_mass_kg),
                outflow_time_b_s: b.outflow_time_s,
                outflow_time_nb_s: nb.outflow_time_s,
            }),
            _ => diverged.push(replica.to_string()),
        }
    }
    let mut status = format!(
        "{} more replica(s) at the optimum, b and nb: {} simulations run, {} from the cache",
        p.replicas.max(1) - 1,
        cases.len() as u64 - store.hits(),
        store.hits()
    );
    if !diverged.is_empty() {
        status += &format!("; replica(s) {} diverged, left out", diverged.join(", "));
    }
    Ok((out, status))
}
