//! The plug-in point for constitutive laws: a generalised Newtonian apparent viscosity as a pure
//! function of the particle's kinematics and its own Lagrangian history state.

use super::{Real, Sym3, Vec3};

/// Number of per-particle state slots a rheology may use (history, and quantities to output).
pub const STATE_SLOTS: usize = 8;
/// Per-particle rheology state; travels with the particle.
pub type StateSlots = [Real; STATE_SLOTS];

/// What a rheology sees of one particle in one step.
#[derive(Clone, Copy, Debug)]
pub struct RheologyInput {
    /// Position, m, and velocity, m/s (at the start of the step).
    pub position: Vec3,
    pub velocity: Vec3,
    /// Strain-rate tensor D = (grad v + grad v^T)/2, 1/s.
    pub strain_rate: Sym3,
    /// Shear rate gammadot = sqrt(2 D:D), 1/s.
    pub shear_rate: Real,
    /// The particle's pressure, Pa (may be negative for WCSPH).
    pub pressure: Real,
    /// Distance to the nearest solid surface, m (infinite when the scene gives no distance field).
    pub wall_distance: Real,
    /// Path length travelled since the start, integral of |v| dt, m.
    pub path_length: Real,
    /// Current time step, s, and simulated time, s.
    pub dt: Real,
    pub time: Real,
    /// Rest density, kg/m^3.
    pub rest_density: Real,
}

/// A constitutive law. Implementations must be pure functions of `input` and `state`: no
/// interior mutability, so results do not depend on evaluation order or thread count.
pub trait Rheology: Send + Sync {
    /// Short name (for manifests and output).
    fn name(&self) -> &str;
    /// Names of the state slots used (at most [`STATE_SLOTS`]); written to particle frames.
    fn state_names(&self) -> &[&'static str] {
        &[]
    }
    fn initial_state(&self) -> StateSlots {
        [0.0; STATE_SLOTS]
    }
    /// Apparent viscosity mu_app = tau(gammadot, state)/gammadot, Pa s, with the state updated
    /// for this step. Must return a finite value >= 0 for any finite input.
    fn apparent_viscosity(&self, input: &RheologyInput, state: &mut StateSlots) -> Real;
}
