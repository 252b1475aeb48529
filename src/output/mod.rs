//! Outputs: time-series CSV, VTK particle frames, manifests. Every file is written to a
//! temporary name in the same folder and renamed into place, so an interrupted run never
//! leaves a half-written file and never clobbers a finished one with a partial one.

pub mod plot;
pub mod run;
pub mod timeseries;
pub mod vtk;

use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    // unique per process, thread and call: shards on other machines (same pid) and threads of
    // one sweep may write into the same folder at once
    static SEQ: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let tmp: PathBuf = dir.join(format!(
        ".{name}.tmp{}-{nanos}-{}",
        std::process::id(),
        SEQ.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all().ok();
    }
    std::fs::rename(&tmp, path)
}

/// Checks, before any work, that files can be written into the folder `dir` (which need not
/// exist yet: then into its nearest existing ancestor, where it would be created). Creates
/// nothing that stays. The error names the path and gives the OS error once.
pub fn check_writable(dir: &Path) -> Result<(), String> {
    let mut probe = dir;
    while !probe.as_os_str().is_empty() && !probe.exists() {
        probe = probe.parent().unwrap_or(Path::new(""));
    }
    let probe = if probe.as_os_str().is_empty() {
        Path::new(".")
    } else {
        probe
    };
    if !probe.is_dir() {
        return Err(format!(
            "{}: {} is not a folder: expected a folder to write into",
            dir.display(),
            probe.display()
        ));
    }
    let tmp = probe.join(format!(".calib-write-check-{}", std::process::id()));
    match std::fs::File::create(&tmp) {
        Ok(_) => {
            std::fs::remove_file(&tmp).ok();
            Ok(())
        }
        Err(e) => Err(format!(
            "{}: cannot write into {} ({e}): expected a writable folder",
            dir.display(),
            probe.display()
        )),
    }
}

/// A hash of the source calib was built from (`build.rs`: src/, build.rs, Cargo.toml,
/// Cargo.lock): what the simulation cache's keys are versioned by, so that a commit touching
/// only tests, docs or data keeps cached simulations, and any change of the code that
/// computes them does not.
pub fn source_hash() -> &'static str {
    option_env!("CALIB_SOURCE_HASH").unwrap_or("unknown")
}

/// calib's version and the git commit it was built from (or "unknown").
pub fn version() -> (&'static str, &'static str) {
    (
        env!("CARGO_PKG_VERSION"),
        option_env!("CALIB_GIT_COMMIT").unwrap_or("unknown"),
    )
}

/// Now as "YYYY-MM-DD HH:MM:SS UTC" (civil date from the Unix time; no time-zone database).
pub fn utc_now() -> String {
    let s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, rem) = (s.div_euclid(86_400), s.rem_euclid(86_400));
    // Howard Hinnant's civil_from_days
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// Where and when a result was made: calib's version and commit, the date, the machine and
/// the threads (the first keys of converge.json's and report.json's provenance).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct Stamp {
    pub calib_version: String,
    pub git_commit: String,
    pub date_utc: String,
    pub machine: String,
    pub threads: usize,
}

impl Stamp {
    /// This build, now, on this machine with rayon's threads.
    pub fn now() -> Stamp {
        let (v, c) = version();
        Stamp {
            calib_version: v.into(),
            git_commit: c.into(),
            date_utc: utc_now(),
            machine: machine(),
            threads: rayon::current_num_threads(),
        }
    }
}

/// CPU model and core count, from /proc/cpuinfo where there is one.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let n = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{cpu}, {n} cores")
}

#[cfg(test)]
mod tests {
    /// build.rs sets the source hash (16 hex digits), and the commit apart from it: a case key
    /// versioned by "unknown" would let every build share one cache.
    #[test]
    fn the_source_hash_is_set_by_the_build() {
        let h = super::source_hash();
        assert_eq!(h.len(), 16, "{h}");
        assert!(h.chars().all(|c| c.is_ascii_hexdigit()), "{h}");
        assert_ne!(h, super::version().1);
    }
}
