//! Constitutive laws that plug into the solver through [`crate::sph::Rheology`].
//!
//! `RheologyConfig` is the tagged enum the scene files use (`model = "newtonian"`, ...).

pub mod bingham;
pub mod newtonian;
pub mod settling;
pub mod vgm;

pub use bingham::{Bingham, Regularisation};
pub use newtonian::Newtonian;
pub use settling::Settling;
pub use vgm::{Restraint, Vgm, VgmParams, ZoneBox};

use crate::sph::{Real, Rheology};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Rheology as written in a scene file's `[rheology]` table.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum RheologyConfig {
    /// Newtonian fluid, tau = mu gammadot.
    Newtonian {
        /// Dynamic viscosity mu, Pa s.
        viscosity_pa_s: Real,
    },
    /// Bingham plastic, tau = tau_0 + eta_b gammadot, regularised.
    Bingham {
        /// Yield stress tau_0, Pa.
        yield_stress_pa: Real,
        /// Plastic viscosity eta_b, Pa s.
        plastic_viscosity_pa_s: Real,
        /// Regularisation of the unyielded branch (default: bi-viscous, 1000 x eta_b).
        #[serde(default)]
        regularisation: Regularisation,
    },
    /// The viscous-granular model of [Li2019] Eq. 7, with the boundary restraint (Eqs. 12-13)
    /// in `[rheology.restraint]`.
    Vgm(VgmParams),
}

impl RheologyConfig {
    /// Checks ranges; the error names the key and what was expected.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |key: &str, v: Real| {
            crate::check::non_negative(&format!("rheology.{key}"), v)
                .map(|_| ())
                .map_err(|e| e.to_string())
        };
        match self {
            RheologyConfig::Newtonian { viscosity_pa_s } => pos("viscosity_pa_s", *viscosity_pa_s),
            RheologyConfig::Bingham {
                yield_stress_pa,
                plastic_viscosity_pa_s,
                regularisation,
            } => {
                pos("yield_stress_pa", *yield_stress_pa)?;
                pos("plastic_viscosity_pa_s", *plastic_viscosity_pa_s)?;
                regularisation.validate()
            }
            RheologyConfig::Vgm(p) => p.validate().map_err(|m| format!("rheology.{m}")),
        }
    }

    pub fn build(&self) -> Arc<dyn Rheology> {
        match self.clone() {
            RheologyConfig::Newtonian { viscosity_pa_s } => Arc::new(Newtonian { viscosity_pa_s }),
            RheologyConfig::Bingham {
                yield_stress_pa,
                plastic_viscosity_pa_s,
                regularisation,
            } => Arc::new(Bingham {
                yield_stress_pa,
                plastic_viscosity_pa_s,
                regularisation,
            }),
            RheologyConfig::Vgm(params) => Arc::new(Vgm { params }),
        }
    }
}
