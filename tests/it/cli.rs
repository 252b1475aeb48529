//! The CLI on bad input: exit code 2, a message naming the key, nothing written.

use std::process::Command;

fn sim(text: &str) -> (i32, String, std::path::PathBuf, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("bad.toml");
    std::fs::write(&scene, text).unwrap();
    let out = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_calib"))
        .args([
            "sim",
            scene.to_str().unwrap(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .expect("calib runs");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        out,
        dir,
    )
}

const GOOD: &str = include_str!("../../studies/scenes/hydrostatic.toml");

fn check(text: &str, needle: &str) {
    let (code, err, out, _d) = sim(text);
    assert_eq!(code, 2, "exit code for bad input; stderr: {err}");
    assert!(
        err.contains(needle),
        "message should name `{needle}`: {err}"
    );
    assert!(
        err.contains("bad.toml"),
        "message should name the file: {err}"
    );
    assert!(!out.exists(), "nothing written for bad input");
}

#[test]
fn unknown_key_is_named() {
    check(&GOOD.replace("dx_m = 0.01", "dx_m = 0.01\ndxx = 2"), "dxx");
}

#[test]
fn nonpositive_dx_is_named() {
    check(&GOOD.replace("dx_m = 0.01", "dx_m = -0.01"), "dx_m");
    check(&GOOD.replace("dx_m = 0.01", "dx_m = 0.0"), "dx_m");
}

#[test]
fn fluid_outside_every_container_is_named() {
    check(
        &GOOD.replace(
            "min_m = [0.0, 0.0, 0.0]\nmax_m = [0.1, 0.1, 0.2]",
            "min_m = [1.0, 1.0, 1.0]\nmax_m = [1.1, 1.1, 1.2]",
        ),
        "fluid_block",
    );
}

#[test]
fn no_fluid_is_named() {
    let i = GOOD.find("[[fluid_block]]").unwrap();
    let j = GOOD.find("[[probe]]").unwrap();
    let text = format!("{}{}", &GOOD[..i], &GOOD[j..]);
    check(&text, "fluid");
}

#[test]
fn good_scene_runs_and_writes_outputs() {
    let (code, err, out, _d) = sim(&GOOD
        .replace("end_time_s = 1.0", "end_time_s = 0.05")
        .replace("output_interval_s = 0.1", "output_interval_s = 0.01"));
    assert_eq!(code, 0, "{err}");
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    assert!(ts.starts_with("time [s],outflow mass [kg]"), "{ts}");
    assert_eq!(
        ts.lines().count(),
        1 + 6,
        "header + samples at 0, 0.01, ..., 0.05"
    );
    assert!(out.join("manifest.json").exists() && out.join("scene.resolved.toml").exists());
}

#[test]
fn diverging_run_exits_3_naming_time_particle_quantity() {
    // a density-error bound no solver can meet makes the first step diverge
    let text = GOOD.replace("[fluid]", "[solver]\nmax_density_error = 1e-12\n\n[fluid]");
    let (code, err, out, _d) = sim(&text);
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("diverged at t =")
            && err.contains("particle")
            && err.contains("density error"),
        "{err}"
    );
    assert!(!out.join("timeseries.csv").exists());
}

/// `calib sim vfunnel|lbox ARGS` in a temporary folder: (exit code, stderr, out folder).
fn concrete(args: &[&str], files: &[(&str, &str)]) -> (i32, String, bool) {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in files {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    let out = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_calib"))
        .current_dir(dir.path())
        .arg("sim")
        .args(args)
        .args(["--quiet", "--out", out.to_str().unwrap()])
        .output()
        .expect("calib runs");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        out.exists(),
    )
}

const MIXES: &str = include_str!("../../data/mixes.toml");

#[test]
fn bad_mix_values_name_the_mix_and_key() {
    for (from, to, needle) in [
        (
            "contact_angle_rad = 0.27",
            "contact_angle_rad = 1.6",
            "mix \"series2\": vgm.contact_angle_rad",
        ),
        (
            "viscosity_pa_s = 600.0",
            "viscosity_pa_s = -600.0",
            "mix \"series2\": vgm.viscosity_pa_s",
        ),
        ("time_dependence = 0.3\n", "\n", "time_dependence"),
    ] {
        let text = MIXES.replacen(from, to, 1);
        let (code, err, wrote) = concrete(
            &[
                "vfunnel",
                "--mix",
                "series2",
                "--restraint",
                "on",
                "--mixes",
                "m.toml",
            ],
            &[("m.toml", &text)],
        );
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("m.toml") && err.contains(needle), "{err}");
        assert!(!wrote);
    }
    let (code, err, _) = concrete(&["vfunnel", "--mix", "series9", "--restraint", "on"], &[]);
    assert_eq!(code, 2);
    assert!(
        err.contains("series9") && err.contains("series1, series2"),
        "{err}"
    );
}

#[test]
fn impossible_bars_and_missing_options_are_bad_input() {
    let (code, err, wrote) = concrete(&["lbox", "--columns", "20", "--restraint", "on"], &[]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("bars.columns") && err.contains("do not fit"),
        "{err}"
    );
    assert!(!wrote);
    let (code, err, _) = concrete(&["lbox", "--gap", "0.3", "--restraint", "on"], &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("bars.gap_m"), "{err}");
    let (code, err, _) = concrete(&["vfunnel", "--mix", "series1"], &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--restraint"), "{err}");
    let geo =
        include_str!("../../studies/geometry/lbox.toml").replace("rows = 3", "rows = 3\nrowz = 1");
    let (code, err, _) = concrete(
        &["lbox", "--geometry", "g.toml", "--restraint", "off"],
        &[("g.toml", &geo)],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("g.toml") && err.contains("rowz"), "{err}");
}

/// Issue 14: work that cannot fit is refused before anything is allocated or written, by
/// `sim`, `fit`, `sweep` and `converge` alike: exit 2, the message names the count, the limit
/// and where it comes from (`--max-particles`, or the machine's memory by default).
#[test]
fn too_many_particles_are_refused_up_front_by_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    let cache = dir.path().join("cache");
    let c = cache.to_str().unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let data = format!("{root}/data/series2.csv");
    let study = format!("{root}/studies/bar_gap.toml");
    let runs: Vec<Vec<&str>> = vec![
        vec![
            "--max-particles",
            "100",
            "sim",
            "vfunnel",
            "--mix",
            "series2",
            "--restraint",
            "on",
            "--dx",
            "0.03",
            "--out",
            o,
            "--quiet",
        ],
        vec![
            "fit",
            &data,
            "--max-particles",
            "100",
            "--out",
            o,
            "--cache",
            c,
            "--quiet",
        ],
        vec![
            "sweep",
            &study,
            "--max-particles",
            "100",
            "--out",
            o,
            "--quiet",
        ],
        vec![
            "converge",
            "vfunnel",
            "--mix",
            "series2",
            "--restraint",
            "on",
            "--max-particles",
            "100",
            "--out",
            o,
            "--cache",
            c,
            "--quiet",
        ],
    ];
    for args in runs {
        let r = Command::new(env!("CARGO_BIN_EXE_calib"))
            .args(&args)
            .output()
            .expect("calib runs");
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("more than the limit of 1.000e2 (--max-particles)"),
            "{args:?}: {err}"
        );
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    // the default limit comes from the machine's memory: a 0.2 mm spacing fits nowhere
    let r = Command::new(env!("CARGO_BIN_EXE_calib"))
        .args([
            "sim",
            "vfunnel",
            "--mix",
            "series2",
            "--restraint",
            "on",
            "--dx",
            "0.0002",
            "--out",
            o,
            "--quiet",
        ])
        .output()
        .expect("calib runs");
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("of memory available") || err.contains("could not be read"),
        "{err}"
    );
    assert!(!out.exists());
}
