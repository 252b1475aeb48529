//! Viscosity integrators.
pub mod wall_slip;
pub mod weiler2018;
pub use weiler2018::Weiler2018;
