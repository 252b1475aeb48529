//! The reproduction report: the paper's claims (spec section 7) as checks with measured values,
//! plots, provenance; and the nightly comparison with an accepted reference.
//!
//! [`pipeline`] runs the stages that produce the inputs (fits, studies, ladders: calibrate,
//! sweep and converge); this module turns [`ReportInputs`] into [`Report`] (checks) and renders
//! `index.html`, `report.md` and `report.json`.

pub mod html;
pub mod pipeline;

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
}

/// Max Delta N over theta_f (x) and phi (y).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct HeatMap {
    pub mix: String,
    pub theta_f_rad: Vec<f64>,
    pub phi_rad: Vec<f64>,
    /// max_delta_n[i][j] at theta_f[i], phi[j]; None for a failed case.
    pub max_delta_n: Vec<Vec<Option<f64>>>,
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
}

/// One claim of the paper, checked.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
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
    pub pass: bool,
    /// How far `measured` may move between runs before the nightly flags it (absolute).
    pub drift: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Provenance {
    pub calib_version: String,
    pub git_commit: String,
    pub date_utc: String,
    pub machine: String,
    pub threads: usize,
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

#[allow(clippy::too_many_arguments)] // one row of the checks table
fn check(
    id: &str,
    claim: &str,
    measured: Option<f64>,
    unit: &str,
    paper: &str,
    tolerance: &str,
    pass: impl FnOnce(f64) -> bool,
    drift: f64,
) -> Check {
    Check {
        id: id.into(),
        claim: claim.into(),
        measured,
        unit: unit.into(),
        paper: paper.into(),
        tolerance: tolerance.into(),
        pass: measured.is_some_and(|m| m.is_finite() && pass(m)),
        drift,
    }
}

/// RMS of (curve - data) at the data's times, as a fraction of `scale`.
fn rms_rel(curve: &TimeCurve, data: &TimeCurve, scale: f64) -> Option<f64> {
    if data.time_s.is_empty() || curve.time_s.is_empty() || !(scale > 0.0) {
        return None;
    }
    let s: f64 = data
        .time_s
        .iter()
        .zip(&data.value)
        .map(|(&t, &m)| (curve.at(t) - m).powi(2))
        .sum();
    Some((s / data.time_s.len() as f64).sqrt() / scale)
}

/// Mean of (curve - data) at the data's times over `scale` (> 0: the curve runs ahead).
fn mean_rel(curve: &TimeCurve, data: &TimeCurve, scale: f64) -> Option<f64> {
    if data.time_s.is_empty() || curve.time_s.is_empty() || !(scale > 0.0) {
        return None;
    }
    let s: f64 = data
        .time_s
        .iter()
        .zip(&data.value)
        .map(|(&t, &m)| curve.at(t) - m)
        .sum();
    Some(s / data.time_s.len() as f64 / scale)
}

fn max_of(c: &TimeCurve) -> Option<(f64, f64)> {
    c.time_s
        .iter()
        .zip(&c.value)
        .fold(None, |acc: Option<(f64, f64)>, (&t, &v)| match acc {
            Some((m, _)) if m >= v => acc,
            _ => Some((v, t)),
        })
}

/// The paper's L-box particle count: Delta N scales with the number of particles.
pub use crate::concrete::PAPER_LBOX_PARTICLES;

/// The checks of spec section 7 on `inp`.
pub fn checks(inp: &ReportInputs) -> Vec<Check> {
    let mut out = Vec::new();
    let vf = |m: &str| inp.vfunnel.iter().find(|s| s.mix == m);
    let lb = |m: &str, c: u32| inp.lbox.iter().find(|s| s.mix == m && s.columns == c);
    if let Some(s) = vf("series1") {
        let worst = rms_rel(&s.b, &s.data, s.fill_mass_kg)
            .zip(rms_rel(&s.nb, &s.data, s.fill_mass_kg))
            .map(|(a, b)| a.max(b));
        out.push(check(
            "vfunnel.series1.b_and_nb_close",
            "V-funnel series 1: with and without restraint both close to the measured curve",
            worst.map(|w| 100.0 * w),
            "% of the sample mass (worst RMS)",
            "both close to the experiment (Fig. 9)",
            "<= 5 %",
            |m| m <= 5.0,
            1.0,
        ));
        out.push(check(
            "vfunnel.series1.outflow_time",
            "V-funnel series 1 total outflow time (with restraint; the run's end if it has not \
             emptied by then)",
            s.outflow_time_b_s.or_else(|| s.b.time_s.last().copied()),
            "s",
            "about 4.0 s (measured)",
            "4.0 +- 1.0 s",
            |m| (m - 4.0).abs() <= 1.0,
            0.3,
        ));
    }
    if let Some(s) = vf("series2") {
        out.push(check(
            "vfunnel.series2.b_agrees",
            "V-funnel series 2: with restraint agrees with the measured curve",
            rms_rel(&s.b, &s.data, s.fill_mass_kg).map(|v| 100.0 * v),
            "% of the sample mass (RMS)",
            "b agrees with the experiment (Fig. 9)",
            "<= 5 %",
            |m| m <= 5.0,
            1.0,
        ));
        out.push(check(
            "vfunnel.series2.nb_faster",
            "V-funnel series 2: without restraint flows out faster than measured",
            mean_rel(&s.nb, &s.data, s.fill_mass_kg).map(|v| 100.0 * v),
            "% of the sample mass (mean excess of nb over the data)",
            "nb flows out faster than the experiment (Fig. 9)",
            "> 0 %",
            |m| m > 0.0,
            1.0,
        ));
    }
    if let (Some(a), Some(b)) = (vf("series1"), vf("series2")) {
        out.push(check(
            "vfunnel.series1_faster",
            "Series 1 empties faster than series 2 (with restraint)",
            a.outflow_time_b_s
                .or_else(|| a.b.time_s.last().copied())
                .zip(b.outflow_time_b_s.or_else(|| b.b.time_s.last().copied()))
                .map(|(x, y)| y - x),
            "s (series 2 minus series 1 outflow time)",
            "series 2 is slower",
            "> 0 s",
            |m| m > 0.0,
            0.3,
        ));
    }
    for s in &inp.vfunnel {
        if let Some(f) = &s.fit {
            for (p, v, se, table) in [
                ("a", f.a_pa, f.se_a_pa, f.table_a_pa),
                ("b", f.b_pa, f.se_b_pa, f.table_b_pa),
            ] {
                // a value the data do not determine reproduces nothing, however wide its SE
                let determined = se.is_some_and(|e| e <= 0.25 * table.abs());
                let tol = (2.0 * se.unwrap_or(0.0)).max(0.10 * table.abs());
                out.push(check(
                    &format!("fit.{}.{p}", s.mix),
                    &format!(
                        "Fitted {p} of {} against Table 2 (SE {})",
                        s.mix,
                        se.map_or_else(|| "none".to_string(), |e| format!("{e:.3e} Pa"))
                    ),
                    Some(v),
                    "Pa",
                    &format!("{table} Pa (Table 2, fitted by hand)"),
                    &format!(
                        "within max(2 SE, 10 %) = {tol:.3e} Pa, and determined: SE <= 25 % of it"
                    ),
                    |m| determined && (m - table).abs() <= tol,
                    0.05 * table.abs(),
                ));
            }
        }
    }
    let scale = |s: &LboxSeries| PAPER_LBOX_PARTICLES / s.fluid_particles.max(1) as f64;
    if let Some(s2) = lb("series2", 2) {
        out.push(check(
            "lbox.series2.c2.max_delta_n",
            "L-box series 2, 2 columns: max Delta N (scaled to the paper's 12,980 particles)",
            max_of(&s2.delta_n).map(|(m, _)| m * scale(s2)),
            "particles",
            "up to about 50 (Fig. 15)",
            "25 to 100",
            |m| (25.0..=100.0).contains(&m),
            10.0,
        ));
    }
    if let Some(s3) = lb("series2", 3) {
        let early = s3.time_s_before(0.6).map(|k| {
            s3.delta_n.value[..k]
                .iter()
                .fold(0.0f64, |a, &v| a.max(v.abs()))
        });
        out.push(check(
            "lbox.series2.c3.zero_before_0.6s",
            "L-box series 2, 3 columns: Delta N zero before about 0.6 s",
            early,
            "particles (max |Delta N| before 0.6 s)",
            "zero before about 0.6 s (Fig. 15)",
            "0",
            |m| m == 0.0,
            1.0,
        ));
    }
    if let (Some(s2), Some(s3)) = (lb("series2", 2), lb("series2", 3)) {
        // crossing: the first time after 1.0 s from which 3 columns stay above 2 columns
        let t = &s3.delta_n.time_s;
        let above: Vec<bool> = t
            .iter()
            .map(|&x| s3.delta_n.at(x) * scale(s3) > s2.delta_n.at(x) * scale(s2))
            .collect();
        let cross = (0..t.len())
            .filter(|&k| t[k] >= 1.0)
            .find(|&k| above[k..].iter().all(|&a| a))
            .map(|k| t[k])
            .or_else(|| t.last().copied());
        out.push(check(
            "lbox.series2.crossing_time",
            "L-box series 2: the time after 1.0 s from which the 3-column Delta N stays above the \
             2-column curve (the run's end if it never does)",
            cross,
            "s",
            "below after 1.0 s, above after about 1.8 s (Fig. 15)",
            "1.4 to 2.2 s",
            |m| (1.4..=2.2).contains(&m),
            0.3,
        ));
        let end2 = s2.delta_n.value.last().copied().unwrap_or(0.0) * scale(s2);
        let end3 = s3.delta_n.value.last().copied().unwrap_or(0.0) * scale(s3);
        out.push(check(
            "lbox.series2.final_ratio",
            "L-box series 2: final Delta N, 3 columns over 2 columns (the 2-column value floored \
             at 1 particle)",
            Some(end3 / end2.max(1.0)),
            "-",
            "about 4 (Fig. 15)",
            "2 to 8",
            |m| (2.0..=8.0).contains(&m),
            1.0,
        ));
    }
    if let (Some(s1), Some(s2)) = (lb("series1", 2), lb("series2", 2)) {
        let m1 = max_of(&s1.delta_n).map(|v| v.0 * scale(s1));
        let m2 = max_of(&s2.delta_n).map(|v| v.0 * scale(s2));
        out.push(check(
            "lbox.series1.small",
            "L-box, 2 columns: series 1's max Delta N is smaller than series 2's",
            m1.zip(m2).map(|(a, b)| b - a),
            "particles (series 2 minus series 1, scaled)",
            "series 1 small (Fig. 14)",
            "> 0",
            |m| m > 0.0,
            10.0,
        ));
        let d1 = s1.front_nb_m.at(0.5);
        let d2 = s2.front_nb_m.at(0.6);
        out.push(check(
            "lbox.flow_distance",
            "Flow distance of series 1 at 0.5 s over that of series 2 at 0.6 s",
            (d2 > 0.0).then(|| d1 / d2),
            "-",
            "about equal (Sec. 5)",
            "0.8 to 1.25",
            |m| (0.8..=1.25).contains(&m),
            0.1,
        ));
    }
    if let Some(h) = &inp.heat_map {
        // the restraint matters more at larger theta_f and phi: rank correlation of max dN
        // with theta_f + phi over the grid
        let mut pts = Vec::new();
        for (i, &th) in h.theta_f_rad.iter().enumerate() {
            for (j, &ph) in h.phi_rad.iter().enumerate() {
                if let Some(Some(v)) = h.max_delta_n.get(i).and_then(|c| c.get(j)) {
                    pts.push((th + ph, *v));
                }
            }
        }
        out.push(check(
            "theta_phi.trend",
            "Max Delta N grows with the contact and friction angles (theta_f + phi; 0 when max \
             Delta N does not vary over the grid)",
            (pts.len() >= 3).then(|| spearman(&pts).unwrap_or(0.0)),
            "- (Spearman rank correlation)",
            "considerable effect at larger theta_f and phi (abstract)",
            "> 0",
            |m| m > 0.0,
            0.3,
        ));
    }
    out
}

impl LboxSeries {
    /// The number of samples strictly before `t` (None if there are none).
    fn time_s_before(&self, t: f64) -> Option<usize> {
        let k = self
            .delta_n
            .time_s
            .iter()
            .take_while(|&&x| x < t - 1e-9)
            .count();
        (k > 0).then_some(k)
    }
}

fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut k = 0;
    while k < idx.len() {
        let mut e = k;
        while e + 1 < idx.len() && v[idx[e + 1]] == v[idx[k]] {
            e += 1;
        }
        let avg = 0.5 * (k + e) as f64;
        for &i in &idx[k..=e] {
            r[i] = avg;
        }
        k = e + 1;
    }
    r
}

/// Spearman rank correlation of (x, y); None with fewer than 3 points or no spread.
pub fn spearman(p: &[(f64, f64)]) -> Option<f64> {
    if p.len() < 3 {
        return None;
    }
    let rx = ranks(&p.iter().map(|q| q.0).collect::<Vec<_>>());
    let ry = ranks(&p.iter().map(|q| q.1).collect::<Vec<_>>());
    let n = p.len() as f64;
    let (mx, my) = (rx.iter().sum::<f64>() / n, ry.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for k in 0..p.len() {
        let (a, b) = (rx[k] - mx, ry[k] - my);
        sxy += a * b;
        sxx += a * a;
        syy += b * b;
    }
    (sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
}

/// A regression of the current report against the reference.
#[derive(Clone, Debug, PartialEq)]
pub struct Regression {
    pub id: String,
    pub what: String,
}

/// Checks that passed in `reference` and fail now, checks that disappeared or lost their
/// value, and measured values that moved by more than the check's drift.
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
        if r.pass && !c.pass {
            out.push(Regression {
                id: r.id.clone(),
                what: format!(
                    "passed in the reference ({}), fails now ({})",
                    fmt_opt(r.measured),
                    fmt_opt(c.measured)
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

/// report.md: the checks table and provenance.
pub fn markdown(r: &Report) -> String {
    let p = &r.provenance;
    let mut s = format!(
        "# calib reproduction report ({} profile)\n\ncalib {} (commit {}), {}, {} on {} threads, \
         {:.0} s in all.\n\n",
        p.profile, p.calib_version, p.git_commit, p.date_utc, p.machine, p.threads, p.total_wall_s
    );
    let passed = r.checks.iter().filter(|c| c.pass).count();
    s += &format!(
        "{passed} of {} checks reproduce the paper.\n\n| check | measured | paper | tolerance | result |\n|---|---|---|---|---|\n",
        r.checks.len()
    );
    for c in &r.checks {
        s += &format!(
            "| {} | {} {} | {} | {} | {} |\n",
            c.claim,
            fmt_opt(c.measured),
            c.unit,
            c.paper,
            c.tolerance,
            if c.pass { "pass" } else { "FAIL" }
        );
    }
    for c in &r.inputs.convergence {
        s += &format!(
            "\n## V-funnel convergence, {} (restraint on; spacings {} m)\n\n",
            c.mix,
            c.ladder_m
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
        s += &crate::converge::output::markdown_table(c);
    }
    if !r.inputs.convergence.is_empty() {
        s += &format!("\n{}\n", crate::converge::rules());
    }
    s += "\n## Stages\n\n| stage | wall [s] | status |\n|---|---|---|\n";
    for st in &r.inputs.stages {
        s += &format!("| {} | {:.1} | {} |\n", st.name, st.wall_s, st.status);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(f: impl Fn(f64) -> f64) -> TimeCurve {
        let t: Vec<f64> = (0..31).map(|k| 0.1 * k as f64).collect();
        TimeCurve {
            value: t.iter().map(|&x| f(x)).collect(),
            time_s: t,
        }
    }

    fn inputs() -> ReportInputs {
        let lin = |rate: f64| curve(move |t| (rate * t).min(20.0));
        ReportInputs {
            profile: "test".into(),
            dx_m: 0.02,
            vfunnel: vec![
                VfunnelSeries {
                    mix: "series1".into(),
                    data: lin(5.0),
                    b: lin(5.0),
                    nb: lin(5.1),
                    fill_mass_kg: 20.0,
                    outflow_time_b_s: Some(4.0),
                    outflow_time_nb_s: Some(3.9),
                    ..Default::default()
                },
                VfunnelSeries {
                    mix: "series2".into(),
                    data: lin(4.0),
                    b: lin(4.0),
                    nb: lin(4.5),
                    fill_mass_kg: 20.0,
                    outflow_time_b_s: Some(5.0),
                    outflow_time_nb_s: Some(4.4),
                    ..Default::default()
                },
            ],
            lbox: vec![
                LboxSeries {
                    mix: "series2".into(),
                    columns: 2,
                    fluid_particles: 12_980,
                    delta_n: curve(|t| if t < 2.0 { 20.0 * t } else { 40.0 }),
                    front_nb_m: curve(|t| 0.5 * t),
                },
                LboxSeries {
                    mix: "series2".into(),
                    columns: 3,
                    fluid_particles: 12_980,
                    delta_n: curve(|t| {
                        if t < 0.6 {
                            0.0
                        } else if t < 1.75 {
                            5.0 * (t - 0.6)
                        } else {
                            100.0
                        }
                    }),
                    front_nb_m: curve(|t| 0.4 * t),
                },
            ],
            heat_map: None,
            stages: vec![],
            convergence: vec![],
        }
    }

    #[test]
    fn checks_on_synthetic_inputs() {
        let c = checks(&inputs());
        let get = |id: &str| c.iter().find(|c| c.id == id).unwrap();
        assert!(get("vfunnel.series1.b_and_nb_close").pass);
        assert!(get("vfunnel.series2.nb_faster").pass);
        assert!(get("vfunnel.series1_faster").pass);
        assert_eq!(get("lbox.series2.c2.max_delta_n").measured, Some(40.0));
        assert!(get("lbox.series2.c3.zero_before_0.6s").pass);
        // 3 columns below 2 until 1.75 s, then 100 against at most 40: the sample at 1.8 s
        let x = get("lbox.series2.crossing_time").measured.unwrap();
        assert!((x - 1.8).abs() < 1e-9, "{x}");
        assert!(get("lbox.series2.crossing_time").pass);
        let r = get("lbox.series2.final_ratio").measured.unwrap();
        assert!((r - 2.5).abs() < 1e-9);
    }

    #[test]
    fn comparison_flags_regressions_only() {
        let prov = Provenance {
            calib_version: "0".into(),
            git_commit: "x".into(),
            date_utc: "d".into(),
            machine: "m".into(),
            threads: 2,
            profile: "test".into(),
            total_wall_s: 1.0,
        };
        let inp = inputs();
        let r = Report {
            provenance: prov,
            checks: checks(&inp),
            inputs: inp,
        };
        assert!(compare(&r, &r).is_empty());
        let mut bad = r.clone();
        let k = bad
            .checks
            .iter()
            .position(|c| c.id == "vfunnel.series1_faster")
            .unwrap();
        bad.checks[k].pass = false;
        let reg = compare(&bad, &r);
        assert_eq!(reg.len(), 1, "{reg:?}");
        let mut moved = r.clone();
        moved.checks[0].measured = moved.checks[0].measured.map(|v| v + 10.0);
        assert!(!compare(&moved, &r).is_empty());
    }

    #[test]
    fn spearman_basics() {
        assert_eq!(spearman(&[(1.0, 2.0), (2.0, 3.0), (3.0, 9.0)]), Some(1.0));
        assert_eq!(spearman(&[(1.0, 3.0), (2.0, 2.0), (3.0, 1.0)]), Some(-1.0));
        assert_eq!(spearman(&[(1.0, 1.0), (2.0, 1.0)]), None);
    }
}
