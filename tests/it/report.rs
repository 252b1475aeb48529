//! `calib report`: the quick profile produces index.html, report.md and report.json with a
//! value for every check, and a verdict and band for each check computed from its ensembles
//! (2 replicas); the page is well-formed and shows its plots in a real browser (headless
//! Chromium, Debian's `chromium`, which `.ci/run` installs); the nightly comparison fails on a
//! doctored report and reads a report from before verdicts; bad input is exit code 2.

use std::path::{Path, PathBuf};
use std::process::Command;

fn calib(args: &[&str]) -> (i32, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_calib"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("calib runs");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Renders `html` with headless Chromium to a PNG; returns (width, height, fraction of pixels
/// that are not white).
fn render(html: &Path, dir: &Path) -> (u32, u32, f64) {
    let png_path = dir.join("page.png");
    let chromium = ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find(|c| Command::new(c).arg("--version").output().is_ok())
        .expect("headless Chromium is needed (Debian package `chromium`; .ci/run installs it)");
    let url = format!("file://{}", html.display());
    let o = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            "--window-size=1400,2600",
        ])
        .arg(format!("--user-data-dir={}", dir.join("profile").display()))
        .arg(format!("--screenshot={}", png_path.display()))
        .arg(&url)
        .output()
        .expect("chromium runs");
    assert!(
        png_path.exists(),
        "no screenshot: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let dec = png::Decoder::new(std::fs::File::open(&png_path).unwrap());
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let ch = info.color_type.samples();
    let px = &buf[..info.buffer_size()];
    let total = px.len() / ch;
    let non_white = px
        .chunks(ch)
        .filter(|p| p.iter().take(3).any(|&c| c < 235))
        .count();
    (info.width, info.height, non_white as f64 / total as f64)
}

fn check_html(html_path: &Path) {
    let html = std::fs::read_to_string(html_path).unwrap();
    // self-contained: no scripts, no external resources; the only URLs are SVG namespaces
    assert!(!html.contains("<script") && !html.contains("src="));
    assert_eq!(
        html.matches("http://").count(),
        html.matches("xmlns=\"http://www.w3.org/2000/svg\"").count(),
        "only SVG namespaces may name a URL"
    );
    assert!(!html.contains("https://"));
    // well-formed (the page is written as XHTML-compatible markup)
    let body = html.trim_start_matches("<!DOCTYPE html>\n");
    let doc = roxmltree::Document::parse(body).expect("index.html is well-formed");
    let svgs = doc.descendants().filter(|n| n.has_tag_name("svg")).count();
    assert!(svgs >= 3, "{svgs} plots");
    let texts: String = doc
        .descendants()
        .filter(|n| n.is_text())
        .map(|n| n.text().unwrap_or(""))
        .collect();
    for label in [
        "time since opening [s]",
        "outflow mass [kg]",
        "Delta N [particles]",
    ] {
        assert!(texts.contains(label), "axis label {label:?} missing");
    }
}

#[test]
fn quick_profile_writes_the_report_and_it_renders() {
    let dir = tempfile::tempdir().unwrap();
    let out: PathBuf = dir.path().join("report");
    let (code, err) = calib(&[
        "report",
        "--profile",
        "quick",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    for f in ["index.html", "report.md", "report.json"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let checks = r["checks"].as_array().unwrap();
    assert!(checks.len() >= 12, "{} checks", checks.len());
    for c in checks {
        assert!(c["measured"].is_number(), "check {} has no value", c["id"]);
    }
    check_verdicts(&r, &err);
    // the fits are `calib fit`'s multilevel fits: each series has its d_sigma check, whose
    // reference is Table 2's gamma_f b - gamma_f^2 a (series 2: 0.55 x 1200 - 0.55^2 x 1100)
    for (mix, table) in [
        ("series1", 0.52 * 1080.0 - 0.52f64.powi(2) * 1040.0),
        ("series2", 327.25),
    ] {
        let id = format!("fit.{mix}.d_sigma");
        let c = checks
            .iter()
            .find(|c| c["id"] == id.as_str())
            .unwrap_or_else(|| panic!("no check {id}"));
        let d = &r["inputs"]["vfunnel"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["mix"] == mix)
            .unwrap()["fit"]["d_sigma"];
        assert_eq!(c["measured"], d["d_sigma_pa"], "{id}");
        let t = d["table_d_sigma_pa"].as_f64().unwrap();
        assert!(
            (t - table).abs() < 1e-9,
            "{id}: Table 2's d_sigma {t}, expected {table}"
        );
        assert!(d["se_pa"].as_f64().unwrap() > 0.0, "{id}: {d}");
    }
    for s in r["inputs"]["stages"].as_array().unwrap() {
        assert!(
            !s["status"].as_str().unwrap().starts_with("failed"),
            "stage failed: {s}"
        );
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("| band (95 %, of the mean) |") && md.contains(" (n = 2)"));
    eprintln!("{md}");
    check_html(&out.join("index.html"));
    let (w, h, ink) = render(&out.join("index.html"), dir.path());
    eprintln!(
        "rendered {w} x {h}, {:.1} % of the pixels not white",
        100.0 * ink
    );
    assert!(w >= 1000 && h >= 1000);
    assert!(ink > 0.02, "the page looks blank: {ink}");

    // the nightly comparison: the report against itself passes; a doctored one fails
    let cur = out.join("report.json");
    let (code, err) = calib(&[
        "report",
        "--current",
        cur.to_str().unwrap(),
        "--compare",
        cur.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let mut doctored = r.clone();
    let checks = doctored["checks"].as_array_mut().unwrap();
    let k = checks
        .iter()
        .position(|c| c["pass"].as_bool() == Some(true))
        .expect("at least one check passes");
    let id = checks[k]["id"].as_str().unwrap().to_string();
    checks[k]["pass"] = serde_json::Value::Bool(false);
    checks[k]["verdict"] = serde_json::json!("fail");
    let bad = dir.path().join("doctored.json");
    std::fs::write(&bad, serde_json::to_vec(&doctored).unwrap()).unwrap();
    let (code, err) = calib(&[
        "report",
        "--current",
        bad.to_str().unwrap(),
        "--compare",
        cur.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains(&id) && err.contains("fails now"), "{err}");
    // a figure moved beyond its drift
    let mut moved = r.clone();
    let c0 = &mut moved["checks"].as_array_mut().unwrap()[0];
    let id0 = c0["id"].as_str().unwrap().to_string();
    let v = c0["measured"].as_f64().unwrap() + 2.0 * c0["drift"].as_f64().unwrap() + 1.0;
    c0["measured"] = serde_json::json!(v);
    std::fs::write(&bad, serde_json::to_vec(&moved).unwrap()).unwrap();
    let (code, err) = calib(&[
        "report",
        "--current",
        bad.to_str().unwrap(),
        "--compare",
        cur.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains(&id0) && err.contains("moved"), "{err}");
    old_reports_and_bad_input(&r, &cur, dir.path());
}

/// The verdicts and bands of the quick report (2 replicas): every check has a verdict that
/// `pass` agrees with; the L-box, theta_f x phi and V-funnel checks carry their band of 2
/// replicas (an ordering its two sides), the fits and slump flows none; the inputs hold the
/// replicas; the console line counts as report.json does.
fn check_verdicts(r: &serde_json::Value, err: &str) {
    let mut counts = [0; 3];
    for c in r["checks"].as_array().unwrap() {
        let (id, v) = (c["id"].as_str().unwrap(), c["verdict"].as_str().unwrap());
        let k = ["pass", "fail", "not resolved"]
            .iter()
            .position(|&x| x == v)
            .unwrap_or_else(|| panic!("{id}: verdict {v:?}"));
        counts[k] += 1;
        assert_eq!(c["pass"].as_bool(), Some(v == "pass"), "{id}");
        let ensemble = ["lbox.", "vfunnel.", "theta_phi."]
            .iter()
            .any(|p| id.starts_with(p));
        if !ensemble {
            assert!(c["band"].is_null(), "{id}: a band without an ensemble");
            continue;
        }
        let b = &c["band"];
        assert_eq!(b["n"].as_u64(), Some(2), "{id}: {c}");
        let (lo, hi) = (b["lo"].as_f64().unwrap(), b["hi"].as_f64().unwrap());
        let m = c["measured"].as_f64().unwrap();
        assert!(lo <= m && m <= hi, "{id}: {m} outside [{lo}, {hi}]");
        let sides = c["sides"].as_array().unwrap().len();
        let ordering = ["vfunnel.series1_faster", "lbox.series1.small"].contains(&id);
        assert_eq!(sides, if ordering { 2 } else { 0 }, "{id}");
    }
    let line = format!(
        "{} reproduced / {} failed / {} not resolved (of {} checks)",
        counts[0],
        counts[1],
        counts[2],
        counts.iter().sum::<usize>()
    );
    assert!(err.contains(&line), "{line:?} not in {err}");
    let inp = &r["inputs"];
    let n = |v: &serde_json::Value| v["replicas"].as_array().map(|a| a.len());
    for s in inp["lbox"].as_array().unwrap() {
        assert_eq!(n(s), Some(1), "{}", s["mix"]);
    }
    for s in inp["vfunnel"].as_array().unwrap() {
        assert_eq!(n(s), Some(1), "{}", s["mix"]);
    }
    assert_eq!(n(&inp["heat_map"]), Some(1));
}

/// A report.json from before verdicts (no verdict, band, sides) compares with the current
/// one without regressions; a missing report and an unknown profile are bad input (exit 2).
fn old_reports_and_bad_input(r: &serde_json::Value, cur: &Path, dir: &Path) {
    let mut old = r.clone();
    for c in old["checks"].as_array_mut().unwrap() {
        let c = c.as_object_mut().unwrap();
        for k in ["verdict", "band", "sides"] {
            c.remove(k);
        }
    }
    let old_path = dir.join("old.json");
    std::fs::write(&old_path, serde_json::to_vec(&old).unwrap()).unwrap();
    let (code, err) = calib(&[
        "report",
        "--current",
        cur.to_str().unwrap(),
        "--compare",
        old_path.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let missing = dir.join("missing.json");
    let (code, err) = calib(&["report", "--current", missing.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("missing.json"), "{err}");
    let (code, err) = calib(&["report", "--profile", "hourly"]);
    assert_eq!(code, 2, "{err}");
}
