//! The same scene run with 1 and 2 threads gives identical output files.

use std::path::Path;
use std::process::Command;

fn run(threads: &str, scene: &Path, out: &Path) {
    let st = Command::new(env!("CARGO_BIN_EXE_calib"))
        .args([
            "sim",
            scene.to_str().unwrap(),
            "--vtk",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ])
        .env("RAYON_NUM_THREADS", threads)
        .status()
        .expect("calib runs");
    assert!(st.success());
}

#[test]
fn one_and_two_threads_give_identical_files() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("collapse.toml");
    // a shorter collapse with a gate, so reordering, gates and many particles all take part
    let text = super::collapse::COLLAPSE.replace("end_time_s = 1.0", "end_time_s = 0.3").replace("output_interval_s = 0.25", "output_interval_s = 0.1")
        .replace(
            "[[fluid_block]]",
            "[[solid]]\nname = \"gate\"\nkind = \"rectangle\"\ncorner_m = [0.1, 0.0, 0.0]\nedge1_m = [0.0, 0.1, 0.0]\nedge2_m = [0.0, 0.0, 0.3]\nremove_at_s = 0.05\n[[fluid_block]]",
        );
    std::fs::write(&scene, text).unwrap();
    let (a, b) = (dir.path().join("t1"), dir.path().join("t2"));
    run("1", &scene, &a);
    run("2", &scene, &b);
    let ts = |d: &Path| std::fs::read(d.join("timeseries.csv")).unwrap();
    assert_eq!(
        ts(&a),
        ts(&b),
        "timeseries.csv differs between 1 and 2 threads"
    );
    let mut frames: Vec<_> = std::fs::read_dir(a.join("frames"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    frames.sort();
    assert!(frames.len() >= 3);
    for f in frames {
        assert_eq!(
            std::fs::read(a.join("frames").join(&f)).unwrap(),
            std::fs::read(b.join("frames").join(&f)).unwrap(),
            "{f:?} differs"
        );
    }
}
