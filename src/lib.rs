//! calib: calibrate and study fresh-concrete flow with an embedded 3D SPH solver.
//!
//! Layers point one way: `sph` <- `rheology` <- `scene` <- ... <- `cli` (see ARCHITECTURE.md).

pub mod case;
pub mod cli;
pub mod output;
pub mod rheology;
pub mod scene;
pub mod sph;
