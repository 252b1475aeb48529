//! Deterministic parallel reductions: fixed-size chunks summed in chunk order, so the result is
//! bit-identical for any thread count (the chunk size is a constant, never the thread count).

use super::Real;
use rayon::prelude::*;

/// Particles per chunk, for every chunked parallel loop of the solver.
pub const CHUNK: usize = 256;

/// Sum of f(i) over 0..n, deterministic.
pub fn sum(n: usize, f: impl Fn(usize) -> Real + Sync) -> Real {
    let nchunks = n.div_ceil(CHUNK);
    let partial: Vec<Real> = (0..nchunks)
        .into_par_iter()
        .map(|c| {
            let lo = c * CHUNK;
            let hi = (lo + CHUNK).min(n);
            let mut s = 0.0;
            for i in lo..hi {
                s += f(i);
            }
            s
        })
        .collect();
    partial.iter().sum()
}

/// Max of f(i) over 0..n with the index of the first maximum (deterministic); (-inf, 0) if empty.
pub fn max_with_index(n: usize, f: impl Fn(usize) -> Real + Sync) -> (Real, usize) {
    let nchunks = n.div_ceil(CHUNK);
    let partial: Vec<(Real, usize)> = (0..nchunks)
        .into_par_iter()
        .map(|c| {
            let lo = c * CHUNK;
            let hi = (lo + CHUNK).min(n);
            let mut best = (Real::NEG_INFINITY, lo);
            for i in lo..hi {
                let v = f(i);
                if v > best.0 {
                    best = (v, i);
                }
            }
            best
        })
        .collect();
    partial.into_iter().fold(
        (Real::NEG_INFINITY, 0),
        |a, b| if b.0 > a.0 { b } else { a },
    )
}
