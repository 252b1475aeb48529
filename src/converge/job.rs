//! A convergence job: the case, its ladder of spacings and QoI times, checked before anything
//! runs; built from a concrete case or from one case of a study file.

use super::{ConvergeError, LADDER_M};
use crate::check;
use crate::concrete::request::{CaseRequest, RequestError};
use crate::concrete::{ConcreteCase, NamedMix, TestSpec};
use crate::sph::Real;
use crate::study::{RestraintMode, Study};
use std::path::{Path, PathBuf};

/// One convergence study, fully resolved.
#[derive(Clone, Debug)]
pub struct ConvergeJob {
    /// Names the output folder (results/converge-NAME).
    pub name: String,
    /// The case; its `dx_m` and `restraint` are replaced by each run's.
    pub case: ConcreteCase,
    /// Which runs each spacing has (b, nb or both; both adds Delta N on the L-box).
    pub restraint: RestraintMode,
    /// Particle spacings, m, any order (run coarsest first).
    pub ladder_m: Vec<Real>,
    /// QoI times, s after the gate opens (default every [`super::EVERY_S`] to the shortest run's
    /// end).
    pub times_s: Option<Vec<Real>>,
    /// Replicas of every run (`ConcreteCase::replica`: 0 the case itself, r >= 1 its seeded
    /// jitter); the QoIs are their means (see [`super::DxValue`]). Default 1.
    pub replicas: u32,
    pub cache_dir: PathBuf,
}

/// "0.02,0.015" -> [0.02, 0.015]; the message names the option.
fn parse_list(option: &str, text: &str) -> Result<Vec<Real>, String> {
    text.split(',')
        .map(|s| {
            s.trim()
                .parse::<Real>()
                .map_err(|_| format!("{option} {text}: \"{}\" is not a number", s.trim()))
        })
        .collect()
}

/// `--ladder 0.02,0.015,0.01`: the spacings, m, checked ([`check_ladder`]).
pub fn parse_ladder(text: &str) -> Result<Vec<Real>, String> {
    let ladder = parse_list("--ladder", text)?;
    check_ladder(&ladder).map_err(|e| format!("--ladder {text}: {e}"))?;
    Ok(ladder)
}

/// `--times 0.5,1`: the QoI times, s, checked ([`check_times`]).
pub fn parse_times(text: &str) -> Result<Vec<Real>, String> {
    let times = parse_list("--times", text)?;
    check_times(&times).map_err(|e| format!("--times {text}: {e}"))?;
    Ok(times)
}

/// Checks a ladder: at least two spacings, each finite and > 0, no two equal.
pub fn check_ladder(ladder_m: &[Real]) -> Result<(), String> {
    if ladder_m.len() < 2 {
        return Err(format!(
            "{} spacing(s): a ladder needs at least two (three for an order)",
            ladder_m.len()
        ));
    }
    for (k, &h) in ladder_m.iter().enumerate() {
        check::positive("dx", h)
            .map_err(|e| e.expecting("a finite spacing > 0 (m)").to_string())?;
        if ladder_m[..k]
            .iter()
            .any(|&g| (g - h).abs() <= 1e-9 * g.max(h))
        {
            return Err(format!(
                "dx = {h} m appears twice: the spacings must differ"
            ));
        }
    }
    Ok(())
}

/// Checks QoI times: at least one, each finite and > 0, no two equal.
pub fn check_times(times_s: &[Real]) -> Result<(), String> {
    if times_s.is_empty() {
        return Err("no times given".into());
    }
    for (k, &t) in times_s.iter().enumerate() {
        check::positive("t", t).map_err(|e| {
            e.expecting("a finite time > 0 (s after the opening)")
                .to_string()
        })?;
        if times_s[..k].contains(&t) {
            return Err(format!("t = {t} s appears twice"));
        }
    }
    Ok(())
}

impl ConvergeJob {
    /// A job on the default ladder.
    pub fn new(
        name: impl Into<String>,
        case: ConcreteCase,
        restraint: RestraintMode,
        cache_dir: impl Into<PathBuf>,
    ) -> ConvergeJob {
        ConvergeJob {
            name: name.into(),
            case,
            restraint,
            ladder_m: LADDER_M.to_vec(),
            times_s: None,
            replicas: 1,
            cache_dir: cache_dir.into(),
        }
    }

    /// The V-funnel (JSCE preset) of `mix` with the restraint on (its a, b), on `ladder_m`,
    /// simulated to `end_time_s` (default: the preset's, which stops once the funnel is empty).
    pub fn vfunnel(
        mix: NamedMix,
        ladder_m: Vec<Real>,
        end_time_s: Option<Real>,
        cache_dir: impl Into<PathBuf>,
    ) -> ConvergeJob {
        let mut test = TestSpec::preset("jsce").expect("shipped preset");
        if let (TestSpec::Vfunnel(v), Some(t)) = (&mut test, end_time_s) {
            v.end_time_s = t;
        }
        let dx = ladder_m.first().copied().unwrap_or(LADDER_M[0]);
        let name = format!("vfunnel-{}-b", mix.name);
        let mut job = ConvergeJob::new(
            name,
            ConcreteCase::new(test, mix, true, dx),
            RestraintMode::On,
            cache_dir,
        );
        job.ladder_m = ladder_m;
        job
    }

    /// The spacings, coarsest first.
    pub fn spacings(&self) -> Vec<Real> {
        let mut l = self.ladder_m.clone();
        l.sort_by(|a, b| b.total_cmp(a));
        l
    }

    /// The runs in run order with their replica: coarsest spacing first, then replica 0, 1,
    /// ..., b before nb.
    pub fn cases(&self) -> Vec<(u32, ConcreteCase)> {
        let mut out = Vec::new();
        for dx in self.spacings() {
            for k in 0..self.replicas.max(1) {
                for &r in self.restraint.runs() {
                    let mut c = self.case.with_restraint(r).replica(k);
                    c.dx_m = dx;
                    out.push((k, c));
                }
            }
        }
        out
    }

    /// Checks the ladder, the times and every run's scene (nothing is simulated).
    pub fn validate(&self) -> Result<(), ConvergeError> {
        check_ladder(&self.ladder_m).map_err(|e| ConvergeError::BadJob(format!("ladder: {e}")))?;
        if let Some(t) = &self.times_s {
            check_times(t).map_err(|e| ConvergeError::BadJob(format!("times: {e}")))?;
        }
        if self.replicas == 0 {
            return Err(ConvergeError::BadJob(
                "replicas: 0; expected at least 1 (1: single runs)".into(),
            ));
        }
        for (_, c) in self.cases() {
            c.scene()?;
        }
        Ok(())
    }
}

impl ConvergeJob {
    /// The case `request` describes of `test` ("vfunnel" or "lbox") at the spacing `dx_m`,
    /// restraint on (the paper's b) unless it says otherwise, with [`CaseRequest::mode`]'s runs.
    pub fn of_request(
        test: &str,
        request: &CaseRequest,
        dx_m: Real,
        cache_dir: impl Into<PathBuf>,
    ) -> Result<ConvergeJob, RequestError> {
        if test == "slump" {
            return Err(RequestError(
                "calib converge slump: the ladder has no slump-flow quantities (its QoIs are the \
                 V-funnel's and the L-box's); run `calib sim slump --dx D` at each spacing"
                    .into(),
            ));
        }
        let mut r = request.clone();
        if r.restraint.is_none() && !r.delta_n {
            r.restraint = Some(RestraintMode::On);
        }
        let case = r.case(test, Some(dx_m))?;
        Ok(ConvergeJob::of_case(test, case, request.mode(), cache_dir))
    }

    /// The output folder unless one is given: results/converge-NAME.
    pub fn default_out(&self) -> PathBuf {
        PathBuf::from("results").join(format!("converge-{}", self.name))
    }

    /// `case` (of `test`, "vfunnel" or "lbox") with `mode`'s runs, named TEST-MIX-b|nb|both.
    pub fn of_case(
        test: &str,
        case: ConcreteCase,
        mode: RestraintMode,
        cache_dir: impl Into<PathBuf>,
    ) -> ConvergeJob {
        let name = format!("{test}-{}-{}", case.mix.name, mode.tag());
        ConvergeJob::new(name, case, mode, cache_dir)
    }

    /// Case `case` of `study` (read from `file`; needed unless the study has one case), with
    /// the study's restraint and its Delta N and front times as the QoI times.
    pub fn of_study(
        study: &Study,
        file: &Path,
        case: Option<usize>,
        cache_dir: impl Into<PathBuf>,
    ) -> Result<ConvergeJob, ConvergeError> {
        let bad = ConvergeError::BadJob;
        let k = match (case, study.cases.len()) {
            (Some(k), n) if k < n => k,
            (Some(k), n) => {
                return Err(bad(format!(
                    "--case {k}: {} has {n} case(s), 0 to {}",
                    file.display(),
                    n.saturating_sub(1)
                )))
            }
            (None, 1) => 0,
            (None, n) => {
                return Err(bad(format!(
                    "{}: {n} cases: choose one with --case K (0 to {})",
                    file.display(),
                    n.saturating_sub(1)
                )))
            }
        };
        let name = match case {
            Some(k) => format!("{}-{k}", study.name),
            None => study.name.clone(),
        };
        let mut job = ConvergeJob::new(
            name,
            study.cases[k].case.clone(),
            study.restraint,
            cache_dir,
        );
        let mut t: Vec<Real> = study
            .outputs
            .delta_n_at_s
            .iter()
            .chain(&study.outputs.front_at_s)
            .copied()
            .collect();
        t.sort_by(f64::total_cmp);
        t.dedup();
        job.times_s = (!t.is_empty()).then_some(t);
        Ok(job)
    }
}
