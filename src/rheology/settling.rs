//! A settling phase before the material's own law takes over.
//!
//! Why: a fluid lattice does not fit a sloped container. The particles whose centres lie less
//! than the clearance from a sloped wall are dropped, so the layer next to it is on average
//! about one spacing from the wall instead of half a spacing, while the particle mass holds the
//! container's volume (`scene/build.rs`, fill by volume). The lattice then starts a few per cent
//! denser than rest (measured in the JSCE V-funnel: +6 to +7 % at dx = 15 mm, median summation
//! density 2470-2510 against 2338.5 kg/m^3). A material whose strength grows with pressure
//! (the VGM, Eq. 7 of [Li2019]) cannot relax that: the pressure that should expand the lattice
//! (60-175 kPa where 5-9 kPa is hydrostatic) raises its viscosity to 3e4-1.7e5 Pa s, which
//! stops the expansion, and the funnel jams until the over-density has crept away, for a time
//! that grows with dx (1.5 s at 15 mm, 0.5 s at 10 mm on series 2).
//!
//! The remedy is the usual one of SPH practice, an initial relaxation: before `until_s` (the
//! gates' opening), the fluid is Newtonian with a settling viscosity, so it packs itself
//! against the walls at rest density and comes to rest; from `until_s` on, the material's own
//! law acts, with its history state starting fresh (a particle's failure, strain and restraint
//! path are counted from the opening, as the paper's time zero is the opening, spec section 1).
//! Assumption of calib, not the paper's (which says nothing of how its particles were placed);
//! `[settling]` in a scene file, `settle_s` and `settle_viscosity_pa_s` in a test geometry.
//!
//! # References
//! - [Li2019] Li et al., Constr. Build. Mater. 198 (2019) 379-389.

use crate::sph::{Real, Rheology, RheologyInput, StateSlots};
use std::sync::Arc;

/// `inner`'s law from `until_s` on; Newtonian `viscosity_pa_s` before, with `inner`'s initial
/// state kept (so its history starts at `until_s`).
pub struct Settling {
    pub inner: Arc<dyn Rheology>,
    /// Viscosity while settling, Pa s.
    pub viscosity_pa_s: Real,
    /// End of the settling phase, s (simulated time).
    pub until_s: Real,
}

impl Rheology for Settling {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn state_names(&self) -> &[&'static str] {
        self.inner.state_names()
    }
    fn initial_state(&self) -> StateSlots {
        self.inner.initial_state()
    }
    fn apparent_viscosity(&self, input: &RheologyInput, state: &mut StateSlots) -> Real {
        if input.time < self.until_s {
            *state = self.inner.initial_state();
            self.viscosity_pa_s
        } else {
            self.inner.apparent_viscosity(input, state)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::{Sym3, Vec3};

    fn input(time: Real, shear_rate: Real) -> RheologyInput {
        RheologyInput {
            position: Vec3::ZERO,
            velocity: Vec3::ZERO,
            strain_rate: Sym3::default(),
            shear_rate,
            pressure: 0.0,
            wall_distance: Real::INFINITY,
            path_length: 0.0,
            dt: 1e-3,
            time,
            rest_density: 1000.0,
        }
    }

    #[test]
    fn newtonian_before_the_opening_and_the_inner_law_after_with_fresh_history() {
        let vgm = crate::rheology::Vgm {
            params: crate::rheology::VgmParams::series2(),
        };
        let inner: Arc<dyn Rheology> = Arc::new(vgm);
        let s = Settling {
            inner: inner.clone(),
            viscosity_pa_s: 3.0,
            until_s: 0.0,
        };
        let mut st = s.initial_state();
        // settling: Newtonian, and a shear rate above gammadot_f leaves no failure behind
        assert_eq!(s.apparent_viscosity(&input(-0.1, 2.0), &mut st), 3.0);
        assert_eq!(st, inner.initial_state());
        // from the opening on: the inner law, from its initial state
        let mut st_inner = inner.initial_state();
        let after = s.apparent_viscosity(&input(0.0, 0.1), &mut st);
        assert_eq!(
            after,
            inner.apparent_viscosity(&input(0.0, 0.1), &mut st_inner)
        );
        assert_eq!(st, st_inner);
        // pre-failure branch of Eq. 7 at p = 0: tau_f / gammadot_f
        assert!((after - 216.0 / 0.51).abs() < 1e-9, "{after}");
    }
}
