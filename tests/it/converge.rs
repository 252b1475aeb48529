//! `calib converge`: a tiny V-funnel ladder (series 2, the default mix) through the CLI function in-process writes its four
//! files, which parse; a second run and a fit of the same case simulate nothing (the fit's
//! cache); bad ladders and mixes are exit code 2, naming the option, with nothing written.

use calib::calibrate::{FitJob, Series, SimCache};
use calib::concrete::MixBook;
use calib::converge::{ConvergeReport, RunStatus};
use std::path::Path;
use std::process::ExitCode;

const LADDER: &str = "0.03,0.025,0.02";

fn converge(out: &Path, cache: &Path, extra: &[&str]) -> anyhow::Result<ExitCode> {
    let mut args = vec![
        "calib",
        "converge",
        "vfunnel",
        "--end-time",
        "0.5",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
        "--cache",
        cache.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    calib::cli::run(args)
}

fn read(out: &Path) -> ConvergeReport {
    serde_json::from_slice(&std::fs::read(out.join("converge.json")).unwrap())
        .expect("converge.json parses")
}

#[test]
fn tiny_vfunnel_ladder_writes_its_files_and_reruns_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (out, cache) = (dir.path().join("out"), dir.path().join("cache"));
    let t0 = std::time::Instant::now();
    let code = converge(&out, &cache, &["--ladder", LADDER]).expect("converge runs");
    assert_eq!(code, ExitCode::SUCCESS);
    eprintln!("first ladder: {:.1} s", t0.elapsed().as_secs_f64());
    let r = read(&out);
    assert_eq!(r.ladder_m, vec![0.03, 0.025, 0.02], "coarsest first");
    assert_eq!(r.provenance.simulations_run, 3);
    assert_eq!(r.provenance.simulations_cached, 0);
    assert!(r.runs.iter().all(|x| x.status == RunStatus::Computed));
    // the V-funnel's quantities: outflow time (missing: not empty by 0.5 s), fill mass, 0.5 s
    let ids: Vec<&str> = r.qois.iter().map(|q| q.id.as_str()).collect();
    assert_eq!(ids, ["b.outflow_time", "fill_mass", "b.mass_at_0.5s"]);
    let fill = r.qoi("fill_mass").unwrap();
    assert!(fill.values.iter().all(|v| v.value.is_some_and(|m| m > 1.0)));
    assert!(fill.analysis.estimate.is_some() && fill.analysis.uncertainty.is_some());
    assert!(fill.analysis.spread_rel.is_some());
    // converge.csv: long format, one row per value present
    let mut rd = csv::Reader::from_path(out.join("converge.csv")).unwrap();
    assert_eq!(rd.headers().unwrap(), vec!["qoi", "unit", "dx_m", "value"]);
    let rows: Vec<csv::StringRecord> = rd.records().map(|x| x.unwrap()).collect();
    let present: usize = r
        .qois
        .iter()
        .map(|q| q.values.iter().filter(|v| v.value.is_some()).count())
        .sum();
    assert_eq!(rows.len(), present);
    for row in &rows {
        row[2].parse::<f64>().unwrap();
        row[3].parse::<f64>().unwrap();
    }
    let md = std::fs::read_to_string(out.join("converge.md")).unwrap();
    assert!(
        md.contains("| quantity | unit | dx 30 mm | dx 25 mm | dx 20 mm |"),
        "{md}"
    );
    assert!(md.contains("fill mass"));
    let svg = std::fs::read_to_string(out.join("converge.svg")).unwrap();
    roxmltree::Document::parse(&svg).expect("converge.svg is well-formed");
    assert!(svg.contains("dx [mm]") && svg.contains("fill mass [kg]"));

    // again: everything from the cache, the same figures
    let code = converge(&out, &cache, &["--ladder", LADDER]).expect("converge runs");
    assert_eq!(code, ExitCode::SUCCESS);
    let again = read(&out);
    assert_eq!(
        again.provenance.simulations_run, 0,
        "a repeated ladder simulates nothing"
    );
    assert_eq!(again.provenance.simulations_cached, 3);
    assert_eq!(again.qois, r.qois);

    // a fit of the same case (series 2, restraint on, dx = 20 mm, to 0.5 s) finds it there
    let data = dir.path().join("data.csv");
    std::fs::write(
        &data,
        "# mix: series2\ntime_s,mass_kg\n0.1,0\n0.2,0.05\n0.3,0.1\n",
    )
    .unwrap();
    let mut job = FitJob::new(
        Series::load(&data).unwrap(),
        MixBook::shipped().get("series2").unwrap(),
        cache.clone(),
    );
    job.dx_m = 0.02;
    assert!(
        SimCache::new(&cache).get(&job.base_case()).is_some(),
        "the fit's case at 20 mm is the ladder's"
    );
}

/// `--replicas 2`: every spacing runs replica 0 (the case itself, the same cache entry as a
/// single-run ladder's) and replica 1 (its seeded jitter, another key); each value is their
/// mean with both replicas' values beside it, and the csv and table say so.
#[test]
fn a_ladder_of_replicas_gives_means_with_their_scatter() {
    let dir = tempfile::tempdir().unwrap();
    let (out, cache) = (dir.path().join("out"), dir.path().join("cache"));
    let code = converge(&out, &cache, &["--ladder", "0.03,0.025", "--replicas", "2"])
        .expect("converge runs");
    assert_eq!(code, ExitCode::SUCCESS);
    let r = read(&out);
    assert_eq!(r.replicas, 2);
    assert_eq!(r.provenance.simulations_run, 4);
    let runs: Vec<(f64, u32)> = r.runs.iter().map(|x| (x.dx_m, x.replica)).collect();
    assert_eq!(runs, [(0.03, 0), (0.03, 1), (0.025, 0), (0.025, 1)]);
    assert_ne!(r.runs[0].key, r.runs[1].key, "a replica is another case");
    for q in &r.qois {
        for v in &q.values {
            let e = v.ensemble.as_ref().expect("an ensemble value");
            assert_eq!(e.replicas.len(), 2, "{}", q.id);
            if let (Some(a), Some(b)) = (e.replicas[0], e.replicas[1]) {
                assert_eq!(v.value, Some(0.5 * (a + b)), "{}", q.id);
                assert!(e.sd.is_some() && e.half_width_95.is_some(), "{}", q.id);
            } else {
                assert_eq!(v.value, None, "{}: a mean needs every replica", q.id);
            }
        }
    }
    let mut rd = csv::Reader::from_path(out.join("converge.csv")).unwrap();
    assert_eq!(
        rd.headers().unwrap(),
        vec!["qoi", "unit", "dx_m", "value", "sd", "half_width_95"]
    );
    let md = std::fs::read_to_string(out.join("converge.md")).unwrap();
    assert!(
        md.contains("2 replicas each") && md.contains("(sd "),
        "{md}"
    );
    // replica 0 is the single-run ladder's case: that ladder finds it in the cache
    let single = dir.path().join("single");
    let code = converge(&single, &cache, &["--ladder", "0.03,0.025"]).expect("converge runs");
    assert_eq!(code, ExitCode::SUCCESS);
    let s = read(&single);
    assert_eq!(s.provenance.simulations_run, 0);
    assert_eq!(s.runs[0].key, r.runs[0].key);
    assert!(s
        .qois
        .iter()
        .all(|q| q.values.iter().all(|v| v.ensemble.is_none())));
}

#[test]
fn bad_ladders_and_mixes_are_exit_code_2_naming_the_option() {
    let dir = tempfile::tempdir().unwrap();
    let (out, cache) = (dir.path().join("out"), dir.path().join("cache"));
    for (extra, needle) in [
        (&["--ladder", "0.03,0.02,0.03"][..], "--ladder"),
        (&["--ladder", "0.03,-0.02"][..], "--ladder"),
        (&["--ladder", "0.03,0"][..], "--ladder"),
        (&["--ladder", "0.03,x"][..], "--ladder"),
        (&["--ladder", "0.03"][..], "--ladder"),
        (&["--times", "0.5,0.5"][..], "--times"),
        (&["--mix", "nosuch"][..], "nosuch"),
        (&["--replicas", "0"][..], "replicas"),
        (
            &["--max-viscous-number", "0", "--viscous-reference", "3000"][..],
            "--max-viscous-number",
        ),
        (
            &["--max-viscous-number", "inf", "--viscous-reference", "3000"][..],
            "--max-viscous-number",
        ),
        (&["--max-viscous-number", "7"][..], "--viscous-reference"),
        (
            &["--max-viscous-number", "7", "--viscous-reference", "0"][..],
            "--viscous-reference",
        ),
        (&["--coupling-iterations", "0"][..], "--coupling-iterations"),
        (
            &["--coupling-viscous-weight=-1"][..],
            "--coupling-viscous-weight",
        ),
    ] {
        let e = converge(&out, &cache, extra).expect_err("bad input is an error");
        assert_eq!(
            calib::cli::exit_code(&e),
            ExitCode::from(2),
            "{extra:?}: {e:#}"
        );
        assert!(format!("{e:#}").contains(needle), "{extra:?}: {e:#}");
        assert!(
            !out.exists() && !cache.exists(),
            "nothing written for {extra:?}"
        );
    }
}
