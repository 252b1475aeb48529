//! The two test geometries of [Li2019] as a few parameters, turned into scene files: the
//! V-funnel and the L-box with a bar mesh (spec section 6). Presets live in
//! `studies/geometry/*.toml`; a user edits a copy and passes it with `--geometry`.

use crate::scene::SceneSpec;
use crate::sph::Real;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

pub const VFUNNEL_JSCE: &str = include_str!("../../studies/geometry/vfunnel_jsce.toml");
pub const VFUNNEL_EFNARC: &str = include_str!("../../studies/geometry/vfunnel_efnarc.toml");
pub const LBOX: &str = include_str!("../../studies/geometry/lbox.toml");

/// A test geometry, tagged by `test`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "test", rename_all = "snake_case", deny_unknown_fields)]
pub enum TestSpec {
    Vfunnel(VFunnelSpec),
    Lbox(LBoxSpec),
}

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
    #[serde(default = "default_settle_viscosity")]
    pub settle_viscosity_pa_s: Real,
    /// Simulated time after the opening, s (the run stops earlier once empty or at rest).
    pub end_time_s: Real,
}

/// Bars standing across the width of the L-box trough.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BarsSpec {
    /// Bars per row across the width. Without `gap_m`, the gaps bar-bar and bar-wall are all
    /// equal: (width - columns d) / (columns + 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub columns: Option<u32>,
    /// Clear gap between neighbouring bars, m: the row is centred and the bar-wall gaps follow.
    /// Without `columns`, as many columns as fit with bar-wall gaps >= this gap.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gap_m: Option<Real>,
    /// Rows of bars along the flow (0: no bars).
    pub rows: u32,
    pub diameter_m: Real,
    /// Distance between rows (axis to axis), m.
    pub row_pitch_m: Real,
    /// The first row's axis downstream of the gate, m.
    pub first_row_m: Real,
}

/// L-box: a filled tower, a gate, a horizontal trough with rows of vertical bars.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LBoxSpec {
    pub width_m: Real,
    pub tower_length_m: Real,
    pub tower_height_m: Real,
    pub trough_height_m: Real,
    pub trough_length_m: Real,
    pub fill_height_m: Real,
    #[serde(default)]
    pub settle_s: Real,
    /// Newtonian viscosity while settling, Pa s (default 100; see `rheology::settling`).
    #[serde(default = "default_settle_viscosity")]
    pub settle_viscosity_pa_s: Real,
    pub end_time_s: Real,
    /// Speed below which a particle between the gate and the first row counts as stopped, m/s.
    pub stopped_speed_m_s: Real,
    pub bars: BarsSpec,
}

/// 100 Pa s: about a tenth of the VGM's pre-failure viscosity at rest near the free surface
/// (C_w1 / gammadot_f = 216 / 0.51 = 424 Pa s for series 2) and 1e2-1e3 below the one the
/// over-dense lattice reaches, so the lattice packs within a few tenths of a second, while the
/// motion this starts is damped within about rho L^2 / mu = 0.13 s across a 75 mm funnel.
fn default_settle_viscosity() -> Real {
    100.0
}

/// The resolved bar layout.
#[derive(Clone, Debug, PartialEq)]
pub struct BarLayout {
    pub columns: u32,
    /// Clear gap bar-bar, m (equal to `wall_gap_m` for equal gaps).
    pub gap_m: Real,
    /// Clear gap bar-wall, m.
    pub wall_gap_m: Real,
    /// Bar axes across the width (y), m.
    pub y_m: Vec<Real>,
    /// Row axes along the flow (x), m.
    pub x_m: Vec<Real>,
}

/// A geometry that cannot be built: `key` and what was expected.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
#[error("{key}: {message}")]
pub struct GeometryError {
    pub key: String,
    pub message: String,
}

fn gerr(key: &str, message: impl Into<String>) -> GeometryError {
    GeometryError {
        key: key.to_string(),
        message: message.into(),
    }
}

fn positive(key: &str, v: Real) -> Result<(), GeometryError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(gerr(key, format!("= {v}: expected a finite value > 0")))
    }
}

fn non_negative(key: &str, v: Real) -> Result<(), GeometryError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(gerr(key, format!("= {v}: expected a finite value >= 0")))
    }
}

impl TestSpec {
    /// Parses a geometry file's text; errors carry the toml crate's line and key.
    pub fn parse(text: &str) -> Result<TestSpec, String> {
        toml::from_str(text).map_err(|e| e.to_string().trim_end().to_string())
    }
    pub fn preset(name: &str) -> Option<TestSpec> {
        let text = match name {
            "vfunnel" | "vfunnel_jsce" | "jsce" => VFUNNEL_JSCE,
            "vfunnel_efnarc" | "efnarc" => VFUNNEL_EFNARC,
            "lbox" => LBOX,
            _ => return None,
        };
        Some(TestSpec::parse(text).expect("shipped geometry presets parse"))
    }
    pub fn kind(&self) -> &'static str {
        match self {
            TestSpec::Vfunnel(_) => "vfunnel",
            TestSpec::Lbox(_) => "lbox",
        }
    }
    pub fn end_time_s(&self) -> Real {
        match self {
            TestSpec::Vfunnel(v) => v.end_time_s,
            TestSpec::Lbox(l) => l.end_time_s,
        }
    }
    pub fn validate(&self) -> Result<(), GeometryError> {
        match self {
            TestSpec::Vfunnel(v) => v.validate(),
            TestSpec::Lbox(l) => l.validate().map(|_| ()),
        }
    }
}

impl VFunnelSpec {
    pub fn validate(&self) -> Result<(), GeometryError> {
        positive("top_width_m", self.top_width_m)?;
        positive("outlet_width_m", self.outlet_width_m)?;
        positive("depth_m", self.depth_m)?;
        positive("taper_height_m", self.taper_height_m)?;
        non_negative("outlet_height_m", self.outlet_height_m)?;
        positive("fill_height_m", self.fill_height_m)?;
        non_negative("settle_s", self.settle_s)?;
        positive("settle_viscosity_pa_s", self.settle_viscosity_pa_s)?;
        positive("end_time_s", self.end_time_s)?;
        if self.outlet_width_m >= self.top_width_m {
            return Err(gerr(
                "outlet_width_m",
                format!(
                    "= {}: expected less than top_width_m = {}",
                    self.outlet_width_m, self.top_width_m
                ),
            ));
        }
        let rim = self.outlet_height_m + self.taper_height_m;
        if self.fill_height_m > rim + 1e-12 {
            return Err(gerr(
                "fill_height_m",
                format!(
                    "= {}: expected at most the rim, outlet_height_m + taper_height_m = {rim}",
                    self.fill_height_m
                ),
            ));
        }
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

    /// The scene (geometry, outlet, stop conditions) at spacing `dx`; the material is filled
    /// in by the caller. `layers` is the boundary layer count (the door is that thick).
    pub fn scene_toml(&self, dx: Real, h_over_dx: Real) -> String {
        let (wo, wt, d) = (self.outlet_width_m, self.top_width_m, self.depth_m);
        let (ho, ht) = (self.outlet_height_m, self.taper_height_m);
        let rim = ho + ht;
        let layers = (2.0 * h_over_dx).ceil();
        let t = layers * dx; // door thickness
        let mut s = String::new();
        let _ = write!(
            s,
            r#"{header}
[stop]
when_fluid_gone = true
kinetic_energy_below_j = 1e-6
min_time_s = 1.0

[[solid]]
name = "funnel"
kind = "prism"
axis = "y"
polygon_m = [[{a}, 0.0], [{b}, 0.0], [{b}, {ho}], [{c}, {rim}], [{e}, {rim}], [{a}, {ho}]]
from_m = 0.0
to_m = {d}
open_edges = [0, 3]

[[solid]]
name = "trap door"
kind = "rectangle"
remove_at_s = 0.0
corner_m = [{dl}, {dy0}, {dz}]
edge1_m = [{dw}, 0.0, 0.0]
edge2_m = [0.0, {dyw}, 0.0]

[[fluid_block]]
min_m = [{e}, 0.0, 0.0]
max_m = [{c}, {d}, {fill}]

[[outlet]]
point_m = [0.0, 0.0, {zo}]
normal = [0.0, 0.0, -1.0]
"#,
            header = scene_header(
                "vfunnel",
                dx,
                h_over_dx,
                self.settle_s,
                self.settle_viscosity_pa_s,
                self.end_time_s
            ),
            a = -0.5 * wo,
            b = 0.5 * wo,
            c = 0.5 * wt,
            e = -0.5 * wt,
            dl = -0.5 * wo - t,
            dw = wo + 2.0 * t,
            dy0 = -t,
            dyw = d + 2.0 * t,
            dz = -0.5 * t,
            fill = self.fill_height_m,
            zo = -2.0 * t,
        );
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

impl LBoxSpec {
    pub fn validate(&self) -> Result<BarLayout, GeometryError> {
        positive("width_m", self.width_m)?;
        positive("tower_length_m", self.tower_length_m)?;
        positive("tower_height_m", self.tower_height_m)?;
        positive("trough_height_m", self.trough_height_m)?;
        positive("trough_length_m", self.trough_length_m)?;
        positive("fill_height_m", self.fill_height_m)?;
        non_negative("settle_s", self.settle_s)?;
        positive("settle_viscosity_pa_s", self.settle_viscosity_pa_s)?;
        positive("end_time_s", self.end_time_s)?;
        positive("stopped_speed_m_s", self.stopped_speed_m_s)?;
        if self.trough_height_m >= self.tower_height_m {
            return Err(gerr(
                "trough_height_m",
                format!(
                    "= {}: expected less than tower_height_m = {}",
                    self.trough_height_m, self.tower_height_m
                ),
            ));
        }
        if self.fill_height_m > self.tower_height_m {
            return Err(gerr(
                "fill_height_m",
                format!(
                    "= {}: expected at most tower_height_m = {}",
                    self.fill_height_m, self.tower_height_m
                ),
            ));
        }
        self.layout()
    }

    /// Bar positions from the columns or the gap; errors when they do not fit.
    pub fn layout(&self) -> Result<BarLayout, GeometryError> {
        let b = &self.bars;
        let w = self.width_m;
        if b.rows == 0 {
            return Ok(BarLayout {
                columns: 0,
                gap_m: w,
                wall_gap_m: w,
                y_m: vec![],
                x_m: vec![],
            });
        }
        positive("bars.diameter_m", b.diameter_m)?;
        positive("bars.row_pitch_m", b.row_pitch_m)?;
        positive("bars.first_row_m", b.first_row_m)?;
        let d = b.diameter_m;
        if b.row_pitch_m <= d {
            return Err(gerr(
                "bars.row_pitch_m",
                format!(
                    "= {}: expected more than bars.diameter_m = {d} (the rows would overlap)",
                    b.row_pitch_m
                ),
            ));
        }
        if b.first_row_m < 0.5 * d {
            return Err(gerr(
                "bars.first_row_m",
                format!(
                    "= {}: expected at least half the diameter, {} (the bar would cut the gate)",
                    b.first_row_m,
                    0.5 * d
                ),
            ));
        }
        let last = b.first_row_m + (b.rows - 1) as Real * b.row_pitch_m + 0.5 * d;
        if last >= self.trough_length_m {
            return Err(gerr(
                "bars.rows",
                format!(
                    "= {}: the last row would end at {last} m, beyond trough_length_m = {}",
                    b.rows, self.trough_length_m
                ),
            ));
        }
        let (columns, gap, wall_gap) = match (b.columns, b.gap_m) {
            (None, None) => {
                return Err(gerr(
                    "bars",
                    "expected columns, gap_m or both (rows > 0 needs a layout across the width)",
                ))
            }
            (Some(0), _) => {
                return Err(gerr(
                    "bars.columns",
                    "= 0: expected at least 1 (or rows = 0 for no bars)",
                ))
            }
            (Some(n), None) => {
                let g = (w - n as Real * d) / (n + 1) as Real;
                if !(g > 0.0) {
                    return Err(gerr(
                        "bars.columns",
                        format!(
                            "= {n}: {n} bars of {d} m do not fit across width_m = {w} with gaps > 0"
                        ),
                    ));
                }
                (n, g, g)
            }
            (n, Some(g)) => {
                positive("bars.gap_m", g)?;
                let n = match n {
                    Some(n) => n,
                    None => {
                        // as many as fit with bar-wall gaps >= g
                        let k = ((w - g) / (d + g)).floor();
                        if k < 1.0 {
                            return Err(gerr(
                                "bars.gap_m",
                                format!("= {g}: not even one bar fits across width_m = {w} with this gap"),
                            ));
                        }
                        k as u32
                    }
                };
                let wall = 0.5 * (w - n as Real * d - (n - 1) as Real * g);
                if !(wall > 0.0) {
                    return Err(gerr(
                        "bars.gap_m",
                        format!(
                            "= {g}: {n} bars of {d} m with gaps of {g} m need {} m, more than \
                             width_m = {w}",
                            n as Real * d + (n - 1) as Real * g
                        ),
                    ));
                }
                (n, g, wall)
            }
        };
        let y_m = (0..columns)
            .map(|k| wall_gap + 0.5 * d + k as Real * (d + gap))
            .collect();
        let x_m = (0..b.rows)
            .map(|r| self.tower_length_m + b.first_row_m + r as Real * b.row_pitch_m)
            .collect();
        Ok(BarLayout {
            columns,
            gap_m: gap,
            wall_gap_m: wall_gap,
            y_m,
            x_m,
        })
    }

    /// The x of the line N_pass counts past: the first row's axis (or the gate without bars).
    pub fn count_line_x(&self, layout: &BarLayout) -> Real {
        layout.x_m.first().copied().unwrap_or(self.tower_length_m)
    }

    pub fn scene_toml(&self, dx: Real, h_over_dx: Real, layout: &BarLayout) -> String {
        let (w, lt, ht) = (self.width_m, self.tower_length_m, self.tower_height_m);
        let (hr, lr) = (self.trough_height_m, self.trough_length_m);
        let layers = (2.0 * h_over_dx).ceil();
        let t = layers * dx;
        let xe = lt + lr;
        let x1 = self.count_line_x(layout);
        let mut s = String::new();
        let _ = write!(
            s,
            r#"{header}
[[solid]]
name = "lbox"
kind = "prism"
axis = "y"
polygon_m = [[0.0, 0.0], [{xe}, 0.0], [{xe}, {hr}], [{lt}, {hr}], [{lt}, {ht}], [0.0, {ht}]]
from_m = 0.0
to_m = {w}
open_edges = [2, 4]

[[solid]]
name = "gate"
kind = "rectangle"
remove_at_s = 0.0
corner_m = [{gx}, 0.0, 0.0]
edge1_m = [0.0, {w}, 0.0]
edge2_m = [0.0, 0.0, {gz}]
"#,
            header = scene_header(
                "lbox",
                dx,
                h_over_dx,
                self.settle_s,
                self.settle_viscosity_pa_s,
                self.end_time_s
            ),
            gx = lt + 0.5 * t,
            gz = hr + t,
        );
        for (r, &x) in layout.x_m.iter().enumerate() {
            for (c, &y) in layout.y_m.iter().enumerate() {
                let _ = write!(
                    s,
                    r#"
[[solid]]
name = "bar r{r} c{c}"
kind = "cylinder"
axis = "z"
center_m = [{x}, {y}, 0.0]
radius_m = {rad}
from_m = {z0}
to_m = {z1}
"#,
                    rad = 0.5 * self.bars.diameter_m,
                    z0 = -t,
                    z1 = hr + t,
                );
            }
        }
        let _ = write!(
            s,
            r#"
[[fluid_block]]
min_m = [0.0, 0.0, 0.0]
max_m = [{lt}, {w}, {fill}]

[[probe]]
name = "n_pass"
kind = "count_past"
point_m = [{x1}, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]

[[probe]]
name = "front_m"
kind = "front"
origin_m = [{lt}, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
within_point_m = [0.0, 0.0, {hr}]
within_normal = [0.0, 0.0, -1.0]

[[probe]]
name = "stopped"
kind = "count_slow"
min_m = [{lt}, 0.0, 0.0]
max_m = [{x1}, {w}, {hr}]
max_speed_m_s = {vs}
"#,
            fill = self.fill_height_m,
            vs = self.stopped_speed_m_s,
        );
        s
    }

    /// The restraint zone: the gaps between bars and between bar and wall, over the depth of
    /// the bar rows, limited to particles within half the widest gap of a bar or wall (spec
    /// section 3's default; an assumption). Without bars, none.
    pub fn restraint_zone(&self, layout: &BarLayout) -> Vec<crate::rheology::ZoneBox> {
        let (Some(&x0), Some(&x1)) = (layout.x_m.first(), layout.x_m.last()) else {
            return vec![];
        };
        let r = 0.5 * self.bars.diameter_m;
        vec![crate::rheology::ZoneBox {
            min_m: [x0 - r, 0.0, 0.0],
            max_m: [x1 + r, self.width_m, self.trough_height_m],
            max_wall_distance_m: Some(0.5 * layout.gap_m.max(layout.wall_gap_m)),
        }]
    }
}

/// The top of a generated scene: name, resolution, times, and placeholder material (the case
/// sets density and rheology on the parsed scene).
fn scene_header(
    name: &str,
    dx: Real,
    h_over_dx: Real,
    settle_s: Real,
    settle_viscosity_pa_s: Real,
    end_s: Real,
) -> String {
    let settling = if settle_s > 0.0 {
        format!("\n[settling]\nuntil_s = 0.0\nviscosity_pa_s = {settle_viscosity_pa_s:?}\n")
    } else {
        String::new()
    };
    format!(
        r#"name = "{name}"
dx_m = {dx}
h_over_dx = {h_over_dx}
start_time_s = {start}
end_time_s = {end_s}
output_interval_s = 0.1

[fluid]
density_kg_m3 = 2300.0

[rheology]
model = "newtonian"
viscosity_pa_s = 1.0
{settling}"#,
        start = -settle_s
    )
}

/// Parses the generated TOML into a validated scene named `origin`.
pub(crate) fn parse_scene(text: &str, origin: &str) -> SceneSpec {
    crate::scene::parse_str(text, origin).expect("generated scenes parse")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lbox() -> LBoxSpec {
        match TestSpec::preset("lbox").unwrap() {
            TestSpec::Lbox(l) => l,
            _ => unreachable!(),
        }
    }

    #[test]
    fn equal_gaps_follow_from_the_columns() {
        let mut l = lbox();
        let g2 = l.layout().unwrap();
        assert!((g2.gap_m - 0.060).abs() < 1e-12 && (g2.wall_gap_m - 0.060).abs() < 1e-12);
        assert_eq!(g2.y_m.len(), 2);
        assert!((g2.y_m[0] - 0.065).abs() < 1e-12 && (g2.y_m[1] - 0.135).abs() < 1e-12);
        l.bars.columns = Some(3);
        let g3 = l.layout().unwrap();
        assert!((g3.gap_m - 0.0425).abs() < 1e-12);
        assert_eq!(g3.x_m.len(), 3);
        assert!((g3.x_m[0] - 0.125).abs() < 1e-12 && (g3.x_m[2] - 0.225).abs() < 1e-12);
    }

    #[test]
    fn columns_from_a_gap_and_centred_rows() {
        let mut l = lbox();
        l.bars.columns = None;
        l.bars.gap_m = Some(0.03);
        let g = l.layout().unwrap();
        // (0.2 - 0.03) / 0.04 = 4.25 -> 4 bars: 4*0.01 + 3*0.03 = 0.13, wall gaps 0.035
        assert_eq!(g.columns, 4);
        assert!((g.wall_gap_m - 0.035).abs() < 1e-12, "{g:?}");
        l.bars.columns = Some(2);
        l.bars.gap_m = Some(0.08);
        let g = l.layout().unwrap();
        assert!((g.wall_gap_m - 0.05).abs() < 1e-12);
    }

    #[test]
    fn impossible_bars_are_errors_naming_the_key() {
        let mut l = lbox();
        l.bars.columns = Some(20);
        assert_eq!(l.layout().unwrap_err().key, "bars.columns");
        l.bars.columns = Some(3);
        l.bars.gap_m = Some(0.09);
        assert_eq!(l.layout().unwrap_err().key, "bars.gap_m");
        let mut l = lbox();
        l.bars.row_pitch_m = 0.008;
        assert_eq!(l.layout().unwrap_err().key, "bars.row_pitch_m");
        let mut l = lbox();
        l.bars.rows = 20;
        assert_eq!(l.layout().unwrap_err().key, "bars.rows");
        let mut v = match TestSpec::preset("jsce").unwrap() {
            TestSpec::Vfunnel(v) => v,
            _ => unreachable!(),
        };
        v.fill_height_m = 1.0;
        assert_eq!(v.validate().unwrap_err().key, "fill_height_m");
    }

    #[test]
    fn vfunnel_volumes() {
        for (p, lo, hi) in [("jsce", 9.4e-3, 9.8e-3), ("efnarc", 10.3e-3, 10.8e-3)] {
            let TestSpec::Vfunnel(v) = TestSpec::preset(p).unwrap() else {
                unreachable!()
            };
            let vol = v.fill_volume_m3();
            assert!(vol > lo && vol < hi, "{p}: {vol}");
        }
    }

    /// The fill is a physical volume: the particles placed at any dx hold rho x the standard's
    /// fill volume within 0.5 % (issue 12's target; the analytic volumes are the funnel's
    /// trapezoid to the fill height and the L-box tower's box).
    #[test]
    fn generated_scenes_hold_the_fill_volume_at_any_dx() {
        let TestSpec::Vfunnel(v) = TestSpec::preset("jsce").unwrap() else {
            unreachable!()
        };
        let l = lbox();
        let lay = l.layout().unwrap();
        let tower = l.tower_length_m * l.width_m * l.fill_height_m;
        for dx in [0.02, 0.015, 0.0125, 0.01, 0.0075] {
            let setup = parse_scene(&v.scene_toml(dx, 1.3), "vfunnel")
                .build()
                .unwrap();
            let m = setup.particle_mass_kg.unwrap();
            let vol = setup.fluid_positions.len() as f64 * m / setup.rest_density;
            let r = vol / v.fill_volume_m3();
            assert!(
                (r - 1.0).abs() < 0.005,
                "V-funnel, dx {dx}: {vol} m3, {r} of the fill"
            );
            let setup = parse_scene(&l.scene_toml(dx, 1.3, &lay), "lbox")
                .build()
                .unwrap();
            let m = setup.particle_mass_kg.unwrap();
            let vol = setup.fluid_positions.len() as f64 * m / setup.rest_density;
            let r = vol / tower;
            assert!(
                (r - 1.0).abs() < 0.005,
                "L-box, dx {dx}: {vol} m3, {r} of the fill"
            );
        }
    }
}
