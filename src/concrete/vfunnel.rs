//! The V-funnel of [Li2019] (spec section 6): a trapezoidal hopper over a straight outlet,
//! extruded through its depth, shut by a trap door that opens at t = 0; the material leaving
//! the outlet is weighed. [`VFunnelSpec::scene`] builds the scene value.

use super::geometry::{
    check_times, generated_scene, less_than, non_negative, positive, GeometryError,
};
use crate::scene::schema::{Axis, SolidSpec, StopSpec};
use crate::scene::{Material, SceneSpec};
use crate::sph::Real;
use serde::{Deserialize, Serialize};

/// V-funnel: a trapezoidal hopper over a straight outlet section, extruded through its depth;
/// a trap door under the outlet opens at t = 0; material leaving the outlet is weighed.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct VFunnelSpec {
    pub top_width_m: Real,
    pub outlet_width_m: Real,
    pub depth_m: Real,
    pub taper_height_m: Real,
    pub outlet_height_m: Real,
    /// Fill level above the outlet's bottom, m (at most the rim).
    pub fill_height_m: Real,
    /// Time at rest with the door shut before t = 0, s (>= 0).
    #[serde(default)]
    pub settle_s: Real,
    /// Newtonian viscosity while settling, Pa s (default 100; see `rheology::settling`).
    #[serde(default = "super::geometry::default_settle_viscosity")]
    pub settle_viscosity_pa_s: Real,
    /// Simulated time after the opening, s (the run stops earlier once empty or at rest).
    pub end_time_s: Real,
    /// How far below the outlet's bottom a falling particle is removed and weighed, m (>= 0;
    /// default [`DEFAULT_REMOVAL_DEPTH_M`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub removal_depth_m: Option<Real>,
}

/// The default of [`VFunnelSpec::removal_depth_m`]: 60 mm below the outlet, the same at every
/// dx. An assumption of calib's (the spec: a particle that leaves through the outlet is
/// removed). Until stop 23 the plane lay at twice the door's thickness, 6 dx: the jet hanging
/// from the outlet was 120 mm long at 20 mm and 60 mm at 10 mm. The jet pulls on the outflow
/// through the VGM's viscous stress, and its particles, falling at up to 1.7 m/s, set the
/// CFL step. Series 2, restraint on, 20 / 15 / 10 mm (`calib converge vfunnel --mix series2
/// --restraint on --geometry G`, G with `removal_depth_m`; stop 24's time-step rules): 6 dx
/// 11.51 / 12.09 / 11.88 s (spread 2.4 %), 60 mm 11.93 / 12.08 / 11.88 s (0.8 %), at the
/// outlet's bottom (0) 12.30 / 12.59 / 11.40 s (5.0 %). 60 mm is the old plane at the
/// paper's 10 mm, so runs at 10 mm are unchanged by it.
pub const DEFAULT_REMOVAL_DEPTH_M: Real = 0.06;

impl VFunnelSpec {
    pub fn validate(&self) -> Result<(), GeometryError> {
        if let Some(d) = self.removal_depth_m {
            non_negative("removal_depth_m", d)?;
        }
        positive("top_width_m", self.top_width_m)?;
        positive("outlet_width_m", self.outlet_width_m)?;
        positive("depth_m", self.depth_m)?;
        positive("taper_height_m", self.taper_height_m)?;
        non_negative("outlet_height_m", self.outlet_height_m)?;
        positive("fill_height_m", self.fill_height_m)?;
        check_times((self.settle_s, self.settle_viscosity_pa_s), self.end_time_s)?;
        less_than(
            "outlet_width_m",
            self.outlet_width_m,
            "top_width_m",
            self.top_width_m,
        )?;
        let rim = self.outlet_height_m + self.taper_height_m;
        crate::check::at_most(
            "fill_height_m",
            self.fill_height_m,
            rim + 1e-12,
            &format!("the rim, outlet_height_m + taper_height_m = {rim}"),
        )?;
        Ok(())
    }

    /// The inner volume below the fill level, m^3.
    pub fn fill_volume_m3(&self) -> Real {
        let (wo, wt, ho, ht) = (
            self.outlet_width_m,
            self.top_width_m,
            self.outlet_height_m,
            self.taper_height_m,
        );
        let f = self.fill_height_m;
        let area = if f <= ho {
            wo * f
        } else {
            let z = (f - ho).min(ht);
            let w = wo + (wt - wo) * z / ht;
            wo * ho + 0.5 * (wo + w) * z
        };
        area * self.depth_m
    }

    /// The scene at spacing `dx` (m) filled with `material`: the funnel (a prism open at the
    /// outlet and the top), the trap door (as thick as the boundary layers, removed at t = 0),
    /// the fill, the outlet below the door, and the stop once empty or at rest.
    pub fn scene(&self, dx: Real, h_over_dx: Real, material: Material) -> SceneSpec {
        let (wo, wt, d) = (self.outlet_width_m, self.top_width_m, self.depth_m);
        let (ho, ht) = (self.outlet_height_m, self.taper_height_m);
        let rim = ho + ht;
        let (a, b, c, e) = (-0.5 * wo, 0.5 * wo, 0.5 * wt, -0.5 * wt);
        // t: the door's thickness
        let (mut s, t) = generated_scene(
            "vfunnel",
            dx,
            h_over_dx,
            (self.settle_s, self.settle_viscosity_pa_s),
            self.end_time_s,
            material,
        );
        s.stop = Some(StopSpec {
            when_fluid_gone: Some(true),
            kinetic_energy_below_j: Some(1e-6),
            fluid_fraction_below: None,
            min_time_s: 1.0,
        });
        s.solids = vec![
            SolidSpec::prism(
                "funnel",
                Axis::Y,
                vec![[a, 0.0], [b, 0.0], [b, ho], [c, rim], [e, rim], [a, ho]],
                (0.0, d),
                vec![0, 3],
            ),
            SolidSpec::gate(
                "trap door",
                0.0,
                [-0.5 * wo - t, -t, -0.5 * t],
                [wo + 2.0 * t, 0.0, 0.0],
                [0.0, d + 2.0 * t, 0.0],
            ),
        ];
        s.fill([e, 0.0, 0.0], [c, d, self.fill_height_m]);
        let depth = self.removal_depth_m.unwrap_or(DEFAULT_REMOVAL_DEPTH_M);
        s.outlet([0.0, 0.0, -depth], [0.0, 0.0, -1.0]);
        s
    }

    /// The restraint zone: the whole funnel (spec section 3's default).
    pub fn restraint_zone(&self) -> Vec<crate::rheology::ZoneBox> {
        vec![crate::rheology::ZoneBox {
            min_m: [-0.5 * self.top_width_m, 0.0, 0.0],
            max_m: [
                0.5 * self.top_width_m,
                self.depth_m,
                self.outlet_height_m + self.taper_height_m,
            ],
            max_wall_distance_m: None,
        }]
    }
}
