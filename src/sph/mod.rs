//! The SPH solver core. It knows nothing of concrete, calibration, files or the CLI: a scene
//! arrives as a [`WorldSetup`] value, rheology plugs in through the [`Rheology`] trait, and
//! results leave through [`World`]'s accessors and the per-output [`Sample`]s.
//!
//! # References
//! - [BK17] J. Bender, D. Koschier, Divergence-free SPH for incompressible and viscous fluids,
//!   IEEE TVCG 23(3) (2017) 1193-1206 (DFSPH).
//! - [Weiler2018] M. Weiler, D. Koschier, M. Brand, J. Bender, A physically consistent implicit
//!   viscosity solver for SPH fluids, CGF 37(2) (2018).
//! - [Akinci2012] N. Akinci et al., Versatile rigid-fluid coupling for incompressible SPH,
//!   ACM TOG 31(4) (2012).
//! - [Molteni2009] D. Molteni, A. Colagrossi, A simple procedure to improve the pressure
//!   evaluation in hydrodynamic context using the SPH, CPC 180 (2009) (delta-SPH).

pub mod boundary;
pub mod coarse;
pub mod counters;
pub mod fluid;
pub mod kernel;
pub mod linsolve;
pub mod neighbors;
pub mod pressure;
pub mod reduce;
pub mod rheology;
pub mod setup;
pub mod strain_rate;
pub mod vec3;
pub mod viscosity;
pub mod world;

/// The one floating-point type of the solver.
pub type Real = f64;

pub use rheology::{Rheology, RheologyInput, StateSlots, STATE_SLOTS};
pub use setup::*;
pub use vec3::{Sym3, Vec3};
pub use world::{Sample, SphError, StepReport, World};
