//! The L-box of [Li2019] with a bar mesh (spec section 6): a filled tower, a gate, a
//! horizontal trough with rows of vertical bars. [`LBoxSpec::scene`] builds the scene value.

use super::geometry::{check_times, generated_scene, gerr, less_than, positive, GeometryError};
use crate::scene::schema::{Axis, ProbeSpec, SolidSpec};
use crate::scene::{Material, SceneSpec};
use crate::sph::Real;
use serde::{Deserialize, Serialize};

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
    #[serde(default = "super::geometry::default_settle_viscosity")]
    pub settle_viscosity_pa_s: Real,
    pub end_time_s: Real,
    /// Speed below which a particle between the gate and the first row counts as stopped, m/s.
    pub stopped_speed_m_s: Real,
    pub bars: BarsSpec,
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

impl LBoxSpec {
    pub fn validate(&self) -> Result<BarLayout, GeometryError> {
        positive("width_m", self.width_m)?;
        positive("tower_length_m", self.tower_length_m)?;
        positive("tower_height_m", self.tower_height_m)?;
        positive("trough_height_m", self.trough_height_m)?;
        positive("trough_length_m", self.trough_length_m)?;
        positive("fill_height_m", self.fill_height_m)?;
        check_times((self.settle_s, self.settle_viscosity_pa_s), self.end_time_s)?;
        positive("stopped_speed_m_s", self.stopped_speed_m_s)?;
        let tower = self.tower_height_m;
        less_than(
            "trough_height_m",
            self.trough_height_m,
            "tower_height_m",
            tower,
        )?;
        crate::check::at_most(
            "fill_height_m",
            self.fill_height_m,
            tower,
            &format!("tower_height_m = {tower}"),
        )?;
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
        self.check_rows()?;
        let d = b.diameter_m;
        let (columns, gap, wall_gap) = self.columns_across()?;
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

    /// The rows along the flow (rows > 0): bars that neither overlap, cut the gate nor reach
    /// past the trough.
    fn check_rows(&self) -> Result<(), GeometryError> {
        let b = &self.bars;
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
        Ok(())
    }

    /// The bars across the width (rows > 0): (columns, gap between bars, gap at the walls), m,
    /// from the columns (equal gaps), the gap (as many as fit) or both.
    fn columns_across(&self) -> Result<(u32, Real, Real), GeometryError> {
        let b = &self.bars;
        let w = self.width_m;
        let d = b.diameter_m;
        Ok(match (b.columns, b.gap_m) {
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
        })
    }

    /// The x of the line N_pass counts past: the first row's axis (or the gate without bars).
    pub fn count_line_x(&self, layout: &BarLayout) -> Real {
        layout.x_m.first().copied().unwrap_or(self.tower_length_m)
    }

    /// The scene at spacing `dx` (m) filled with `material`: the box (a prism open at the
    /// trough's top and the tower's top), the gate (removed at t = 0), the bars of `layout`
    /// through the floor and above the trough, the tower's fill, and the probes N_pass (past
    /// the first row), the flow front and the particles stopped before the first row.
    pub fn scene(
        &self,
        dx: Real,
        h_over_dx: Real,
        layout: &BarLayout,
        material: Material,
    ) -> SceneSpec {
        let (w, lt, ht) = (self.width_m, self.tower_length_m, self.tower_height_m);
        let (hr, lr) = (self.trough_height_m, self.trough_length_m);
        let xe = lt + lr;
        let x1 = self.count_line_x(layout);
        // t: the gate's thickness, the bars' reach below the floor and above the trough
        let (mut s, t) = generated_scene(
            "lbox",
            dx,
            h_over_dx,
            (self.settle_s, self.settle_viscosity_pa_s),
            self.end_time_s,
            material,
        );
        s.solids.push(SolidSpec::prism(
            "lbox",
            Axis::Y,
            vec![
                [0.0, 0.0],
                [xe, 0.0],
                [xe, hr],
                [lt, hr],
                [lt, ht],
                [0.0, ht],
            ],
            (0.0, w),
            vec![2, 4],
        ));
        s.solids.push(SolidSpec::gate(
            "gate",
            0.0,
            [lt + 0.5 * t, 0.0, 0.0],
            [0.0, w, 0.0],
            [0.0, 0.0, hr + t],
        ));
        for (r, &x) in layout.x_m.iter().enumerate() {
            for (c, &y) in layout.y_m.iter().enumerate() {
                s.solids.push(SolidSpec::bar(
                    format!("bar r{r} c{c}"),
                    Axis::Z,
                    [x, y, 0.0],
                    0.5 * self.bars.diameter_m,
                    (-t, hr + t),
                ));
            }
        }
        s.fill([0.0, 0.0, 0.0], [lt, w, self.fill_height_m]);
        s.probes = vec![
            ProbeSpec::count_past("n_pass", [x1, 0.0, 0.0], [1.0, 0.0, 0.0]),
            ProbeSpec::Front {
                name: "front_m".into(),
                origin_m: [lt, 0.0, 0.0],
                direction: [1.0, 0.0, 0.0],
                within_point_m: Some([0.0, 0.0, hr]),
                within_normal: Some([0.0, 0.0, -1.0]),
            },
            ProbeSpec::CountSlow {
                name: "stopped".into(),
                min_m: [lt, 0.0, 0.0],
                max_m: [x1, w, hr],
                max_speed_m_s: self.stopped_speed_m_s,
            },
        ];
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
