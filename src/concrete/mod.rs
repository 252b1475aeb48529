//! Fresh-concrete physics on the SPH core: mixes, the V-funnel and L-box geometries, and the
//! case ("simulate(case) -> curves") that calibration and studies use.
//!
//! The SPH core knows nothing of this module; the VGM law and the restraint plug in through
//! [`crate::sph::Rheology`] ([`crate::rheology::vgm`]), wall slip through the scene's
//! `[wall_slip]` table.

pub mod case;
pub mod geometry;
pub mod mix;

pub use case::{interp, ConcreteCase, ConcreteError, Material, Outcome};
pub use geometry::{BarLayout, BarsSpec, GeometryError, LBoxSpec, TestSpec, VFunnelSpec};
pub use mix::{Mix, MixBook, MixError, NamedMix};
