//! Newtonian fluid: mu_app = mu.

use crate::sph::{Real, Rheology, RheologyInput, StateSlots};

#[derive(Clone, Debug)]
pub struct Newtonian {
    /// Dynamic viscosity, Pa s.
    pub viscosity_pa_s: Real,
}

impl Rheology for Newtonian {
    fn name(&self) -> &str {
        "newtonian"
    }
    fn apparent_viscosity(&self, _input: &RheologyInput, _state: &mut StateSlots) -> Real {
        self.viscosity_pa_s
    }
}
