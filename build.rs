// Records what calib is built from, for manifests and the simulation cache:
// - CALIB_GIT_COMMIT: the git commit (with "-dirty" for uncommitted changes), for provenance;
// - CALIB_SOURCE_HASH: a BLAKE3 hash of the code that computes (src/, build.rs, Cargo.toml,
//   Cargo.lock), the cache key's version part (`ConcreteCase::key`). A commit that changes
//   only tests, docs or data files keeps every cached simulation valid, and two different
//   uncommitted states never share a key (as "COMMIT-dirty" would).
use std::path::{Path, PathBuf};

fn files_under(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            files_under(&p, out);
        } else {
            out.push(p);
        }
    }
}

fn source_hash() -> String {
    let mut files = Vec::new();
    files_under(Path::new("src"), &mut files);
    for f in ["build.rs", "Cargo.toml", "Cargo.lock"] {
        files.push(PathBuf::from(f));
    }
    // a fixed order (the directory listing's is the file system's)
    files.sort();
    let mut h = blake3::Hasher::new();
    for f in &files {
        let name = f.to_string_lossy().replace('\\', "/");
        let bytes = std::fs::read(f).unwrap_or_default();
        h.update(name.as_bytes());
        h.update(&(bytes.len() as u64).to_le_bytes());
        h.update(&bytes);
    }
    h.finalize().to_hex()[..16].to_string()
}

fn main() {
    let commit = std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    let dirty = std::process::Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no"])
        .output()
        .ok()
        .map(|o| !o.stdout.is_empty())
        .unwrap_or(false);
    println!(
        "cargo:rustc-env=CALIB_GIT_COMMIT={commit}{}",
        if dirty { "-dirty" } else { "" }
    );
    println!("cargo:rustc-env=CALIB_SOURCE_HASH={}", source_hash());
    println!("cargo:rerun-if-changed=.git/HEAD");
    println!("cargo:rerun-if-changed=.git/index");
    // a directory: cargo scans every file under it
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=Cargo.toml");
    println!("cargo:rerun-if-changed=Cargo.lock");
}
