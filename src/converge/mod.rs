//! Convergence under refinement (`calib converge`): one case run at a ladder of particle
//! spacings, its quantities of interest (QoIs) tabulated per spacing, with their observed
//! order, a Richardson estimate and its uncertainty ([`gci`]).
//!
//! # References
//! - [Celik2008] Celik et al., Procedure for estimation and reporting of uncertainty due to
//!   discretization in CFD applications, J. Fluids Eng. 130 (2008) 078001.
//! - [Li2019] Li et al., A SPH simulation method for opening flow of fresh concrete
//!   considering boundary restraint, Constr. Build. Mater. 198 (2019) 379-389.
//!
//! Every run goes through the simulation cache of `calib fit` ([`SimCache`]), so repeating a
//! ladder, or a fit of the same case at one of its spacings, simulates nothing. The runs are
//! independent and run one after the other, coarsest first (each uses every core already).
//!
//! # Quantities of interest
//! With `t` the QoI times (default every 0.5 s from 0.5 s to the shortest run's end, an
//! emptied V-funnel counting as running on: [`default_times`]) and
//! `b`/`nb` the runs with and without restraint:
//! - V-funnel: outflow time (the last particle out; missing where the funnel did not empty),
//!   fill mass, outflow mass at each `t`. Noise floor of the masses: one particle's mass at
//!   the coarsest spacing.
//! - L-box: N_pass at each `t` and, with both runs, Delta N = N_pass,nb - N_pass,b, both
//!   scaled to the paper's 12,980 particles ([`PAPER_LBOX_PARTICLES`]; raw counts grow as
//!   dx^-3 and do not converge); the flow front beyond the gate at each `t`. Noise floor of the
//!   counts: one particle at the coarsest spacing, scaled the same way.
//! - Times and fronts have no floor, only the relative one ([`gci::RELATIVE_NOISE`]).

pub mod gci;
mod job;
pub mod output;
mod qoi;

use qoi::*;
pub use qoi::{default_times, quantities, Rung};

pub use gci::{analyse, Analysis, Verdict};
pub use job::{check_ladder, check_times, parse_ladder, parse_times, ConvergeJob};

use crate::calibrate::cache::{Run, SimCache};
use crate::case::Hooks;
use crate::concrete::{ConcreteCase, ConcreteError, Outcome, PAPER_LBOX_PARTICLES};
use crate::sph::Real;
use crate::study::RestraintMode;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The default ladder, m: 20, 15 and 10 mm (issue 12).
pub const LADDER_M: [Real; 3] = [0.02, 0.015, 0.01];
/// The default interval of the QoI times, s (the paper's 0.5 s weighings).
pub const EVERY_S: Real = 0.5;

#[derive(Debug, thiserror::Error)]
pub enum ConvergeError {
    /// A job that cannot run (the message names the option).
    #[error("{0}")]
    BadJob(String),
    #[error(transparent)]
    Case(#[from] ConcreteError),
    #[error("simulation cache: {0}")]
    Cache(#[from] std::io::Error),
}

impl ConvergeError {
    /// Whether the job failed on its input (an option, a case refused before it runs: its
    /// scene, its size) rather than on the way (a divergence, the cache).
    pub fn is_bad_input(&self) -> bool {
        match self {
            ConvergeError::BadJob(_) => true,
            ConvergeError::Case(c) => !c.is_diverged(),
            ConvergeError::Cache(_) => false,
        }
    }
}

/// Progress of a ladder.
#[derive(Clone, Debug)]
pub enum Event {
    /// Run `index` of `total` starts (or is looked up in the cache).
    Start {
        index: usize,
        total: usize,
        dx_m: Real,
        restraint: bool,
        /// The replica (0: the case itself).
        replica: u32,
        /// Simulated time to the end, s.
        span_s: Real,
    },
    /// A simulation step ended at `time_s` (s after the opening).
    Step { time_s: Real },
    /// Run `index` finished.
    Done { index: usize, record: RunRecord },
}

/// How a run's result was obtained.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    Computed,
    Cached,
    Diverged,
}

/// One run of the ladder (converge.json's `runs`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct RunRecord {
    pub dx_m: Real,
    pub restraint: bool,
    /// The replica ([`ConcreteCase::replica`]; 0, the case itself, is not written).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub replica: u32,
    /// The cache key ([`ConcreteCase::key`]).
    pub key: String,
    pub status: RunStatus,
    /// Wall time in this invocation, s (a cache read: milliseconds).
    pub wall_s: f64,
    /// Wall time of the simulation when it ran, s.
    pub simulation_wall_s: Option<f64>,
    pub fluid_particles: Option<usize>,
    pub particle_mass_kg: Option<Real>,
    pub steps: Option<u64>,
    pub stop: Option<String>,
    /// The divergence, where it diverged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
}

fn is_zero(r: &u32) -> bool {
    *r == 0
}

impl RunRecord {
    /// The line of run `index` (0-based) when it is done: spacing, restraint, how it was got.
    pub fn line(&self, index: usize) -> String {
        format!(
            "run {}: dx = {} m, restraint {}{}: {} ({:.1} s{})",
            index + 1,
            self.dx_m,
            if self.restraint { "on" } else { "off" },
            replica_text(self.replica),
            match self.status {
                RunStatus::Computed => "simulated",
                RunStatus::Cached => "from the cache",
                RunStatus::Diverged => "diverged",
            },
            self.wall_s,
            self.fluid_particles
                .map_or_else(String::new, |n| format!(", {n} particles"))
        )
    }

    /// The line of a diverged run: spacing, restraint and the divergence.
    pub fn divergence_line(&self) -> String {
        format!(
            "dx = {} m, restraint {}{}: {}",
            self.dx_m,
            if self.restraint { "on" } else { "off" },
            replica_text(self.replica),
            self.message.as_deref().unwrap_or("diverged")
        )
    }
}

/// ", replica R" for a replica other than 0.
pub fn replica_text(r: u32) -> String {
    if r == 0 {
        String::new()
    } else {
        format!(", replica {r}")
    }
}

/// One QoI's value at one spacing (None: the run diverged or the quantity does not exist).
/// With replicas ([`ConvergeJob::replicas`] > 1) the value is their mean, given only where
/// every replica has the quantity (a funnel that did not empty in one replica has no mean
/// outflow time: the mean of the others would be biased early), and `ensemble` holds each
/// replica's value and their spread.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct DxValue {
    pub dx_m: Real,
    pub value: Option<Real>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ensemble: Option<EnsembleValue>,
}

/// A QoI over the replicas at one spacing.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct EnsembleValue {
    /// Replica r's value, r = 0, 1, ... (None: diverged, or no such quantity).
    pub replicas: Vec<Option<Real>>,
    /// Sample standard deviation of the replicas that have the value (None below two).
    pub sd: Option<Real>,
    /// Half width of the 95 % confidence interval of their mean, t_{0.975, n-1} sd / sqrt(n)
    /// ([`crate::concrete::ensemble::Band`]; None below two).
    pub half_width_95: Option<Real>,
}

impl DxValue {
    /// The value at `dx_m` of the replicas' values `v` (one: that run's).
    pub fn of(dx_m: Real, v: &[Option<Real>]) -> DxValue {
        if v.len() <= 1 {
            return DxValue {
                dx_m,
                value: v.first().copied().flatten(),
                ensemble: None,
            };
        }
        let have: Vec<Real> = v.iter().flatten().copied().collect();
        let band = crate::concrete::ensemble::Band::of(&have);
        let two = have.len() >= 2;
        DxValue {
            dx_m,
            value: (have.len() == v.len()).then_some(band.mean),
            ensemble: Some(EnsembleValue {
                replicas: v.to_vec(),
                sd: two.then_some(band.sd),
                half_width_95: two.then_some(band.hi - band.mean),
            }),
        }
    }
}

/// One quantity of interest over the ladder.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct QoiResult {
    /// Stable identifier, e.g. `b.mass_at_1.5s`, `delta_n_at_2.0s`.
    pub id: String,
    /// In words, e.g. "outflow mass at 1.5 s (b)".
    pub label: String,
    pub unit: String,
    /// Coarsest first.
    pub values: Vec<DxValue>,
    pub analysis: Analysis,
}

/// Provenance of a ladder.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Provenance {
    /// Version, commit, date, machine, threads.
    #[serde(flatten)]
    pub made: crate::output::Stamp,
    /// Wall time of the whole ladder in this invocation, s.
    pub wall_s: f64,
    pub simulations_run: u64,
    pub simulations_cached: u64,
    pub cache_dir: String,
}

fn one() -> u32 {
    1
}

/// One run's result as the ladder collects them.
pub(crate) struct RunOutcome {
    pub dx_m: Real,
    pub restraint: bool,
    pub replica: u32,
    /// None: it diverged.
    pub outcome: Option<Outcome>,
}

/// The result of a ladder (converge.json).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ConvergeReport {
    pub name: String,
    /// `vfunnel` or `lbox`.
    pub test: String,
    pub mix: String,
    pub restraint: RestraintMode,
    /// Spacings, m, coarsest first.
    pub ladder_m: Vec<Real>,
    /// The QoI times, s.
    pub times_s: Vec<Real>,
    /// Replicas per spacing and restraint (1: single runs; ladders before stop 28 have none).
    #[serde(default = "one")]
    pub replicas: u32,
    /// The case at the finest spacing (restraint of the first run).
    pub case: ConcreteCase,
    pub qois: Vec<QoiResult>,
    pub runs: Vec<RunRecord>,
    /// The rules behind the verdicts, in words.
    pub rules: String,
    pub provenance: Provenance,
}

impl ConvergeReport {
    /// The runs that diverged: (dx, restraint, message).
    pub fn diverged(&self) -> Vec<&RunRecord> {
        self.runs
            .iter()
            .filter(|r| r.status == RunStatus::Diverged)
            .collect()
    }

    /// The QoI with `id`.
    pub fn qoi(&self, id: &str) -> Option<&QoiResult> {
        self.qois.iter().find(|q| q.id == id)
    }
}

/// The rules of [`gci::analyse`] and the noise floors, in words (converge.json, converge.md).
pub fn rules() -> String {
    format!(
        "Observed order p, Richardson estimate and GCI_fine21 (safety factor {sf}) from the \
         three finest spacings (Celik et al. 2008, J. Fluids Eng. 130, 078001), where the \
         differences do not change sign and p lies in [{lo}, {hi}]. Otherwise (oscillatory, \
         divergent, p out of range) no extrapolation: the finest value +- {sf} x (max - min). \
         Two spacings: the finest value +- their difference. Within noise when max - min is at \
         most the noise level max(floor, {rel:e} x max|value|); floors: one particle's mass \
         (masses) or one particle (counts) at the coarsest spacing, none for times and \
         fronts; then the finest value +- {sf} x noise. Spread: (max - min) / (2 |mid|). \
         L-box counts are scaled to the paper's {n} particles. With replicas (seeded jitters \
         of the initial positions) each value is the replicas' mean, given where every \
         replica has the quantity, and the noise level is at least the largest 95 % half \
         width of those means, t(0.975, R-1) sd / sqrt(R).",
        sf = gci::SAFETY_FACTOR,
        lo = gci::ORDER_RANGE.0,
        hi = gci::ORDER_RANGE.1,
        rel = gci::RELATIVE_NOISE,
        n = PAPER_LBOX_PARTICLES
    )
}

/// Runs (or reads from the cache) every run of `job`, coarsest first, and analyses the QoIs.
pub fn run(
    job: &ConvergeJob,
    on_event: &mut dyn FnMut(Event),
) -> Result<ConvergeReport, ConvergeError> {
    job.validate()?;
    let t0 = Instant::now();
    let cache = SimCache::new(&job.cache_dir);
    let cases = job.cases();
    let total = cases.len();
    let mut outcomes: Vec<RunOutcome> = Vec::with_capacity(total);
    let mut runs = Vec::with_capacity(total);
    for (index, (replica, case)) in cases.iter().enumerate() {
        on_event(Event::Start {
            index,
            total,
            dx_m: case.dx_m,
            restraint: case.restraint,
            replica: *replica,
            span_s: case.test.end_time_s(),
        });
        let (mut record, outcome) = run_case(case, &cache, on_event)?;
        record.replica = *replica;
        on_event(Event::Done {
            index,
            record: record.clone(),
        });
        runs.push(record);
        outcomes.push(RunOutcome {
            dx_m: case.dx_m,
            restraint: case.restraint,
            replica: *replica,
            outcome,
        });
    }
    Ok(report(job, &outcomes, runs, &cache, t0))
}

/// One run of the ladder through `cache` (a step event per solver step when it runs): its
/// record, and its outcome unless it diverged.
fn run_case(
    case: &ConcreteCase,
    cache: &SimCache,
    on_event: &mut dyn FnMut(Event),
) -> Result<(RunRecord, Option<Outcome>), ConvergeError> {
    let t_run = Instant::now();
    let mut ran = false;
    let run = cache.get_or_run(case, || {
        ran = true;
        let mut on_step = |_: &crate::sph::World, r: &crate::sph::StepReport| {
            on_event(Event::Step {
                time_s: r.time.max(0.0),
            });
        };
        Run::simulate(
            case,
            Hooks {
                on_step: Some(&mut on_step),
                on_sample: None,
            },
        )
        .map_err(ConvergeError::Case)
    })?;
    let mut record = RunRecord {
        dx_m: case.dx_m,
        restraint: case.restraint,
        replica: 0,
        key: case.key(),
        status: if ran {
            RunStatus::Computed
        } else {
            RunStatus::Cached
        },
        wall_s: t_run.elapsed().as_secs_f64(),
        simulation_wall_s: None,
        fluid_particles: None,
        particle_mass_kg: None,
        steps: None,
        stop: None,
        message: None,
    };
    let outcome = match run {
        Run::Finished { outcome } => {
            record.simulation_wall_s = Some(outcome.wall_s);
            record.fluid_particles = Some(outcome.fluid_particles);
            record.particle_mass_kg = Some(particle_mass(&outcome));
            record.steps = Some(outcome.steps);
            record.stop = Some(outcome.stop.clone());
            Some(outcome)
        }
        Run::Diverged { message } => {
            record.status = RunStatus::Diverged;
            record.message = Some(message);
            None
        }
    };
    Ok((record, outcome))
}

/// The ladder's report: the QoIs of the `outcomes` (dx, restraint, outcome) at the job's times
/// (or the default times), the runs and the provenance.
fn report(
    job: &ConvergeJob,
    outcomes: &[RunOutcome],
    runs: Vec<RunRecord>,
    cache: &SimCache,
    t0: Instant,
) -> ConvergeReport {
    let spacings = job.spacings();
    let times = match &job.times_s {
        Some(t) => t.clone(),
        None => default_times(outcomes.iter().filter_map(|o| o.outcome.as_ref())),
    };
    let replicas: Vec<Vec<Rung>> = (0..job.replicas.max(1))
        .map(|r| {
            spacings
                .iter()
                .map(|&dx| Rung {
                    dx_m: dx,
                    b: find(outcomes, dx, true, r),
                    nb: find(outcomes, dx, false, r),
                })
                .collect()
        })
        .collect();
    let qois = quantities(job.case.test.kind(), job.restraint, &replicas, &times);
    let mut finest = job.case.with_restraint(job.restraint.runs()[0]);
    finest.dx_m = *spacings.last().expect("validated: two spacings or more");
    ConvergeReport {
        name: job.name.clone(),
        test: job.case.test.kind().to_string(),
        mix: job.case.mix.name.clone(),
        restraint: job.restraint,
        ladder_m: spacings,
        times_s: times,
        replicas: job.replicas.max(1),
        case: finest,
        qois,
        rules: rules(),
        provenance: Provenance {
            made: crate::output::Stamp::now(),
            wall_s: t0.elapsed().as_secs_f64(),
            simulations_run: cache.misses(),
            simulations_cached: cache.hits(),
            cache_dir: job.cache_dir.display().to_string(),
        },
        runs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(test: &str, particles: usize, scale: Real) -> Outcome {
        let t: Vec<Real> = (0..=20).map(|k| 0.1 * k as Real).collect();
        Outcome {
            test: test.into(),
            outflow_mass_kg: t.iter().map(|x| scale * x).collect(),
            n_pass: t.iter().map(|x| particles as Real * 0.1 * x).collect(),
            front_m: t.iter().map(|x| 0.3 * x * scale).collect(),
            stopped: vec![0.0; t.len()],
            time_s: t,
            fill_mass_kg: 20.0,
            fill_volume_m3: 20.0 / 2300.0,
            wall_penetration_max_m: 0.0,
            wall_corrections: 0,
            wall_correction_max_m: 0.0,
            outflow_time_s: Some(2.0 * scale),
            slump: None,
            stop: "fluid_gone".into(),
            fluid_particles: particles,
            boundary_particles: 0,
            steps: 1,
            wall_s: 0.0,
        }
    }

    #[test]
    fn ladders_and_times_are_checked() {
        assert!(check_ladder(&[0.02, 0.015, 0.01]).is_ok());
        assert!(check_ladder(&[0.02]).unwrap_err().contains("at least two"));
        assert!(check_ladder(&[0.02, -0.01]).unwrap_err().contains("-0.01"));
        assert!(check_ladder(&[0.02, 0.0]).unwrap_err().contains("> 0"));
        assert!(check_ladder(&[0.02, 0.01, 0.02])
            .unwrap_err()
            .contains("twice"));
        assert!(check_ladder(&[0.02, Real::NAN]).is_err());
        assert!(check_times(&[0.5, 1.0]).is_ok());
        assert!(check_times(&[0.5, 0.5]).is_err());
        assert!(check_times(&[0.0]).is_err());
        assert!(check_times(&[]).is_err());
    }

    #[test]
    fn default_times_run_to_the_shortest_end() {
        let mut a = outcome("vfunnel", 100, 1.0);
        a.outflow_time_s = None; // still running at 2.0 s
        let mut b = a.clone();
        b.time_s.truncate(13); // stopped at 1.2 s
        assert_eq!(default_times([&a, &b].into_iter()), vec![0.5, 1.0]);
        assert_eq!(default_times([&a].into_iter()), vec![0.5, 1.0, 1.5, 2.0]);
        // a funnel that emptied at 1.2 s does not cut the others short
        b.outflow_time_s = Some(1.2);
        assert_eq!(default_times([&a, &b].into_iter()).len(), 4);
        assert_eq!(default_times([&b].into_iter()), vec![0.5, 1.0]);
        assert_eq!(t_text(1.0), "1.0");
        assert_eq!(t_text(0.25), "0.25");
    }

    #[test]
    fn lbox_counts_are_scaled_to_the_paper_and_delta_n_needs_both_runs() {
        // N_pass = 10 % of the particles per second at every spacing: scaled, the same value
        let (o1, o2) = (outcome("lbox", 1000, 1.0), outcome("lbox", 8000, 1.0));
        let (n1, n2) = (outcome("lbox", 1000, 1.0), outcome("lbox", 8000, 1.0));
        let rungs = vec![
            Rung {
                dx_m: 0.02,
                b: Some(&o1),
                nb: Some(&n1),
            },
            Rung {
                dx_m: 0.01,
                b: Some(&o2),
                nb: Some(&n2),
            },
        ];
        let rungs = [rungs];
        let q = quantities("lbox", RestraintMode::Both, &rungs, &[1.0]);
        let ids: Vec<&str> = q.iter().map(|q| q.id.as_str()).collect();
        assert_eq!(
            ids,
            [
                "b.n_pass_at_1.0s",
                "nb.n_pass_at_1.0s",
                "delta_n_at_1.0s",
                "b.front_at_1.0s",
                "nb.front_at_1.0s"
            ]
        );
        let n = &q[0];
        for v in &n.values {
            assert!((v.value.unwrap() - 0.1 * PAPER_LBOX_PARTICLES).abs() < 1e-9);
        }
        assert_eq!(n.analysis.verdict, Verdict::WithinNoise);
        // one particle at the coarsest spacing, scaled
        assert!((n.analysis.noise - PAPER_LBOX_PARTICLES / 1000.0).abs() < 1e-9);
        assert_eq!(q[2].values[0].value, Some(0.0));
        let q = quantities("lbox", RestraintMode::On, &rungs, &[1.0]);
        assert!(q.iter().all(|q| !q.id.starts_with("delta_n")));
    }

    /// Three replicas at two spacings: each value the replicas' mean with their sd, none where
    /// a replica lacks the quantity, and means that differ by less than the 95 % half width of
    /// a mean (t(0.975, 2) sd / sqrt(3)) are within noise, though 0.1 s is far above the
    /// relative floor of single runs.
    #[test]
    fn replicas_give_means_and_their_scatter_sets_the_noise() {
        let at = |scales: [Real; 3]| scales.map(|s| outcome("vfunnel", 100, s));
        let coarse = at([1.0, 1.1, 0.9]); // outflow times 2.0, 2.2, 1.8 s
        let mut fine = at([1.05, 1.15, 0.95]); // 2.1, 2.3, 1.9 s
        let reps: Vec<Vec<Rung>> = (0..3)
            .map(|r| {
                vec![
                    Rung {
                        dx_m: 0.02,
                        b: Some(&coarse[r]),
                        nb: None,
                    },
                    Rung {
                        dx_m: 0.01,
                        b: Some(&fine[r]),
                        nb: None,
                    },
                ]
            })
            .collect();
        let q = quantities("vfunnel", RestraintMode::On, &reps, &[0.5]);
        let t = &q[0];
        assert_eq!(t.id, "b.outflow_time");
        let (v0, v1) = (&t.values[0], &t.values[1]);
        assert!((v0.value.unwrap() - 2.0).abs() < 1e-12 && (v1.value.unwrap() - 2.1).abs() < 1e-12);
        let e = v0.ensemble.as_ref().unwrap();
        assert!((e.sd.unwrap() - 0.2).abs() < 1e-12, "{e:?}");
        let hw = crate::concrete::ensemble::t_975(2) * 0.2 / 3f64.sqrt();
        assert!((e.half_width_95.unwrap() - hw).abs() < 1e-12);
        assert_eq!(t.analysis.verdict, Verdict::WithinNoise);
        assert!((t.analysis.noise - hw).abs() < 1e-9, "{}", t.analysis.noise);
        // single runs of the same two values differ beyond the relative floor
        let single = quantities("vfunnel", RestraintMode::On, &reps[..1], &[0.5]);
        assert_ne!(single[0].analysis.verdict, Verdict::WithinNoise);
        assert!(single[0].values[0].ensemble.is_none());
        // a replica whose funnel did not empty: no mean at that spacing, the others kept
        fine[1].outflow_time_s = None;
        let reps: Vec<Vec<Rung>> = (0..3)
            .map(|r| {
                vec![Rung {
                    dx_m: 0.01,
                    b: Some(&fine[r]),
                    nb: None,
                }]
            })
            .collect();
        let q = quantities("vfunnel", RestraintMode::On, &reps, &[0.5]);
        let v = &q[0].values[0];
        assert_eq!(v.value, None);
        let e = v.ensemble.as_ref().unwrap();
        assert_eq!(e.replicas, vec![Some(2.1), None, Some(1.9)]);
        assert!((e.sd.unwrap() - 0.02f64.sqrt()).abs() < 1e-12, "{e:?}"); // of 2.1 and 1.9
    }

    #[test]
    fn vfunnel_quantities_and_missing_values() {
        let (a, b, c) = (
            outcome("vfunnel", 100, 1.0),
            outcome("vfunnel", 300, 1.1),
            outcome("vfunnel", 900, 1.15),
        );
        let mut c_open = c.clone();
        c_open.outflow_time_s = None; // did not empty
        let rungs = vec![
            Rung {
                dx_m: 0.03,
                b: Some(&a),
                nb: None,
            },
            Rung {
                dx_m: 0.02,
                b: Some(&b),
                nb: None,
            },
            Rung {
                dx_m: 0.015,
                b: Some(&c_open),
                nb: None,
            },
        ];
        let rungs = [rungs];
        let q = quantities("vfunnel", RestraintMode::On, &rungs, &[0.5, 1.0]);
        let ids: Vec<&str> = q.iter().map(|q| q.id.as_str()).collect();
        assert_eq!(
            ids,
            [
                "b.outflow_time",
                "fill_mass",
                "b.mass_at_0.5s",
                "b.mass_at_1.0s"
            ]
        );
        assert_eq!(q[0].values[2].value, None);
        assert_eq!(q[0].analysis.verdict, Verdict::TwoSpacings);
        assert_eq!(q[1].analysis.verdict, Verdict::WithinNoise);
        assert!((q[1].analysis.noise - 20.0 / 100.0).abs() < 1e-12);
        assert_eq!(q[3].values[1].value, Some(1.1));
    }
}
