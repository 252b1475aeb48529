//! The paper's claims (spec section 7) as checks of the measured [`ReportInputs`]: each with
//! the measured value, the paper's, the tolerance, the verdict and, where the inputs hold an
//! ensemble, the band.
//!
//! An ensemble check computes its quantity on each replica (a replica's Delta N curve, its
//! outflow time, its RMS misfit) and takes the band of those values ([`CheckBand::of`]); a
//! quantity of two series or two cases pairs replica r with replica r (they share seed r).
//! So the max Delta N claim reads the band of the replicas' own maxima, the expected maximum
//! of one run such as the paper's, not the maximum of the mean curve that the sweep's summary
//! gives (lower where the replicas peak at different times).

use super::verdict::{ordering_verdict, value_verdict};
use super::*;

/// The words of a check (one row of the checks table) and its drift; `single`, `value` and
/// `ordering` give it a value and a verdict ([`super::verdict`] has the rules).
struct Claim {
    id: String,
    claim: String,
    unit: String,
    paper: String,
    tolerance: String,
    drift: f64,
}

impl Claim {
    fn new(
        id: impl Into<String>,
        claim: impl Into<String>,
        unit: &str,
        paper: impl Into<String>,
        tolerance: impl Into<String>,
        drift: f64,
    ) -> Claim {
        Claim {
            id: id.into(),
            claim: claim.into(),
            unit: unit.into(),
            paper: paper.into(),
            tolerance: tolerance.into(),
            drift,
        }
    }

    fn done(
        self,
        measured: Option<f64>,
        verdict: Verdict,
        band: Option<CheckBand>,
        sides: Vec<CheckBand>,
    ) -> Check {
        Check {
            id: self.id,
            claim: self.claim,
            measured,
            unit: self.unit,
            paper: self.paper,
            tolerance: self.tolerance,
            pass: verdict == Verdict::Pass,
            drift: self.drift,
            verdict,
            band,
            sides,
        }
    }

    /// A deterministic check: pass when `measured` is finite and `pass` holds on it.
    fn single(self, measured: Option<f64>, pass: impl FnOnce(f64) -> bool) -> Check {
        let v = Verdict::of_pass(measured.is_some_and(|m| m.is_finite() && pass(m)));
        self.done(measured, v, None, vec![])
    }

    /// A value claim on the replicas' values (replica 0 first): with two or more finite ones
    /// the band's verdict, measured the ensemble mean; else a single value.
    fn value(self, values: &[f64], tol: Tolerance, paper: Option<f64>) -> Check {
        match CheckBand::of(values) {
            Some(b) => {
                let v = value_verdict(&b, &tol, paper);
                self.done(Some(b.mean), v, Some(b), vec![])
            }
            None => self.single(single_value(values), |m| tol.contains(m)),
        }
    }

    /// The ordering claim A > B on the replicas' values of A and of B: with bands of both
    /// the separation verdict, measured the difference of the means; else the single values'
    /// difference (> 0 passes).
    fn ordering(self, a: &[f64], b: &[f64]) -> Check {
        match (CheckBand::of(a), CheckBand::of(b)) {
            (Some(x), Some(y)) => {
                let (v, d) = ordering_verdict(&x, &y);
                self.done(Some(d.mean), v, Some(d), vec![x, y])
            }
            _ => {
                let m = single_value(a).zip(single_value(b)).map(|(x, y)| x - y);
                self.single(m, |m| m > 0.0)
            }
        }
    }
}

/// The value of a quantity without a band: the mean of the finite values (one, where a
/// replica failed), else the first value (not finite), None without values.
fn single_value(values: &[f64]) -> Option<f64> {
    let f: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if f.is_empty() {
        values.first().copied()
    } else {
        Some(f.iter().sum::<f64>() / f.len() as f64)
    }
}

/// The mean of `f(curve - data)` at the data's times (None without points or a scale > 0).
fn mean_at_data(
    curve: &TimeCurve,
    data: &TimeCurve,
    scale: f64,
    f: impl Fn(f64) -> f64,
) -> Option<f64> {
    if data.time_s.is_empty() || curve.time_s.is_empty() || !(scale > 0.0) {
        return None;
    }
    let s: f64 = data
        .time_s
        .iter()
        .zip(&data.value)
        .map(|(&t, &m)| f(curve.at(t) - m))
        .sum();
    Some(s / data.time_s.len() as f64)
}

/// RMS of (curve - data) at the data's times, as a fraction of `scale`.
fn rms_rel(curve: &TimeCurve, data: &TimeCurve, scale: f64) -> Option<f64> {
    mean_at_data(curve, data, scale, |d| d.powi(2)).map(|m| m.sqrt() / scale)
}

/// Mean of (curve - data) at the data's times over `scale` (> 0: the curve runs ahead).
fn mean_rel(curve: &TimeCurve, data: &TimeCurve, scale: f64) -> Option<f64> {
    mean_at_data(curve, data, scale, |d| d).map(|m| m / scale)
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
    vfunnel_checks(inp, &mut out);
    fit_checks(&inp.vfunnel, &mut out);
    lbox_checks(inp, &mut out);
    if let Some(h) = &inp.heat_map {
        out.push(theta_phi_check(h));
    }
    slump_checks(&inp.slump, &mut out);
    out
}

/// The slump flows of Table 1 with the shipped VGM parameters (Table 2): a prediction calib was
/// not tuned to. Each series within 50 mm of its measured slump flow (EN 12350-8 repeats a test
/// whose two diameters differ by more than 50 mm: the test's own scatter), and series 1 wider.
/// Single runs (no ensemble).
fn slump_checks(slump: &[SlumpSeries], out: &mut Vec<Check>) {
    let sl = |m: &str| slump.iter().find(|s| s.mix == m);
    for s in slump {
        let Some(table) = s.table_slump_flow_m else {
            continue;
        };
        let table_mm = 1000.0 * table;
        let claim = Claim::new(
            format!("slump.{}.final_spread", s.mix),
            format!(
                "Slump flow of {} with the paper's VGM parameters: the final spread (at rest, \
                 else at the end time; dx = {} m)",
                s.mix, s.dx_m
            ),
            "mm",
            format!("{table_mm:.0} mm (Table 1, measured)"),
            format!("{table_mm:.0} +- 50 mm"),
            20.0,
        );
        let tol = Tolerance::around(table_mm, 50.0);
        out.push(claim.value(&[1000.0 * s.final_spread_m], tol, Some(table_mm)));
    }
    if let (Some(a), Some(b)) = (sl("series1"), sl("series2")) {
        let claim = Claim::new(
            "slump.series1_wider",
            "Series 1 spreads wider than series 2 (final spreads)",
            "mm (series 1 minus series 2)",
            "750 against 560 mm (Table 1)",
            "> 0 mm",
            20.0,
        );
        out.push(claim.ordering(&[1000.0 * a.final_spread_m], &[1000.0 * b.final_spread_m]));
    }
}

/// A V-funnel run's outflow time with restraint (the run's end if it has not emptied).
fn outflow_time_b(r: &VfunnelRun) -> Option<f64> {
    r.outflow_time_b_s.or_else(|| r.b.time_s.last().copied())
}

/// The V-funnel curves against the data: each series, then series 1 against series 2; over
/// the replicas at the fitted a, b.
fn vfunnel_checks(inp: &ReportInputs, out: &mut Vec<Check>) {
    let vf = |m: &str| inp.vfunnel.iter().find(|s| s.mix == m);
    let each = |s: &VfunnelSeries, f: &dyn Fn(&VfunnelRun) -> Option<f64>| -> Vec<f64> {
        s.runs().iter().filter_map(f).collect()
    };
    if let Some(s) = vf("series1") {
        let worst = each(s, &|r| {
            rms_rel(&r.b, &s.data, s.fill_mass_kg)
                .zip(rms_rel(&r.nb, &s.data, s.fill_mass_kg))
                .map(|(a, b)| 100.0 * a.max(b))
        });
        let claim = Claim::new(
            "vfunnel.series1.b_and_nb_close",
            "V-funnel series 1: with and without restraint both close to the measured curve",
            "% of the sample mass (worst RMS)",
            "both close to the experiment (Fig. 9)",
            "<= 5 %",
            1.0,
        );
        out.push(claim.value(&worst, Tolerance::at_most(5.0), None));
        let claim = Claim::new(
            "vfunnel.series1.outflow_time",
            "V-funnel series 1 total outflow time (with restraint; the run's end if it has not \
             emptied by then)",
            "s",
            "about 4.0 s (measured)",
            "4.0 +- 1.0 s",
            0.3,
        );
        let t = each(s, &outflow_time_b);
        out.push(claim.value(&t, Tolerance::around(4.0, 1.0), Some(4.0)));
    }
    if let Some(s) = vf("series2") {
        let claim = Claim::new(
            "vfunnel.series2.b_agrees",
            "V-funnel series 2: with restraint agrees with the measured curve",
            "% of the sample mass (RMS)",
            "b agrees with the experiment (Fig. 9)",
            "<= 5 %",
            1.0,
        );
        let rms = each(s, &|r| {
            rms_rel(&r.b, &s.data, s.fill_mass_kg).map(|v| 100.0 * v)
        });
        out.push(claim.value(&rms, Tolerance::at_most(5.0), None));
        let claim = Claim::new(
            "vfunnel.series2.nb_faster",
            "V-funnel series 2: without restraint flows out faster than measured",
            "% of the sample mass (mean excess of nb over the data)",
            "nb flows out faster than the experiment (Fig. 9)",
            "> 0 %",
            1.0,
        );
        let excess = each(s, &|r| {
            mean_rel(&r.nb, &s.data, s.fill_mass_kg).map(|v| 100.0 * v)
        });
        out.push(claim.value(&excess, Tolerance::above(0.0), None));
    }
    if let (Some(a), Some(b)) = (vf("series1"), vf("series2")) {
        let claim = Claim::new(
            "vfunnel.series1_faster",
            "Series 1 empties faster than series 2 (with restraint)",
            "s (series 2 minus series 1 outflow time)",
            "series 2 is slower",
            "> 0 s",
            0.3,
        );
        out.push(claim.ordering(&each(b, &outflow_time_b), &each(a, &outflow_time_b)));
    }
}

/// The fitted a and b of each series against Table 2 (single values with standard errors).
fn fit_checks(vfunnel: &[VfunnelSeries], out: &mut Vec<Check>) {
    for s in vfunnel {
        if let Some(f) = &s.fit {
            for (p, v, se, table) in [
                ("a", f.a_pa, f.se_a_pa, f.table_a_pa),
                ("b", f.b_pa, f.se_b_pa, f.table_b_pa),
            ] {
                // a value the data do not determine reproduces nothing, however wide its SE
                let determined = se.is_some_and(|e| e <= 0.25 * table.abs());
                let tol = (2.0 * se.unwrap_or(0.0)).max(0.10 * table.abs());
                let claim = Claim::new(
                    format!("fit.{}.{p}", s.mix),
                    format!(
                        "Fitted {p} of {} against Table 2 (SE {})",
                        s.mix,
                        se.map_or_else(|| "none".to_string(), |e| format!("{e:.3e} Pa"))
                    ),
                    "Pa",
                    format!("{table} Pa (Table 2, fitted by hand)"),
                    format!(
                        "within max(2 SE, 10 %) = {tol:.3e} Pa, and determined: SE <= 25 % of it"
                    ),
                    0.05 * table.abs(),
                );
                out.push(claim.single(Some(v), |m| determined && (m - table).abs() <= tol));
            }
            if let Some(d) = &f.d_sigma {
                out.push(d_sigma_check(&s.mix, d));
            }
        }
    }
}

/// The fitted restraint stress at the strain limit, d_sigma = gamma_f b - gamma_f^2 a (the
/// one number a V-funnel curve determines, [`crate::calibrate::multilevel`]), against Table
/// 2's a, b: within max(2 SE + |resolution|, 10 %), the interval of the fit's own error bars
/// (statistical, and the change between its two spacings) as issue 14 defines it for the
/// recovery; and determined: SE <= 25 % of it, as for a and b.
fn d_sigma_check(mix: &str, d: &DSigmaFit) -> Check {
    let table = d.table_d_sigma_pa;
    let tol = (2.0 * d.se_pa + d.resolution_pa.abs()).max(0.10 * table.abs());
    let determined = d.se_pa <= 0.25 * table.abs();
    let levels = d
        .levels
        .iter()
        .zip(&d.level_points)
        .map(|(name, n)| format!("{n} {name}"))
        .collect::<Vec<_>>()
        .join(", ");
    Claim::new(
        format!("fit.{mix}.d_sigma"),
        format!(
            "Fitted restraint stress at the strain limit of {mix}, gamma_f b - gamma_f^2 a \
             (gamma_f = {}; SE {:.1} Pa, resolution {:+.1} Pa; points: {levels})",
            d.strain_limit, d.se_pa, d.resolution_pa
        ),
        "Pa",
        format!("{table:.1} Pa (Table 2's a, b)"),
        format!(
            "within max(2 SE + |resolution|, 10 %) = {tol:.1} Pa, and determined: SE <= 25 % \
             of it"
        ),
        0.05 * table.abs(),
    )
    .single(Some(d.d_sigma_pa), |m| {
        determined && (m - table).abs() <= tol
    })
}

/// The factor that scales a series' Delta N to the paper's particle count.
fn lbox_scale(s: &LboxSeries) -> f64 {
    PAPER_LBOX_PARTICLES / s.fluid_particles.max(1) as f64
}

/// Each replica's scaled max Delta N.
fn max_delta_n(s: &LboxSeries) -> Vec<f64> {
    s.runs()
        .iter()
        .filter_map(|r| max_of(&r.delta_n).map(|(m, _)| m * lbox_scale(s)))
        .collect()
}

/// `f` of replica r of `a` and replica r of `b`, for every replica both have (in `a`'s order).
fn paired(
    a: &LboxSeries,
    b: &LboxSeries,
    f: impl Fn(&LboxRun, &LboxRun) -> Option<f64>,
) -> Vec<f64> {
    let rb = b.runs();
    a.runs()
        .iter()
        .filter_map(|x| {
            let y = rb.iter().find(|y| y.replica == x.replica)?;
            f(x, y)
        })
        .collect()
}

/// The L-box Delta N curves: series 2 at 2 and 3 columns, then series 1 against series 2;
/// over the replicas.
fn lbox_checks(inp: &ReportInputs, out: &mut Vec<Check>) {
    let lb = |m: &str, c: u32| inp.lbox.iter().find(|s| s.mix == m && s.columns == c);
    if let Some(s2) = lb("series2", 2) {
        let claim = Claim::new(
            "lbox.series2.c2.max_delta_n",
            "L-box series 2, 2 columns: max Delta N (scaled to the paper's 12,980 particles)",
            "particles",
            "up to about 50 (Fig. 15)",
            "25 to 100",
            10.0,
        );
        out.push(claim.value(
            &max_delta_n(s2),
            Tolerance::between(25.0, 100.0),
            Some(50.0),
        ));
    }
    if let Some(s3) = lb("series2", 3) {
        let early: Vec<f64> = s3
            .runs()
            .iter()
            .filter_map(|r| {
                let k = samples_before(&r.delta_n, 0.6)?;
                Some(
                    r.delta_n.value[..k]
                        .iter()
                        .fold(0.0f64, |a, &v| a.max(v.abs())),
                )
            })
            .collect();
        let claim = Claim::new(
            "lbox.series2.c3.zero_before_0.6s",
            "L-box series 2, 3 columns: Delta N zero before about 0.6 s",
            "particles (max |Delta N| before 0.6 s)",
            "zero before about 0.6 s (Fig. 15)",
            "0",
            1.0,
        );
        out.push(claim.value(&early, Tolerance::exactly(0.0), Some(0.0)));
    }
    if let (Some(s2), Some(s3)) = (lb("series2", 2), lb("series2", 3)) {
        lbox_columns_checks(s2, s3, out);
    }
    if let (Some(s1), Some(s2)) = (lb("series1", 2), lb("series2", 2)) {
        lbox_series_checks(s1, s2, out);
    }
}

/// The first time after 1.0 s from which the 3-column Delta N (`d3`, scaled by `k3`) stays
/// above the 2-column curve (`d2`, `k2`), on `d3`'s times; the last time if it never does.
fn crossing_time(d2: &TimeCurve, k2: f64, d3: &TimeCurve, k3: f64) -> Option<f64> {
    let t = &d3.time_s;
    let above: Vec<bool> = t.iter().map(|&x| d3.at(x) * k3 > d2.at(x) * k2).collect();
    (0..t.len())
        .filter(|&k| t[k] >= 1.0)
        .find(|&k| above[k..].iter().all(|&a| a))
        .map(|k| t[k])
        .or_else(|| t.last().copied())
}

/// Series 2 at 3 columns (`s3`) against 2 columns (`s2`): the crossing time and the final ratio,
/// each of replica r's pair.
fn lbox_columns_checks(s2: &LboxSeries, s3: &LboxSeries, out: &mut Vec<Check>) {
    let (k2, k3) = (lbox_scale(s2), lbox_scale(s3));
    let cross = paired(s2, s3, |a, b| crossing_time(&a.delta_n, k2, &b.delta_n, k3));
    let claim = Claim::new(
        "lbox.series2.crossing_time",
        "L-box series 2: the time after 1.0 s from which the 3-column Delta N stays above the \
         2-column curve (the run's end if it never does)",
        "s",
        "below after 1.0 s, above after about 1.8 s (Fig. 15)",
        "1.4 to 2.2 s",
        0.3,
    );
    out.push(claim.value(&cross, Tolerance::between(1.4, 2.2), Some(1.8)));
    let ratio = paired(s2, s3, |a, b| {
        let end2 = a.delta_n.value.last().copied().unwrap_or(0.0) * k2;
        let end3 = b.delta_n.value.last().copied().unwrap_or(0.0) * k3;
        Some(end3 / end2.max(1.0))
    });
    let claim = Claim::new(
        "lbox.series2.final_ratio",
        "L-box series 2: final Delta N, 3 columns over 2 columns (the 2-column value floored \
         at 1 particle)",
        "-",
        "about 4 (Fig. 15)",
        "2 to 8",
        1.0,
    );
    out.push(claim.value(&ratio, Tolerance::between(2.0, 8.0), Some(4.0)));
}

/// Series 1 against series 2 at 2 columns: max Delta N and the flow distance.
fn lbox_series_checks(s1: &LboxSeries, s2: &LboxSeries, out: &mut Vec<Check>) {
    let claim = Claim::new(
        "lbox.series1.small",
        "L-box, 2 columns: series 1's max Delta N is smaller than series 2's",
        "particles (series 2 minus series 1, scaled)",
        "series 1 small (Fig. 14)",
        "> 0",
        10.0,
    );
    out.push(claim.ordering(&max_delta_n(s2), &max_delta_n(s1)));
    let ratio = paired(s1, s2, |a, b| {
        let (d1, d2) = (a.front_nb_m.at(0.5), b.front_nb_m.at(0.6));
        (d2 > 0.0).then(|| d1 / d2)
    });
    let claim = Claim::new(
        "lbox.flow_distance",
        "Flow distance of series 1 at 0.5 s over that of series 2 at 0.6 s",
        "-",
        "about equal (Sec. 5)",
        "0.8 to 1.25",
        0.1,
    );
    out.push(claim.value(&ratio, Tolerance::between(0.8, 1.25), Some(1.0)));
}

/// The theta_f-phi study: max Delta N grows with the angles; the rank correlation of each
/// replica's grid.
fn theta_phi_check(h: &HeatMap) -> Check {
    // the restraint matters more at larger theta_f and phi: rank correlation of max dN
    // with theta_f + phi over the grid
    let trend = |g: &Vec<Vec<Option<f64>>>| {
        let mut pts = Vec::new();
        for (i, &th) in h.theta_f_rad.iter().enumerate() {
            for (j, &ph) in h.phi_rad.iter().enumerate() {
                if let Some(Some(v)) = g.get(i).and_then(|c| c.get(j)) {
                    pts.push((th + ph, *v));
                }
            }
        }
        (pts.len() >= 3).then(|| spearman(&pts).unwrap_or(0.0))
    };
    let values: Vec<f64> = h.grids().into_iter().filter_map(trend).collect();
    Claim::new(
        "theta_phi.trend",
        "Max Delta N grows with the contact and friction angles (theta_f + phi; 0 when max \
         Delta N does not vary over the grid)",
        "- (Spearman rank correlation)",
        "considerable effect at larger theta_f and phi (abstract)",
        "> 0",
        0.3,
    )
    .value(&values, Tolerance::above(0.0), None)
}

/// The number of samples of `c` strictly before `t` (None if there are none).
fn samples_before(c: &TimeCurve, t: f64) -> Option<usize> {
    let k = c.time_s.iter().take_while(|&&x| x < t - 1e-9).count();
    (k > 0).then_some(k)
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
