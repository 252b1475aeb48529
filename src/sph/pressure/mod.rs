//! Pressure integrators: DFSPH (default) and WCSPH (reference).
pub mod dfsph;
pub mod wcsph;
pub use dfsph::Dfsph;
pub use wcsph::Wcsph;

use crate::sph::neighbors::PairList;
use crate::sph::Real;

/// Neighbourhood of the fluid: fluid-fluid and fluid-boundary pairs, boundary volumes.
pub struct Hood<'a> {
    pub fluid: &'a PairList,
    pub boundary: &'a PairList,
    /// Boundary particle volumes V_b, m^3 [Akinci2012].
    pub boundary_volume: &'a [Real],
}
