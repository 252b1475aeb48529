//! `calib sweep --emit slurm` on a real Slurm cluster: a one-node cluster on localhost
//! (scripts/slurm/local-cluster.sh: munged, slurmctld, slurmd, configuration in a temporary
//! folder; Debian's slurm-wlm and munge, which `.ci/run` installs) runs a tiny study as a
//! 2-task array plus the dependent merge job; the merged tables equal a local run's byte for
//! byte. A case whose file is gone (a task cancelled before it finished) is all a resubmitted
//! array computes.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const STUDY: &str = r#"name = "tiny"
description = "calib's Slurm test: 3 L-box cases at a very coarse resolution"
[base]
test = "lbox"
mix = "series2"
dx_m = 0.03
end_time_s = 0.5
restraint = "both"
[outputs]
delta_n_at_s = [0.3, 0.5]
[[group]]
axis = [{ param = "columns", values = [1, 2, 3] }]
"#;

/// Stops the daemons when the test ends, however it ends.
struct Cluster {
    dir: PathBuf,
    conf: String,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new(script()).arg("stop").arg(&self.dir).status();
    }
}

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/slurm/local-cluster.sh")
}

fn calib(dir: &Path, args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_calib"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("calib runs");
    assert!(
        o.status.success(),
        "calib {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Runs submit.sh and waits (bounded) until the cluster has no job left; returns the job ids.
fn submit_and_wait(cluster: &Cluster, submit: &Path, timeout: Duration) -> String {
    let o = Command::new("bash")
        .arg(submit)
        .env("SLURM_CONF", &cluster.conf)
        .output()
        .expect("submit.sh runs");
    assert!(
        o.status.success(),
        "submit: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let ids = String::from_utf8_lossy(&o.stdout).trim().to_string();
    let t0 = Instant::now();
    loop {
        let q = Command::new("squeue")
            .args(["-h", "-o", "%i %T"])
            .env("SLURM_CONF", &cluster.conf)
            .output()
            .expect("squeue runs");
        let left = String::from_utf8_lossy(&q.stdout).trim().to_string();
        if q.status.success() && left.is_empty() {
            return ids;
        }
        assert!(
            t0.elapsed() < timeout,
            "jobs still queued after {timeout:?}: {left}; logs in {}",
            cluster.dir.display()
        );
        std::thread::sleep(Duration::from_millis(500));
    }
}

fn tables(dir: &Path) -> Vec<(String, Vec<u8>)> {
    ["delta_n.csv", "summary.csv", "summary.md"]
        .iter()
        .map(|f| {
            (
                f.to_string(),
                std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}")),
            )
        })
        .collect()
}

#[test]
fn study_as_a_slurm_job_array_matches_a_local_run() {
    for tool in ["slurmctld", "slurmd", "sbatch", "munged"] {
        assert!(
            Command::new("which")
                .arg(tool)
                .output()
                .is_ok_and(|o| o.status.success()),
            "{tool} not found: install Debian's slurm-wlm and munge (.ci/run does)"
        );
    }
    let tmp = tempfile::tempdir().unwrap();
    let work = tmp.path();
    std::fs::write(work.join("tiny.toml"), STUDY).unwrap();
    // the local, unsharded reference
    calib(work, &["sweep", "tiny.toml", "--out", "local", "--quiet"]);
    // the cluster
    let cdir = work.join("cluster");
    let o = Command::new(script())
        .args(["start", cdir.to_str().unwrap(), "2"])
        .output()
        .expect("local-cluster.sh runs");
    assert!(
        o.status.success(),
        "the cluster did not start: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let cluster = Cluster {
        dir: cdir,
        conf: String::from_utf8_lossy(&o.stdout).trim().to_string(),
    };
    let submit = calib(
        work,
        &[
            "sweep",
            "tiny.toml",
            "--out",
            "slurm",
            "--emit",
            "slurm",
            "--array-size",
            "2",
            "--partition",
            "debug",
            "--time",
            "00:10:00",
        ],
    );
    let submit = PathBuf::from(submit.trim());
    let ids = submit_and_wait(&cluster, &submit, Duration::from_secs(300));
    eprintln!("submitted: {ids}");
    let logs = work.join("slurm/batch/logs");
    let merge_log = std::fs::read_to_string(logs.join("merge.out")).expect("the merge job ran");
    for (name, bytes) in tables(&work.join("local")) {
        let got = std::fs::read(work.join("slurm").join(&name))
            .unwrap_or_else(|e| panic!("{name} from the cluster: {e}; merge log: {merge_log}"));
        assert!(got == bytes, "{name} differs from the local run");
    }
    for k in 1..=2 {
        let log = std::fs::read_to_string(logs.join(format!("shard-{k}.out"))).unwrap();
        assert!(log.contains("in shard "), "shard {k} log: {log}");
    }
    // a task that never finished its case: the case file is missing; resubmitting computes
    // only that case
    let cases = work.join("slurm/cases");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&cases)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(files.len(), 3);
    std::fs::remove_file(&files[1]).unwrap();
    let merged = calib(work, &["merge", "slurm"]);
    eprintln!("merge with a case missing: {merged}");
    submit_and_wait(&cluster, &submit, Duration::from_secs(300));
    let mut computed = 0;
    for k in 1..=2 {
        let log = std::fs::read_to_string(logs.join(format!("shard-{k}.out"))).unwrap();
        let last = log
            .lines()
            .rev()
            .find(|l| l.starts_with("sweep tiny:"))
            .unwrap()
            .to_string();
        let c: usize = last
            .split("computed ")
            .nth(1)
            .and_then(|s| s.split(',').next())
            .and_then(|s| s.trim().parse().ok())
            .unwrap_or_else(|| panic!("no computed count in {last}"));
        computed += c;
    }
    assert_eq!(
        computed, 1,
        "the resubmitted array computes only the missing case"
    );
    for (name, bytes) in tables(&work.join("local")) {
        assert!(
            std::fs::read(work.join("slurm").join(&name)).unwrap() == bytes,
            "{name}"
        );
    }
    drop(cluster);
}
