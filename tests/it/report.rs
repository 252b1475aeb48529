//! `calib report`: the quick profile produces index.html, report.md and report.json with a
//! value for every check; the page is well-formed and shows its plots in a real browser
//! (headless Chromium, Debian's `chromium`, which `.ci/run` installs); the nightly comparison
//! fails on a doctored report.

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
    for s in r["inputs"]["stages"].as_array().unwrap() {
        assert!(
            !s["status"].as_str().unwrap().starts_with("failed"),
            "stage failed: {s}"
        );
    }
    eprintln!(
        "{}",
        std::fs::read_to_string(out.join("report.md")).unwrap()
    );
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
}
