//! Bingham plastic, tau = tau_0 + eta_b gammadot (the baseline of [Li2019]'s "most simulations
//! in the past literature"), with a regularised unyielded branch.
//!
//! # References
//! - [Papanastasiou1987] T.C. Papanastasiou, Flows of materials with yield, J. Rheol. 31 (1987).
//! - [Li2019] spec section 2, baseline.

use crate::sph::{Real, Rheology, RheologyInput, StateSlots};
use serde::{Deserialize, Serialize};

/// How the infinite viscosity below the yield stress is regularised.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Regularisation {
    /// Bi-viscous: mu = min(eta_b + tau_0/gammadot, max_viscosity_pa_s).
    Biviscous {
        /// Viscosity of the unyielded branch, Pa s.
        max_viscosity_pa_s: Real,
    },
    /// Papanastasiou: mu = eta_b + tau_0 (1 - exp(-m gammadot))/gammadot.
    Papanastasiou {
        /// Exponent m, s.
        exponent_s: Real,
    },
}

impl Default for Regularisation {
    fn default() -> Self {
        // Assumption (not the paper's): 1e4 Pa s unyielded viscosity.
        Regularisation::Biviscous {
            max_viscosity_pa_s: 1.0e4,
        }
    }
}

impl Regularisation {
    pub fn validate(&self) -> Result<(), String> {
        let (key, v) = match self {
            Regularisation::Biviscous { max_viscosity_pa_s } => {
                ("max_viscosity_pa_s", *max_viscosity_pa_s)
            }
            Regularisation::Papanastasiou { exponent_s } => ("exponent_s", *exponent_s),
        };
        crate::check::positive(&format!("rheology.regularisation.{key}"), v)
            .map(|_| ())
            .map_err(|e| e.to_string())
    }
}

#[derive(Clone, Debug)]
pub struct Bingham {
    /// Yield stress tau_0, Pa.
    pub yield_stress_pa: Real,
    /// Plastic viscosity eta_b, Pa s.
    pub plastic_viscosity_pa_s: Real,
    pub regularisation: Regularisation,
}

impl Bingham {
    /// Apparent viscosity at shear rate `gd` (1/s).
    pub fn viscosity_at(&self, gd: Real) -> Real {
        let (t0, eta) = (self.yield_stress_pa, self.plastic_viscosity_pa_s);
        match self.regularisation {
            Regularisation::Biviscous { max_viscosity_pa_s } => {
                if gd * (max_viscosity_pa_s - eta) <= t0 {
                    max_viscosity_pa_s.max(eta)
                } else {
                    eta + t0 / gd
                }
            }
            Regularisation::Papanastasiou { exponent_s: m } => {
                let x = m * gd;
                // (1 - exp(-x))/gd, with its limit m at gd -> 0
                let f = if x < 1e-8 {
                    m * (1.0 - 0.5 * x)
                } else {
                    -(-x).exp_m1() / gd
                };
                eta + t0 * f
            }
        }
    }
    /// Whether the bi-viscous model is on its unyielded branch at `gd`.
    pub fn unyielded(&self, gd: Real) -> bool {
        match self.regularisation {
            Regularisation::Biviscous { max_viscosity_pa_s } => {
                gd * (max_viscosity_pa_s - self.plastic_viscosity_pa_s) <= self.yield_stress_pa
            }
            Regularisation::Papanastasiou { .. } => false,
        }
    }
}

impl Rheology for Bingham {
    fn name(&self) -> &str {
        "bingham"
    }
    fn state_names(&self) -> &[&'static str] {
        &["unyielded"]
    }
    fn apparent_viscosity(&self, input: &RheologyInput, state: &mut StateSlots) -> Real {
        state[0] = if self.unyielded(input.shear_rate) {
            1.0
        } else {
            0.0
        };
        self.viscosity_at(input.shear_rate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn biviscous_limits() {
        let b = Bingham {
            yield_stress_pa: 100.0,
            plastic_viscosity_pa_s: 10.0,
            regularisation: Regularisation::Biviscous {
                max_viscosity_pa_s: 1e4,
            },
        };
        assert_eq!(b.viscosity_at(0.0), 1e4);
        // far above yield: tau = tau_0 + eta gd
        let gd = 50.0;
        assert!((b.viscosity_at(gd) * gd - (100.0 + 10.0 * gd)).abs() < 1e-9);
        // continuous at the switch gd_c = tau_0/(mu_max - eta)
        let gc = 100.0 / (1e4 - 10.0);
        assert!((b.viscosity_at(gc * (1.0 + 1e-12)) - 1e4).abs() < 1e-3);
    }

    #[test]
    fn papanastasiou_limits() {
        let b = Bingham {
            yield_stress_pa: 100.0,
            plastic_viscosity_pa_s: 10.0,
            regularisation: Regularisation::Papanastasiou { exponent_s: 1000.0 },
        };
        assert!((b.viscosity_at(0.0) - (10.0 + 100.0 * 1000.0)).abs() < 1e-6);
        let gd = 10.0;
        let tau = b.viscosity_at(gd) * gd;
        assert!((tau - (100.0 + 100.0)).abs() < 1e-6, "{tau}");
    }
}
