//! The viscous-granular model (VGM) of [Li2019] Eq. 7 with the boundary-restraint normal
//! stress of Eqs. 12-13.
//!
//! # References
//! - [Li2019] Li et al., A SPH simulation method for opening flow of fresh concrete considering
//!   boundary restraint, Constr. Build. Mater. 198 (2019) 379-389; spec sections 2-3.
//!
//! Per particle, with sigma_n from the restraint model:
//!   tau_f      = sigma_n tan(theta_f + phi) + C_w1                (failure limit)
//!   before failure (gammadot < gammadot_f):  tau = (tau_f / gammadot_f) gammadot
//!   after failure:  tau = tau_f* + eta_t gammadot,
//!     theta = theta_f exp(-kappa Gamma), Gamma = integral of gammadot dt since failure,
//!     tau_f* = sigma_n tan(theta + phi) + C_w1,  eta_t = eta / cos(theta).
//! Restraint (Eqs. 12-13): gamma = s / d_s, sigma_n = sigma_n0 - a g^2 + b g with g = min(gamma,
//! gamma_f).
//!
//! Assumptions of calib, not the paper's (each configurable, see the fields):
//! - failure is sticky (a failed particle stays on the post-failure branch);
//! - the post-failure branch, whose apparent viscosity tau_f*/gammadot + eta_t is unbounded as
//!   gammadot -> 0, is regularised bi-viscously below `regularisation_rate` (default
//!   gammadot_f): mu = tau_f*/max(gammadot, rate) + eta_t;
//! - sigma_n0 is the particle's SPH pressure clamped at zero, and sigma_n is clamped at zero;
//! - s is the path length travelled inside the restraint zone (integral of |v| dt there);
//! - the zone is a set of boxes, optionally limited to particles closer to a wall than a given
//!   distance (half the local opening).

use crate::check;
use crate::sph::{Real, Rheology, RheologyInput, StateSlots, Vec3};
use serde::{Deserialize, Serialize};

/// State slot indices (written to particle frames under these names).
pub mod slot {
    pub const FAILED: usize = 0;
    pub const STRAIN_SINCE_FAILURE: usize = 1;
    pub const THETA: usize = 2;
    pub const SIGMA_N: usize = 3;
    pub const TAU_F: usize = 4;
    pub const GAMMA: usize = 5;
    pub const ZONE_PATH: usize = 6;
    pub const IN_ZONE: usize = 7;
}

const STATE_NAMES: [&str; 8] = [
    "failed",
    "strain_since_failure",
    "theta_rad",
    "sigma_n_pa",
    "tau_f_pa",
    "restraint_gamma",
    "zone_path_m",
    "in_restraint_zone",
];

/// The VGM material parameters (Table 2 of [Li2019]).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct VgmParams {
    /// Shear strain rate at failure gammadot_f, 1/s (> 0).
    pub failure_shear_rate_per_s: Real,
    /// Essential viscosity eta, Pa s (>= 0).
    pub viscosity_pa_s: Real,
    /// Water-suction resistance C_w1, Pa (>= 0).
    pub water_suction_pa: Real,
    /// Inter-particle friction angle phi, rad, in [0, pi/2).
    pub friction_angle_rad: Real,
    /// Contact angle at failure theta_f, rad, in [0, pi/2); theta_f + phi < pi/2.
    pub contact_angle_rad: Real,
    /// Time-dependence parameter kappa (>= 0).
    pub time_dependence: Real,
    /// Whether failure is permanent (default true; an assumption, see the module doc).
    #[serde(default = "yes")]
    pub sticky_failure: bool,
    /// Shear rate below which the post-failure branch is linear, 1/s (default: gammadot_f).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub regularisation_rate_per_s: Option<Real>,
    /// The boundary-restraint model, `[rheology.restraint]` (none: sigma_n = sigma_n0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restraint: Option<Restraint>,
}

fn yes() -> bool {
    true
}

/// An axis-aligned box of the restraint zone.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ZoneBox {
    pub min_m: [Real; 3],
    pub max_m: [Real; 3],
    /// Only particles closer than this to a wall are restrained, m (default: all in the box).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_wall_distance_m: Option<Real>,
}

impl ZoneBox {
    fn contains(&self, x: Vec3, d: Real) -> bool {
        (0..3).all(|a| x[a] >= self.min_m[a] && x[a] <= self.max_m[a])
            && self.max_wall_distance_m.is_none_or(|m| d < m)
    }
}

/// The boundary-restraint model (Eqs. 12-13), `[rheology.restraint]`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Restraint {
    /// On (the paper's "b") or off ("nb": sigma_n = sigma_n0 everywhere).
    pub enabled: bool,
    /// Restraint parameter a, Pa.
    pub a_pa: Real,
    /// Restraint parameter b, Pa.
    pub b_pa: Real,
    /// Shear strain limit at failure gamma_f (the cap of Eq. 12), > 0.
    pub strain_limit: Real,
    /// The restraint zone; empty = everywhere.
    #[serde(default, rename = "zone", skip_serializing_if = "Vec::is_empty")]
    pub zones: Vec<ZoneBox>,
}

impl Restraint {
    /// Eq. 12: sigma_n from sigma_n0 and gamma = s/d_s (capped at gamma_f), clamped at zero.
    pub fn sigma_n(&self, sigma_n0: Real, gamma: Real) -> Real {
        if !self.enabled {
            return sigma_n0;
        }
        let g = gamma.min(self.strain_limit);
        (sigma_n0 - self.a_pa * g * g + self.b_pa * g).max(0.0)
    }
    fn in_zone(&self, x: Vec3, d: Real) -> bool {
        self.zones.is_empty() || self.zones.iter().any(|z| z.contains(x, d))
    }
}

/// VGM with optional restraint (in `params.restraint`).
#[derive(Clone, Debug)]
pub struct Vgm {
    pub params: VgmParams,
}

impl VgmParams {
    /// tau_f for normal stress `sigma_n` and contact angle `theta`, Pa.
    pub fn limit(&self, sigma_n: Real, theta: Real) -> Real {
        sigma_n * (theta + self.friction_angle_rad).tan() + self.water_suction_pa
    }
    /// theta after accumulated strain `gamma_acc` since failure.
    pub fn theta(&self, gamma_acc: Real) -> Real {
        self.contact_angle_rad * (-self.time_dependence * gamma_acc).exp()
    }
    fn regularisation_rate(&self) -> Real {
        self.regularisation_rate_per_s
            .unwrap_or(self.failure_shear_rate_per_s)
    }
    /// Shear stress tau (Pa) at shear rate `gd` (Eq. 7): pre-failure when `failed` is false,
    /// else post-failure after accumulated strain `gamma_acc`. The unregularised law.
    pub fn stress(&self, sigma_n: Real, gd: Real, failed: bool, gamma_acc: Real) -> Real {
        if failed {
            let th = self.theta(gamma_acc);
            self.limit(sigma_n, th) + self.viscosity_pa_s / th.cos() * gd
        } else {
            self.limit(sigma_n, self.contact_angle_rad) / self.failure_shear_rate_per_s * gd
        }
    }
    /// Apparent viscosity tau/gd, Pa s, with the post-failure regularisation.
    pub fn apparent_viscosity(
        &self,
        sigma_n: Real,
        gd: Real,
        failed: bool,
        gamma_acc: Real,
    ) -> Real {
        if failed {
            let th = self.theta(gamma_acc);
            self.limit(sigma_n, th) / gd.max(self.regularisation_rate())
                + self.viscosity_pa_s / th.cos()
        } else {
            self.limit(sigma_n, self.contact_angle_rad) / self.failure_shear_rate_per_s
        }
    }

    pub fn validate(&self) -> Result<(), String> {
        let half_pi = std::f64::consts::FRAC_PI_2 as Real;
        let finite_ge0 = |k: &str, v: Real| check::non_negative(k, v).map_err(|e| e.to_string());
        let angle = |k: &str, v: Real| {
            if v.is_finite() && (0.0..half_pi).contains(&v) {
                Ok(())
            } else {
                Err(format!("{k} = {v}: expected an angle in [0, pi/2) rad"))
            }
        };
        check::positive("failure_shear_rate_per_s", self.failure_shear_rate_per_s)
            .map_err(|e| e.to_string())?;
        finite_ge0("viscosity_pa_s", self.viscosity_pa_s)?;
        finite_ge0("water_suction_pa", self.water_suction_pa)?;
        finite_ge0("time_dependence", self.time_dependence)?;
        angle("friction_angle_rad", self.friction_angle_rad)?;
        angle("contact_angle_rad", self.contact_angle_rad)?;
        if self.friction_angle_rad + self.contact_angle_rad >= half_pi {
            return Err(format!(
                "contact_angle_rad + friction_angle_rad = {}: expected < pi/2 (tan would be \
                 infinite)",
                self.friction_angle_rad + self.contact_angle_rad
            ));
        }
        if let Some(r) = self.regularisation_rate_per_s {
            check::positive("regularisation_rate_per_s", r).map_err(|e| e.to_string())?;
        }
        if let Some(r) = &self.restraint {
            r.validate()?;
        }
        Ok(())
    }
}

impl Restraint {
    pub fn validate(&self) -> Result<(), String> {
        for (k, v) in [("a_pa", self.a_pa), ("b_pa", self.b_pa)] {
            check::finite(&format!("restraint.{k}"), v).map_err(|e| e.to_string())?;
        }
        check::positive("restraint.strain_limit", self.strain_limit).map_err(|e| e.to_string())?;
        for (i, z) in self.zones.iter().enumerate() {
            if (0..3).any(|a| {
                !(z.max_m[a] > z.min_m[a]) || !z.min_m[a].is_finite() || !z.max_m[a].is_finite()
            }) {
                return Err(format!(
                    "restraint.zone[{i}]: expected finite min_m < max_m on every axis"
                ));
            }
            if let Some(d) = z.max_wall_distance_m {
                check::positive(&format!("restraint.zone[{i}].max_wall_distance_m"), d)
                    .map_err(|e| e.to_string())?;
            }
        }
        Ok(())
    }
}

impl Rheology for Vgm {
    fn name(&self) -> &str {
        "vgm"
    }
    fn state_names(&self) -> &[&'static str] {
        &STATE_NAMES
    }
    fn initial_state(&self) -> StateSlots {
        let mut s = [0.0; crate::sph::STATE_SLOTS];
        s[slot::THETA] = self.params.contact_angle_rad;
        s
    }
    fn apparent_viscosity(&self, input: &RheologyInput, st: &mut StateSlots) -> Real {
        let p = &self.params;
        let gd = input.shear_rate;
        let d_s = input.wall_distance;
        // restraint: zone, s, gamma, sigma_n
        let sigma_n0 = input.pressure.max(0.0);
        let sigma_n = match &p.restraint {
            Some(r) if r.enabled => {
                let inside = r.in_zone(input.position, d_s);
                st[slot::IN_ZONE] = if inside { 1.0 } else { 0.0 };
                if inside {
                    st[slot::ZONE_PATH] += input.velocity.norm() * input.dt;
                    let g = if d_s > 0.0 {
                        st[slot::ZONE_PATH] / d_s
                    } else {
                        Real::INFINITY
                    };
                    st[slot::GAMMA] = g.min(r.strain_limit);
                    r.sigma_n(sigma_n0, g)
                } else {
                    st[slot::GAMMA] = 0.0;
                    sigma_n0
                }
            }
            _ => sigma_n0,
        };
        st[slot::SIGMA_N] = sigma_n;
        // failure
        let was = st[slot::FAILED] > 0.5;
        let failed = if p.sticky_failure {
            was || gd >= p.failure_shear_rate_per_s
        } else {
            gd >= p.failure_shear_rate_per_s
        };
        if failed && !was {
            st[slot::STRAIN_SINCE_FAILURE] = 0.0;
        }
        if failed {
            st[slot::STRAIN_SINCE_FAILURE] += gd * input.dt;
        }
        st[slot::FAILED] = if failed { 1.0 } else { 0.0 };
        let gacc = st[slot::STRAIN_SINCE_FAILURE];
        let theta = if failed {
            p.theta(gacc)
        } else {
            p.contact_angle_rad
        };
        st[slot::THETA] = theta;
        st[slot::TAU_F] = p.limit(sigma_n, theta);
        p.apparent_viscosity(sigma_n, gd, failed, gacc)
    }
}

impl VgmParams {
    /// Table 2 of [Li2019], series 2, without the restraint: the rheology tests' material.
    #[cfg(test)]
    pub(crate) fn series2() -> VgmParams {
        VgmParams {
            failure_shear_rate_per_s: 0.51,
            viscosity_pa_s: 600.0,
            water_suction_pa: 216.0,
            friction_angle_rad: 0.20,
            contact_angle_rad: 0.27,
            time_dependence: 0.3,
            sticky_failure: true,
            regularisation_rate_per_s: None,
            restraint: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::Sym3;

    fn series2() -> VgmParams {
        VgmParams::series2()
    }

    fn input(gd: Real, p: Real, d: Real, v: Real, dt: Real) -> RheologyInput {
        RheologyInput {
            position: Vec3::new(0.0, 0.0, 0.0),
            velocity: Vec3::new(v, 0.0, 0.0),
            strain_rate: Sym3::default(),
            shear_rate: gd,
            pressure: p,
            wall_distance: d,
            path_length: 0.0,
            dt,
            time: 0.0,
            rest_density: 2338.5,
        }
    }

    #[test]
    fn pre_failure_branch_is_linear_with_slope_tau_f_over_gd_f() {
        let p = series2();
        let sn = 3000.0;
        let tau_f = sn * (0.27f64 + 0.20).tan() + 216.0;
        for gd in [0.0, 0.1, 0.3, 0.5] {
            let t = p.stress(sn, gd, false, 0.0);
            assert!((t - tau_f / 0.51 * gd).abs() <= 1e-12 * tau_f, "{gd} {t}");
            if gd > 0.0 {
                assert!((p.apparent_viscosity(sn, gd, false, 0.0) * gd - t).abs() < 1e-9 * tau_f);
            }
        }
        // reaches tau_f exactly at gd_f
        assert!((p.stress(sn, 0.51, false, 0.0) - tau_f).abs() < 1e-9 * tau_f);
    }

    #[test]
    fn post_failure_branch_and_the_jump_at_failure() {
        let p = series2();
        let sn = 3000.0;
        let tau_f = p.limit(sn, 0.27);
        // at failure (Gamma = 0) the post branch is tau_f + eta/cos(theta_f) gd_f: the law
        // jumps by exactly eta_t gd_f there (discontinuous, as Eq. 7 gives)
        let post = p.stress(sn, 0.51, true, 0.0);
        let jump = 600.0 / (0.27f64).cos() * 0.51;
        assert!(
            (post - tau_f - jump).abs() < 1e-9 * tau_f,
            "{post} {tau_f} {jump}"
        );
        // above the regularisation rate the apparent viscosity is exactly tau/gd
        for gd in [0.51, 1.0, 5.0, 20.0] {
            let t = p.stress(sn, gd, true, 0.7);
            let mu = p.apparent_viscosity(sn, gd, true, 0.7);
            assert!((mu * gd - t).abs() < 1e-9 * t, "{gd}");
        }
        // below it, linear and continuous at the regularisation rate
        let mu_c = p.apparent_viscosity(sn, 0.51, true, 0.7);
        assert_eq!(p.apparent_viscosity(sn, 0.1, true, 0.7), mu_c);
        assert_eq!(p.apparent_viscosity(sn, 0.0, true, 0.7), mu_c);
    }

    #[test]
    fn theta_decays_exponentially_with_strain() {
        let p = series2();
        assert_eq!(p.theta(0.0), 0.27);
        for g in [0.5, 1.0, 3.0, 10.0] {
            let th = p.theta(g);
            assert!((th - 0.27 * (-0.3 * g as Real).exp()).abs() < 1e-15);
        }
        assert!(p.theta(1e3) < 1e-100);
        // so tau_f* falls towards sigma_n tan(phi) + C_w1 and eta_t towards eta
        let sn = 2000.0;
        let inf = p.stress(sn, 1.0, true, 1e3);
        assert!((inf - (sn * (0.20f64).tan() + 216.0 + 600.0)).abs() < 1e-9);
    }

    #[test]
    fn failure_transition_is_sticky_and_strain_accumulates() {
        let v = Vgm { params: series2() };
        let mut st = v.initial_state();
        let dt = 0.01;
        // below gd_f: not failed
        let mu0 = v.apparent_viscosity(&input(0.5, 1000.0, 0.1, 0.0, dt), &mut st);
        assert_eq!(st[slot::FAILED], 0.0);
        assert!((mu0 - v.params.limit(1000.0, 0.27) / 0.51).abs() < 1e-9);
        // at gd_f: fails; Gamma = gd dt
        v.apparent_viscosity(&input(0.51, 1000.0, 0.1, 0.0, dt), &mut st);
        assert_eq!(st[slot::FAILED], 1.0);
        assert!((st[slot::STRAIN_SINCE_FAILURE] - 0.51 * dt).abs() < 1e-15);
        // back below: still failed (sticky), strain keeps accumulating
        v.apparent_viscosity(&input(0.2, 1000.0, 0.1, 0.0, dt), &mut st);
        assert_eq!(st[slot::FAILED], 1.0);
        assert!((st[slot::STRAIN_SINCE_FAILURE] - 0.71 * dt).abs() < 1e-15);
        let th = st[slot::THETA];
        assert!((th - 0.27 * (-0.3 * 0.71 * dt).exp()).abs() < 1e-15);
        // not sticky: returns to the pre-failure branch
        let mut p = series2();
        p.sticky_failure = false;
        let v2 = Vgm { params: p };
        let mut st = v2.initial_state();
        v2.apparent_viscosity(&input(1.0, 1000.0, 0.1, 0.0, dt), &mut st);
        assert_eq!(st[slot::FAILED], 1.0);
        v2.apparent_viscosity(&input(0.1, 1000.0, 0.1, 0.0, dt), &mut st);
        assert_eq!(st[slot::FAILED], 0.0);
    }

    fn restraint(enabled: bool) -> Restraint {
        Restraint {
            enabled,
            a_pa: 1100.0,
            b_pa: 1200.0,
            strain_limit: 0.55,
            zones: vec![],
        }
    }

    #[test]
    fn sigma_n_along_a_prescribed_path_is_eq12() {
        let v = Vgm {
            params: VgmParams {
                restraint: Some(restraint(true)),
                ..series2()
            },
        };
        let mut st = v.initial_state();
        let (dt, speed, d_s, p0) = (0.001, 0.2, 0.03, 2500.0);
        for k in 1..=200 {
            v.apparent_viscosity(&input(0.1, p0, d_s, speed, dt), &mut st);
            let s = speed * dt * k as Real;
            let g = (s / d_s).min(0.55);
            let expect = p0 - 1100.0 * g * g + 1200.0 * g;
            assert!(
                (st[slot::SIGMA_N] - expect).abs() <= 1e-12 * expect,
                "step {k}: {} vs {expect}",
                st[slot::SIGMA_N]
            );
            assert!((st[slot::ZONE_PATH] - s).abs() < 1e-12);
        }
        // past gamma_f it stays at the cap value
        let cap = p0 - 1100.0 * 0.55 * 0.55 + 1200.0 * 0.55;
        assert!((st[slot::SIGMA_N] - cap).abs() < 1e-9);
    }

    #[test]
    fn restraint_off_equals_sigma_n0() {
        for r in [None, Some(restraint(false))] {
            let v = Vgm {
                params: VgmParams {
                    restraint: r,
                    ..series2()
                },
            };
            let mut st = v.initial_state();
            for k in 0..50 {
                let p0 = 100.0 * k as Real;
                v.apparent_viscosity(&input(0.1, p0, 0.01, 0.5, 0.01), &mut st);
                assert_eq!(st[slot::SIGMA_N], p0);
            }
            // negative pressure clamps to zero
            v.apparent_viscosity(&input(0.1, -50.0, 0.01, 0.5, 0.01), &mut st);
            assert_eq!(st[slot::SIGMA_N], 0.0);
        }
    }

    #[test]
    fn zone_limits_the_restraint() {
        let mut r = restraint(true);
        r.zones = vec![ZoneBox {
            min_m: [0.0, 0.0, 0.0],
            max_m: [1.0, 1.0, 1.0],
            max_wall_distance_m: Some(0.03),
        }];
        let v = Vgm {
            params: VgmParams {
                restraint: Some(r),
                ..series2()
            },
        };
        let mut st = v.initial_state();
        let mut inp = input(0.1, 1000.0, 0.05, 1.0, 0.01);
        inp.position = Vec3::new(0.5, 0.5, 0.5);
        v.apparent_viscosity(&inp, &mut st); // too far from the wall
        assert_eq!(st[slot::SIGMA_N], 1000.0);
        assert_eq!(st[slot::ZONE_PATH], 0.0);
        inp.wall_distance = 0.02;
        v.apparent_viscosity(&inp, &mut st);
        assert_eq!(st[slot::IN_ZONE], 1.0);
        assert!(st[slot::SIGMA_N] > 1000.0);
        inp.position = Vec3::new(1.5, 0.5, 0.5); // left the box
        v.apparent_viscosity(&inp, &mut st);
        assert_eq!(st[slot::SIGMA_N], 1000.0);
    }

    #[test]
    fn validation_names_the_key() {
        let mut p = series2();
        p.contact_angle_rad = 1.6;
        assert!(p.validate().unwrap_err().contains("contact_angle_rad"));
        let mut p = series2();
        p.viscosity_pa_s = -1.0;
        assert!(p.validate().unwrap_err().contains("viscosity_pa_s"));
        let mut p = series2();
        p.friction_angle_rad = 1.0;
        p.contact_angle_rad = 0.8;
        assert!(p.validate().unwrap_err().contains("pi/2"));
    }
}
