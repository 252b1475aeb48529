//! The report's unit tests: checks on synthetic inputs (single runs and ensembles), the
//! nightly comparison, report.json's compatibility with reports before verdicts.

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
                replicas: vec![],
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
                replicas: vec![],
            },
        ],
        heat_map: None,
        stages: vec![],
        convergence: vec![],
        slump: vec![
            SlumpSeries {
                mix: "series1".into(),
                final_spread_m: 0.71,
                table_slump_flow_m: Some(0.75),
                ..Default::default()
            },
            SlumpSeries {
                mix: "series2".into(),
                final_spread_m: 0.45,
                table_slump_flow_m: Some(0.56),
                ..Default::default()
            },
        ],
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
    // the slump flows against Table 1, within 50 mm: 710 of 750 passes, 450 of 560 fails
    let s1 = get("slump.series1.final_spread");
    assert!((s1.measured.unwrap() - 710.0).abs() < 1e-9 && s1.pass);
    let s2 = get("slump.series2.final_spread");
    assert!((s2.measured.unwrap() - 450.0).abs() < 1e-9 && !s2.pass);
    let w = get("slump.series1_wider");
    assert!((w.measured.unwrap() - 260.0).abs() < 1e-9 && w.pass);
    // single runs: pass or fail, no band
    for k in &c {
        assert!(k.band.is_none() && k.sides.is_empty(), "{}", k.id);
        assert_eq!(k.verdict, Verdict::of_pass(k.pass), "{}", k.id);
    }
}

/// The d_sigma check of a multilevel fit: within max(2 SE + |resolution|, 10 %) of Table 2's
/// gamma_f b - gamma_f^2 a passes (the resolution bar counts), beyond it fails, and so does a
/// value the data do not determine (SE above 25 % of it); a fit without d_sigma has no check.
#[test]
fn the_fitted_d_sigma_is_judged_with_both_error_bars() {
    let table = 0.55 * 1200.0 - 0.55f64.powi(2) * 1100.0; // 327.25 Pa
    let with = |d: f64, se: f64, res: f64| {
        let mut inp = inputs();
        inp.vfunnel[1].fit = Some(FitSummary {
            table_a_pa: 1100.0,
            table_b_pa: 1200.0,
            d_sigma: Some(DSigmaFit {
                d_sigma_pa: d,
                se_pa: se,
                resolution_pa: res,
                strain_limit: 0.55,
                table_d_sigma_pa: table,
                levels: vec!["coarse 20.0 mm".into(), "fine 15.0 mm".into()],
                level_points: vec![12, 5],
            }),
            ..Default::default()
        });
        let c = checks(&inp);
        let k = c.iter().find(|c| c.id == "fit.series2.d_sigma").cloned();
        assert!(c.iter().all(|c| c.id != "fit.series1.d_sigma"));
        k.unwrap()
    };
    // 2 x 20 + 30 = 70 Pa > 10 % (32.7 Pa): 390 is 62.75 Pa off, passes; 400 (72.75) fails
    assert!(with(390.0, 20.0, -30.0).pass);
    assert!(!with(400.0, 20.0, -30.0).pass);
    // without the resolution bar the 10 % floor: 355 (27.75 off) passes, 365 (37.75) fails
    assert!(with(355.0, 5.0, 0.0).pass);
    assert!(!with(365.0, 5.0, 0.0).pass);
    // undetermined: SE 90 Pa > 25 % of 327.25, even at the right value
    let u = with(327.25, 90.0, 0.0);
    assert!(!u.pass && u.verdict == Verdict::Fail && u.band.is_none());
    assert_eq!(u.measured, Some(327.25));
}

/// A Delta N curve rising at 20 particles/s to `max` (reached at max/20 s).
fn rise_to(max: f64) -> TimeCurve {
    curve(move |t| (20.0 * t).min(max))
}

/// The synthetic inputs as ensembles of 3: replica 0 as before, replicas 1 and 2 beside it,
/// and series 1 at 2 columns; a theta_f x phi grid whose two replicas disagree.
fn ensemble_inputs() -> ReportInputs {
    let mut inp = inputs();
    let lin = |rate: f64| curve(move |t| (rate * t).min(20.0));
    for (s, times) in inp.vfunnel.iter_mut().zip([[4.2, 3.8], [5.1, 4.9]]) {
        s.replicas = (1..=2)
            .map(|r| VfunnelRun {
                replica: r,
                b: s.b.clone(),
                nb: lin(if s.mix == "series2" { 4.4 } else { 5.1 }),
                outflow_time_b_s: Some(times[r as usize - 1]),
                outflow_time_nb_s: None,
            })
            .collect();
    }
    let run = |replica: u32, delta_n: TimeCurve, front: f64| LboxRun {
        replica,
        delta_n,
        front_nb_m: curve(move |t| front * t),
    };
    // 2 columns: maxima 40 (replica 0), 44, 36
    inp.lbox[0].replicas = vec![run(1, rise_to(44.0), 0.5), run(2, rise_to(36.0), 0.5)];
    // 3 columns: replica 1 has 2 particles before 0.6 s
    let c3 = inp.lbox[1].delta_n.clone();
    let mut early = c3.clone();
    early.value[3] = 2.0;
    inp.lbox[1].replicas = vec![run(1, early, 0.4), run(2, c3, 0.4)];
    // series 1: maxima 5, 4, 6; its front at 0.5 s as far as series 2's at 0.6 s
    inp.lbox.push(LboxSeries {
        mix: "series1".into(),
        columns: 2,
        fluid_particles: 12_980,
        delta_n: rise_to(5.0),
        front_nb_m: curve(|t| 0.6 * t),
        replicas: vec![run(1, rise_to(4.0), 0.6), run(2, rise_to(6.0), 0.6)],
    });
    inp.heat_map = Some(HeatMap {
        mix: "series2".into(),
        theta_f_rad: vec![0.22, 0.32],
        phi_rad: vec![0.15, 0.25],
        max_delta_n: vec![vec![Some(1.0), Some(2.0)], vec![Some(3.0), Some(4.0)]],
        replicas: vec![vec![vec![Some(4.0), Some(3.0)], vec![Some(2.0), Some(1.0)]]],
    });
    inp
}

#[test]
fn ensemble_checks_read_the_bands() {
    let c = checks(&ensemble_inputs());
    let get = |id: &str| c.iter().find(|c| c.id == id).unwrap();
    let t2 = 4.302652730; // t_{0.975, 2}
    let half = |sd: f64| t2 * sd / 3f64.sqrt();
    // 40, 44, 36: mean 40, sd 4, the band within 25 to 100
    let m = get("lbox.series2.c2.max_delta_n");
    let b = m.band.unwrap();
    assert_eq!(
        (b.n, m.measured, b.mean, b.sd),
        (3, Some(40.0), 40.0, Some(4.0))
    );
    assert!((b.hi - 40.0 - half(4.0)).abs() < 1e-9, "{b:?}");
    assert_eq!((m.verdict, m.pass), (Verdict::Pass, true));
    // 0, 2, 0 before 0.6 s: the band holds 0 but is wider than "0"
    let z = get("lbox.series2.c3.zero_before_0.6s");
    assert_eq!((z.verdict, z.pass), (Verdict::NotResolved, false));
    assert!(z.band.unwrap().lo < 0.0 && z.band.unwrap().hi > 2.0);
    // every pair crosses at 1.8 s: a band of zero width inside 1.4 to 2.2
    let x = get("lbox.series2.crossing_time");
    let b = x.band.unwrap();
    assert!(
        (b.lo - 1.8).abs() < 1e-9 && (b.hi - 1.8).abs() < 1e-9,
        "{b:?}"
    );
    assert_eq!(x.verdict, Verdict::Pass);
    // 100 / 40, 100 / 44, 100 / 36: the band straddles 2 and misses 4
    let r = get("lbox.series2.final_ratio");
    let b = r.band.unwrap();
    assert!(b.lo < 2.0 && b.hi > 2.0 && b.hi < 4.0, "{b:?}");
    assert_eq!(r.verdict, Verdict::NotResolved);
    // series 2 [30.1, 49.9] above series 1 [2.5, 7.5]: separated
    let o = get("lbox.series1.small");
    assert_eq!(o.verdict, Verdict::Pass);
    let (d, [a, s1]) = (o.band.unwrap(), [o.sides[0], o.sides[1]]);
    assert_eq!((a.mean, s1.mean, o.measured), (40.0, 5.0, Some(35.0)));
    assert!((d.lo - (a.lo - s1.hi)).abs() < 1e-12 && d.lo > 0.0, "{d:?}");
    let f = get("lbox.flow_distance");
    assert_eq!((f.verdict, f.band.map(|b| b.n)), (Verdict::Pass, Some(3)));
    // grids with rank correlations 0.95 and -0.95: not resolved
    let h = get("theta_phi.trend");
    assert_eq!(
        (h.verdict, h.band.map(|b| b.n)),
        (Verdict::NotResolved, Some(2))
    );
    // the V-funnel: outflow times 4.0, 4.2, 3.8 within 3 to 5; series 2's 5.0, 5.1, 4.9
    // above them
    let t = get("vfunnel.series1.outflow_time");
    assert!((t.band.unwrap().hi - 4.0 - half(0.2)).abs() < 1e-9);
    assert_eq!(t.verdict, Verdict::Pass);
    let o = get("vfunnel.series1_faster");
    assert_eq!((o.verdict, o.sides.len()), (Verdict::Pass, 2));
    let nb = get("vfunnel.series2.nb_faster");
    assert!(
        nb.verdict == Verdict::Pass && nb.band.unwrap().lo > 0.0,
        "{nb:?}"
    );
    // no ensemble behind the fits and the slump flows
    for id in ["slump.series1.final_spread", "slump.series1_wider"] {
        assert!(get(id).band.is_none(), "{id}");
    }
    for k in &c {
        assert_eq!(k.pass, k.verdict == Verdict::Pass, "{}", k.id);
    }
}

#[test]
fn an_ensemble_that_excludes_the_claim_fails() {
    let mut inp = ensemble_inputs();
    // 2 columns peaking at 10, 12, 8: the band [5.0, 15.0] is below 25
    inp.lbox[0].delta_n = rise_to(10.0);
    inp.lbox[0].replicas[0].delta_n = rise_to(12.0);
    inp.lbox[0].replicas[1].delta_n = rise_to(8.0);
    // series 1 peaking far above: the ordering fails
    inp.lbox[2].delta_n = rise_to(55.0);
    inp.lbox[2].replicas[0].delta_n = rise_to(56.0);
    inp.lbox[2].replicas[1].delta_n = rise_to(54.0);
    let c = checks(&inp);
    let get = |id: &str| c.iter().find(|c| c.id == id).unwrap();
    let m = get("lbox.series2.c2.max_delta_n");
    assert!(m.band.unwrap().hi < 25.0, "{m:?}");
    assert_eq!((m.verdict, m.pass), (Verdict::Fail, false));
    let o = get("lbox.series1.small");
    assert_eq!((o.verdict, o.measured), (Verdict::Fail, Some(-45.0)));
    // a lone replica gives no band: back to a single value
    inp.lbox[0].replicas.clear();
    let c = checks(&inp);
    let m = c
        .iter()
        .find(|c| c.id == "lbox.series2.c2.max_delta_n")
        .unwrap();
    assert_eq!(
        (m.band, m.measured, m.verdict),
        (None, Some(10.0), Verdict::Fail)
    );
}

/// report.json before verdicts (the nightly reference tracked until 464dad4, kept as
/// tests/fixtures/report_before_verdicts.json): its checks read with the verdict that `pass`
/// gives and no band, so `--compare` against it still works; a report with bands reads back
/// as written.
#[test]
fn reports_before_verdicts_still_read() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("fixtures")
        .join("report_before_verdicts.json");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        !text.contains("\"verdict\""),
        "the reference is from before verdicts"
    );
    let old = pipeline::read(&path).unwrap();
    assert!(old.checks.iter().any(|c| c.pass) && old.checks.iter().any(|c| !c.pass));
    for c in &old.checks {
        assert_eq!(c.verdict, Verdict::of_pass(c.pass), "{}", c.id);
        assert!(c.band.is_none() && c.sides.is_empty());
    }
    assert!(compare(&old, &old).is_empty());
    let inp = ensemble_inputs();
    let new = Report {
        provenance: old.provenance.clone(),
        checks: checks(&inp),
        inputs: inp,
    };
    let json = serde_json::to_string(&new).unwrap();
    assert!(json.contains("\"verdict\":\"not resolved\""), "{json}");
    let back: Report = serde_json::from_str(&json).unwrap();
    assert_eq!(back, new);
}

/// A fixed provenance for the reports built here.
fn provenance() -> Provenance {
    Provenance {
        made: crate::output::Stamp {
            calib_version: "0".into(),
            git_commit: "x".into(),
            date_utc: "d".into(),
            machine: "m".into(),
            threads: 2,
        },
        profile: "test".into(),
        total_wall_s: 1.0,
    }
}

#[test]
fn comparison_flags_regressions_only() {
    let prov = provenance();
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
    bad.checks[k].verdict = Verdict::Fail;
    let reg = compare(&bad, &r);
    assert_eq!(reg.len(), 1, "{reg:?}");
    assert!(reg[0].what.contains("fails now"), "{reg:?}");
    // not resolved now is a regression too, named as such
    bad.checks[k].verdict = Verdict::NotResolved;
    let reg = compare(&bad, &r);
    assert_eq!(reg.len(), 1, "{reg:?}");
    assert!(reg[0].what.contains("is not resolved now"), "{reg:?}");
    // a check that failed in the reference and is not resolved now is none
    let (mut was, mut now) = (r.clone(), r.clone());
    was.checks[k].verdict = Verdict::Fail;
    now.checks[k].verdict = Verdict::NotResolved;
    assert!(compare(&now, &was).is_empty());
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

/// report.md and index.html show each check's band and verdict and count the verdicts; a `|`
/// in a claim's words does not split its table row.
#[test]
fn pages_show_verdicts_and_bands() {
    let inp = ensemble_inputs();
    let c = checks(&inp);
    let n = Counts::of(&c);
    assert_eq!(n.reproduced + n.failed + n.not_resolved, c.len());
    assert!(n.reproduced > 0 && n.not_resolved > 0, "{n:?}");
    let r = Report {
        provenance: provenance(),
        checks: c,
        inputs: inp,
    };
    let md = markdown(&r);
    assert!(md.contains(&n.text()), "{md}");
    let rows: Vec<&str> = md.lines().filter(|l| l.ends_with(" |")).collect();
    let checks_rows: Vec<&&str> = rows.iter().filter(|l| l.contains("(n = 3)")).collect();
    assert!(checks_rows.len() >= 8, "{md}");
    for row in &checks_rows {
        let cells = row.replace("\\|", "").matches('|').count();
        assert_eq!(cells, 7, "{row}");
    }
    assert!(md.contains("| not resolved |") && md.contains("max \\|Delta N\\|"));
    let html = html::render(&r);
    assert!(html.contains("<tr class=\"unresolved\">") && html.contains(&n.text()));
    assert!(html.contains("A [") && html.contains("(n = 3)"));
}

/// The tracked nightly reference (results/reference/report.json, with verdicts since 464dad4)
/// reads back, and compares equal to itself, so `calib report --compare` works against it.
#[test]
fn the_tracked_reference_reads() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("results")
        .join("reference")
        .join("report.json");
    let r = pipeline::read(&path).unwrap();
    assert!(!r.checks.is_empty());
    assert!(r.checks.iter().any(|c| c.verdict != Verdict::of_pass(true)));
    assert!(compare(&r, &r).is_empty());
}
