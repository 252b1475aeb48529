//! The reproduction report: the paper's claims (spec section 7) as checks with measured values,
//! plots, provenance; and the nightly comparison with an accepted reference.
//!
//! [`pipeline`] runs the stages that produce the inputs (fits, studies, ladders: calibrate,
//! sweep and converge); this module turns [`ReportInputs`] into [`Report`] (checks) and renders
//! `index.html`, `report.md` and `report.json`.

mod checks;
pub mod html;
mod lbox;
mod markdown;
pub mod pipeline;
mod slump;
pub mod verdict;
mod vfunnel;

pub use checks::{checks, spearman};
pub use markdown::markdown;
pub use verdict::{CheckBand, Tolerance, Verdict};

use serde::{Deserialize, Serialize};

pub use crate::concrete::TimeCurve;

/// The fitted restraint parameters of one series.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct FitSummary {
    pub a_pa: f64,
    pub b_pa: f64,
    /// Standard errors (None where the covariance is singular).
    pub se_a_pa: Option<f64>,
    pub se_b_pa: Option<f64>,
    pub correlation: Option<f64>,
    /// The fit's verdict on identifiability, in words.
    pub identifiability: String,
    pub cost_kg: f64,
    pub evaluations: usize,
    /// The values the data were generated with / the paper's Table 2.
    pub table_a_pa: f64,
    pub table_b_pa: f64,
    /// The restraint stress at the strain limit, d_sigma = gamma_f b - gamma_f^2 a, as the
    /// multilevel fit (`calib fit`'s method) reports it; None in reports whose fits searched
    /// a and b directly (before stop 28).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub d_sigma: Option<DSigmaFit>,
}

/// The identifiable coordinate of a multilevel fit
/// ([`crate::calibrate::multilevel`]): d_sigma with its statistical and resolution error bars,
/// and the value the Table 2 (a, b) give.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct DSigmaFit {
    pub d_sigma_pa: f64,
    /// Statistical standard error, Pa.
    pub se_pa: f64,
    /// The fine answer minus the coarse one, Pa (0 for a one-level fit).
    pub resolution_pa: f64,
    /// gamma_f (the strain limit) of the mix.
    pub strain_limit: f64,
    /// gamma_f b - gamma_f^2 a at Table 2's a, b.
    pub table_d_sigma_pa: f64,
    /// The fit's levels, in order ("coarse 20.0 mm", "fine 15.0 mm"; "single" and "refine"
    /// at one level), and the points evaluated at each (cache hits included).
    pub levels: Vec<String>,
    pub level_points: Vec<usize>,
}

/// One series' V-funnel results.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct VfunnelSeries {
    pub mix: String,
    /// The data the fit used (time, mass).
    pub data: TimeCurve,
    /// What the data are (provenance line).
    pub data_source: String,
    /// With restraint at the fitted a, b, and without.
    pub b: TimeCurve,
    pub nb: TimeCurve,
    pub fill_mass_kg: f64,
    pub outflow_time_b_s: Option<f64>,
    pub outflow_time_nb_s: Option<f64>,
    pub fit: Option<FitSummary>,
    /// The ensemble's other replicas (1 to R - 1) at the fitted a, b and without restraint:
    /// the curves above are replica 0's (reports before ensembles have none).
    #[serde(default)]
    pub replicas: Vec<VfunnelRun>,
}

/// One replica of a V-funnel series ([`crate::concrete::ConcreteCase::replica`]).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct VfunnelRun {
    pub replica: u32,
    /// With restraint at the fitted a, b, and without.
    pub b: TimeCurve,
    pub nb: TimeCurve,
    pub outflow_time_b_s: Option<f64>,
    pub outflow_time_nb_s: Option<f64>,
}

impl VfunnelSeries {
    /// Every replica's run, replica 0 (the series' own curves) first.
    pub fn runs(&self) -> Vec<VfunnelRun> {
        let first = VfunnelRun {
            replica: 0,
            b: self.b.clone(),
            nb: self.nb.clone(),
            outflow_time_b_s: self.outflow_time_b_s,
            outflow_time_nb_s: self.outflow_time_nb_s,
        };
        std::iter::once(first)
            .chain(self.replicas.iter().cloned())
            .collect()
    }
}

/// One L-box pair (b and nb) of a series at a column count.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct LboxSeries {
    pub mix: String,
    pub columns: u32,
    pub fluid_particles: usize,
    pub delta_n: TimeCurve,
    /// Flow front without restraint, m beyond the gate.
    pub front_nb_m: TimeCurve,
    /// The ensemble's other replicas (1 to R - 1): the curves above are replica 0's (reports
    /// before ensembles have none).
    #[serde(default)]
    pub replicas: Vec<LboxRun>,
}

/// One replica of an L-box pair ([`crate::concrete::ConcreteCase::replica`]; the b and nb
/// runs of a replica share its seed, and so does replica r of every series).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct LboxRun {
    pub replica: u32,
    pub delta_n: TimeCurve,
    /// Flow front without restraint, m beyond the gate.
    pub front_nb_m: TimeCurve,
}

impl LboxSeries {
    /// Every replica's run, replica 0 (the series' own curves) first.
    pub fn runs(&self) -> Vec<LboxRun> {
        let first = LboxRun {
            replica: 0,
            delta_n: self.delta_n.clone(),
            front_nb_m: self.front_nb_m.clone(),
        };
        std::iter::once(first)
            .chain(self.replicas.iter().cloned())
            .collect()
    }
}

/// One series' slump flow (`concrete::slump`) with the shipped VGM parameters; no restraint:
/// the test has no opening.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct SlumpSeries {
    pub mix: String,
    /// Particle spacing, m.
    pub dx_m: f64,
    pub fluid_particles: usize,
    /// The spread diameter over time, m.
    pub spread_m: TimeCurve,
    /// Time to a 500 mm spread, s (None: not reached).
    pub t500_s: Option<f64>,
    /// The spread at the run's end, m.
    pub final_spread_m: f64,
    /// Whether the spread came to rest (else it was still moving at the end time).
    pub at_rest: bool,
    /// Table 1's slump flow of the mix, m.
    pub table_slump_flow_m: Option<f64>,
}

/// Max Delta N over theta_f (x) and phi (y).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct HeatMap {
    pub mix: String,
    pub theta_f_rad: Vec<f64>,
    pub phi_rad: Vec<f64>,
    /// max_delta_n[i][j] at theta_f[i], phi[j] (replica 0); None for a failed case.
    pub max_delta_n: Vec<Vec<Option<f64>>>,
    /// The same grid of the ensemble's other replicas, 1 to R - 1 in order (reports before
    /// ensembles have none).
    #[serde(default)]
    pub replicas: Vec<Vec<Vec<Option<f64>>>>,
}

impl HeatMap {
    /// Every replica's grid, replica 0 first.
    pub fn grids(&self) -> Vec<&Vec<Vec<Option<f64>>>> {
        std::iter::once(&self.max_delta_n)
            .chain(&self.replicas)
            .collect()
    }

    /// The mean over the replicas of each cell (None where no replica has a value).
    pub fn mean_grid(&self) -> Vec<Vec<Option<f64>>> {
        let grids = self.grids();
        (0..self.max_delta_n.len())
            .map(|i| {
                (0..self.max_delta_n[i].len())
                    .map(|j| {
                        let v: Vec<f64> = grids
                            .iter()
                            .filter_map(|g| g.get(i).and_then(|c| c.get(j)).copied().flatten())
                            .collect();
                        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
                    })
                    .collect()
            })
            .collect()
    }
}

/// Wall time of one stage.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Stage {
    pub name: String,
    pub wall_s: f64,
    /// "computed", "cached" or "failed: ..."
    pub status: String,
}

/// Everything a report is made from.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct ReportInputs {
    pub profile: String,
    pub dx_m: f64,
    pub vfunnel: Vec<VfunnelSeries>,
    pub lbox: Vec<LboxSeries>,
    pub heat_map: Option<HeatMap>,
    pub stages: Vec<Stage>,
    /// V-funnel ladders of both series, restraint on (reports before it have none).
    #[serde(default)]
    pub convergence: Vec<crate::converge::ConvergeReport>,
    /// The slump flow of both series (reports before it have none).
    #[serde(default)]
    pub slump: Vec<SlumpSeries>,
}

/// One claim of the paper, checked ([`verdict`] has the rules).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(from = "CheckRecord")]
pub struct Check {
    /// Stable identifier (the nightly comparison matches on it).
    pub id: String,
    /// The claim, in words.
    pub claim: String,
    /// The measured value (None if the stage behind it failed).
    pub measured: Option<f64>,
    pub unit: String,
    /// The paper's value or statement.
    pub paper: String,
    /// What counts as reproduced.
    pub tolerance: String,
    /// `verdict` is pass (what reports before verdicts had).
    pub pass: bool,
    /// How far `measured` may move between runs before the nightly flags it (absolute).
    pub drift: f64,
    /// Pass, fail or not resolved.
    pub verdict: Verdict,
    /// For a check computed from an ensemble (None: a single value): the band the verdict
    /// read, of the quantity, or for an ordering the interval of A - B its two bands allow.
    /// `measured` is then the ensemble mean (of A - B for an ordering).
    pub band: Option<CheckBand>,
    /// An ordering's two bands, A then B (the claim is A > B); empty otherwise.
    pub sides: Vec<CheckBand>,
}

/// A check as report.json holds it: reports before verdicts have no `verdict` (it is then
/// pass or fail as `pass` says), `band` or `sides`.
#[derive(Deserialize)]
struct CheckRecord {
    id: String,
    claim: String,
    measured: Option<f64>,
    unit: String,
    paper: String,
    tolerance: String,
    pass: bool,
    drift: f64,
    #[serde(default)]
    verdict: Option<Verdict>,
    #[serde(default)]
    band: Option<CheckBand>,
    #[serde(default)]
    sides: Vec<CheckBand>,
}

impl From<CheckRecord> for Check {
    fn from(c: CheckRecord) -> Check {
        Check {
            verdict: c.verdict.unwrap_or(Verdict::of_pass(c.pass)),
            id: c.id,
            claim: c.claim,
            measured: c.measured,
            unit: c.unit,
            paper: c.paper,
            tolerance: c.tolerance,
            pass: c.pass,
            drift: c.drift,
            band: c.band,
            sides: c.sides,
        }
    }
}

/// How many checks reproduce the paper, fail and are not resolved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Counts {
    pub reproduced: usize,
    pub failed: usize,
    pub not_resolved: usize,
}

impl Counts {
    pub fn of(checks: &[Check]) -> Counts {
        let n = |v: Verdict| checks.iter().filter(|c| c.verdict == v).count();
        Counts {
            reproduced: n(Verdict::Pass),
            failed: n(Verdict::Fail),
            not_resolved: n(Verdict::NotResolved),
        }
    }

    /// `R reproduced / F failed / U not resolved (of N checks)`.
    pub fn text(&self) -> String {
        format!(
            "{} reproduced / {} failed / {} not resolved (of {} checks)",
            self.reproduced,
            self.failed,
            self.not_resolved,
            self.reproduced + self.failed + self.not_resolved
        )
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Provenance {
    /// Version, commit, date, machine, threads.
    #[serde(flatten)]
    pub made: crate::output::Stamp,
    pub profile: String,
    pub total_wall_s: f64,
}

/// The report: checks, inputs (the plotted data) and provenance.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Report {
    pub provenance: Provenance,
    pub checks: Vec<Check>,
    pub inputs: ReportInputs,
}

/// A regression of the current report against the reference.
#[derive(Clone, Debug, PartialEq)]
pub struct Regression {
    pub id: String,
    pub what: String,
}

/// Whether two reports can be compared: the same profile (the message names `reference_file`).
pub fn comparable(
    current: &Report,
    reference: &Report,
    reference_file: &str,
) -> Result<(), String> {
    if reference.provenance.profile != current.provenance.profile {
        return Err(format!(
            "{reference_file}: the reference is a {} report, the current one {}: compare like \
             with like",
            reference.provenance.profile, current.provenance.profile
        ));
    }
    Ok(())
}

/// `calib report --compare`'s verdict on `current` against `reference` (read from
/// `reference_file`): the number of regressions and the lines that name them (or say there are
/// none); an error where the two cannot be compared ([`comparable`]).
pub fn comparison(
    current: &Report,
    reference: &Report,
    reference_file: &str,
) -> Result<(usize, Vec<String>), String> {
    comparable(current, reference, reference_file)?;
    let regs = compare(current, reference);
    if regs.is_empty() {
        return Ok((0, vec!["no regression against the reference".into()]));
    }
    let mut lines = vec![format!(
        "{} regression(s) against {reference_file}:",
        regs.len()
    )];
    lines.extend(regs.iter().map(|g| format!("  {}: {}", g.id, g.what)));
    Ok((regs.len(), lines))
}

/// Checks that passed in `reference` and fail or are not resolved now, checks that
/// disappeared or lost their value, and measured values that moved by more than the check's
/// drift.
pub fn compare(current: &Report, reference: &Report) -> Vec<Regression> {
    let mut out = Vec::new();
    for r in &reference.checks {
        let Some(c) = current.checks.iter().find(|c| c.id == r.id) else {
            out.push(Regression {
                id: r.id.clone(),
                what: "check missing from the current report".into(),
            });
            continue;
        };
        if r.verdict == Verdict::Pass && c.verdict != Verdict::Pass {
            out.push(Regression {
                id: r.id.clone(),
                what: format!(
                    "passed in the reference ({}), {} now ({}{})",
                    fmt_opt(r.measured),
                    if c.verdict == Verdict::Fail {
                        "fails"
                    } else {
                        "is not resolved"
                    },
                    fmt_opt(c.measured),
                    c.band
                        .map_or_else(String::new, |b| format!(", band {}", b.text()))
                ),
            });
        }
        match (r.measured, c.measured) {
            (Some(a), Some(b)) if (a - b).abs() > r.drift => out.push(Regression {
                id: r.id.clone(),
                what: format!(
                    "moved from {a:.4} to {b:.4} {} (more than {} allowed)",
                    r.unit, r.drift
                ),
            }),
            (Some(a), None) => out.push(Regression {
                id: r.id.clone(),
                what: format!("had the value {a:.4}, has none now"),
            }),
            _ => {}
        }
    }
    out
}

pub fn fmt_opt(v: Option<f64>) -> String {
    v.map_or_else(|| "no value".into(), |v| format!("{v:.4}"))
}

/// A check's band for the tables: `[lo, hi] (n = R)`, for an ordering each side's band
/// (`A [..] > B [..]`), `-` for a check without an ensemble.
pub fn band_cell(c: &Check) -> String {
    match (&c.band, c.sides.as_slice()) {
        (Some(_), [a, b]) => format!("A {} > B {}", a.text(), b.text()),
        (Some(b), _) => b.text(),
        (None, _) => "-".into(),
    }
}

#[cfg(test)]
mod tests;
