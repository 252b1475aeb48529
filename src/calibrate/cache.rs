//! An on-disk store of finished simulations, one JSON file per case named by
//! [`ConcreteCase::key`] (a blake3 hash of the case, calib's version and git commit). A
//! repeated fit reads every simulation back; an interrupted one finds those it finished.

use crate::case::Hooks;
use crate::concrete::{ConcreteCase, ConcreteError, Outcome};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// What a simulation gave: its outcome, or the message of its divergence.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "result", rename_all = "snake_case")]
#[allow(clippy::large_enum_variant)] // one per simulation (seconds to minutes each): boxing buys nothing
pub enum Run {
    Finished { outcome: Outcome },
    Diverged { message: String },
}

impl Run {
    /// Simulates `case`: its outcome, or its divergence as a value; other errors (a scene
    /// that does not build) are errors.
    pub fn simulate(case: &ConcreteCase, hooks: Hooks<'_>) -> Result<Run, ConcreteError> {
        match case.run(hooks) {
            Ok(outcome) => Ok(Run::Finished { outcome }),
            Err(e) if e.is_diverged() => Ok(Run::Diverged {
                message: e.to_string(),
            }),
            Err(e) => Err(e),
        }
    }
}

/// A simulation cache in a folder.
#[derive(Debug)]
pub struct SimCache {
    dir: PathBuf,
    hits: AtomicU64,
    misses: Arc<AtomicU64>,
}

#[derive(Serialize, Deserialize)]
struct Entry {
    key: String,
    case: ConcreteCase,
    run: Run,
}

impl SimCache {
    pub fn new(dir: impl Into<PathBuf>) -> SimCache {
        SimCache {
            dir: dir.into(),
            hits: AtomicU64::new(0),
            misses: Arc::new(AtomicU64::new(0)),
        }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn path(&self, key: &str) -> PathBuf {
        self.dir.join(format!("{key}.json"))
    }

    /// The stored run of `case`, if any (an unreadable entry counts as absent).
    pub fn get(&self, case: &ConcreteCase) -> Option<Run> {
        let key = case.key();
        let text = std::fs::read_to_string(self.path(&key)).ok()?;
        let e: Entry = serde_json::from_str(&text).ok()?;
        // a hash collision or a hand-edited file must not pass for this case
        (e.key == key && &e.case == case).then_some(e.run)
    }

    /// Stores the run of `case` (atomically: a crash leaves no half-written entry).
    pub fn put(&self, case: &ConcreteCase, run: &Run) -> std::io::Result<()> {
        let key = case.key();
        let e = Entry {
            key: key.clone(),
            case: case.clone(),
            run: run.clone(),
        };
        let json = serde_json::to_string(&e).map_err(std::io::Error::other)?;
        crate::output::write_atomic(&self.path(&key), json.as_bytes())
    }

    /// The run of `case` from the store, or simulated with `sim` and stored.
    pub fn get_or_run<E>(
        &self,
        case: &ConcreteCase,
        sim: impl FnOnce() -> Result<Run, E>,
    ) -> Result<Run, E>
    where
        E: From<std::io::Error>,
    {
        if let Some(r) = self.get(case) {
            self.hits.fetch_add(1, Ordering::Relaxed);
            return Ok(r);
        }
        self.misses.fetch_add(1, Ordering::Relaxed);
        let r = sim()?;
        self.put(case, &r)?;
        Ok(r)
    }

    /// Simulations read from the store so far.
    pub fn hits(&self) -> u64 {
        self.hits.load(Ordering::Relaxed)
    }

    /// The shared count of simulations run (for progress).
    pub fn miss_counter(&self) -> Arc<AtomicU64> {
        self.misses.clone()
    }

    /// Simulations run (not found in the store) so far.
    pub fn misses(&self) -> u64 {
        self.misses.load(Ordering::Relaxed)
    }
}
