//! calib: calibrate and study fresh-concrete flow with an embedded 3D SPH solver.
//!
//! Layers point one way: `sph` <- `rheology` <- `scene` <- ... <- `cli` (see ARCHITECTURE.md).

// `!(x > 0.0)` is deliberate throughout: it is true for NaN, which must be rejected too.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod bench;
pub mod calibrate;
pub mod case;
pub mod check;
pub mod choice;
pub mod cli;
pub mod concrete;
pub mod converge;
pub mod output;
pub mod report;
pub mod rheology;
pub mod scene;
pub mod sph;
pub mod study;
pub mod sweep;
