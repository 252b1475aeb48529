//! Wall-time counters per stage of `World::step`, printed by `calib bench`.

use std::time::{Duration, Instant};

#[derive(Clone, Debug, Default)]
pub struct Counters {
    pub neighbors: Duration,
    pub divergence: Duration,
    pub rheology: Duration,
    pub viscosity: Duration,
    pub pressure: Duration,
    pub advect: Duration,
    pub steps: u64,
    pub viscosity_iterations: u64,
    pub pressure_iterations: u64,
    pub divergence_iterations: u64,
    pub particle_steps: u64,
}

impl Counters {
    pub fn total(&self) -> Duration {
        self.neighbors
            + self.divergence
            + self.rheology
            + self.viscosity
            + self.pressure
            + self.advect
    }
    /// Stage names and seconds, in step order.
    pub fn stages(&self) -> [(&'static str, f64); 6] {
        [
            ("neighbors+density", self.neighbors.as_secs_f64()),
            ("divergence", self.divergence.as_secs_f64()),
            ("rheology", self.rheology.as_secs_f64()),
            ("viscosity", self.viscosity.as_secs_f64()),
            ("pressure", self.pressure.as_secs_f64()),
            ("advect", self.advect.as_secs_f64()),
        ]
    }
}

/// Times a closure into a counter.
#[inline]
pub fn timed<T>(slot: &mut Duration, f: impl FnOnce() -> T) -> T {
    let t0 = Instant::now();
    let r = f();
    *slot += t0.elapsed();
    r
}
