//! Scene files: TOML to a [`WorldSetup`](crate::sph::WorldSetup) (geometry to particles, like
//! DualSPHysics' GenCase).
//!
//! ```toml
//! name = "hydrostatic"
//! dx_m = 0.01                 # fluid particle spacing
//! end_time_s = 1.0
//!
//! [fluid]
//! density_kg_m3 = 2300.0
//!
//! [rheology]
//! model = "newtonian"
//! viscosity_pa_s = 50.0
//!
//! [[solid]]                   # a closed container
//! kind = "box"
//! min_m = [0.0, 0.0, 0.0]
//! max_m = [0.1, 0.1, 0.3]
//!
//! [[fluid_block]]
//! min_m = [0.0, 0.0, 0.0]
//! max_m = [0.1, 0.1, 0.2]
//! ```
//!
//! The keys, their units and defaults are documented on the types of [`schema`]; SI units
//! throughout, z up. [`load`] and [`parse_str`] parse and validate; [`SceneSpec::build`] samples
//! the walls with boundary particles, fills the fluid blocks and resolves the solver settings;
//! [`SceneSpec::to_toml`] writes the scene with every default made explicit, so a run's
//! manifest shows what ran. Errors name the file and the key ([`SceneError`]).
//!
//! Solid kinds: `box`, `prism` and `cone` are containers (fluid inside; with any container in
//! the scene, fluid must start inside one), `plane`, `rectangle` and `cylinder` are bodies
//! (fluid outside). The distances the rheology sees come from [`Geometry`], exact per primitive.

pub mod build;
pub mod construct;
pub mod error;
pub mod geometry;
pub mod jitter;
pub mod penetration;
mod primitives;
pub mod schema;
mod solid_kinds;
mod solver;
mod solver_kinds;
pub mod validate;

pub use construct::Material;
pub use error::SceneError;
pub use geometry::{Domain, Geometry, Shape, Solid};
pub use schema::{SceneSpec, SettlingSpec};

use crate::sph::Real;
use std::path::Path;

/// Reads, parses and validates a scene file; messages name `path`.
pub fn load(path: &Path) -> Result<SceneSpec, SceneError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
        file: file.clone(),
        source,
    })?;
    parse_str(&text, &file)
}

/// The scene file `path` to run at spacing `dx` (default: the file's), validated and built
/// once so that bad input fails before anything is written (`calib sim SCENE.toml`).
pub fn load_to_run(path: &Path, dx: Option<Real>) -> Result<SceneSpec, SceneError> {
    let mut spec = load(path)?;
    if let Some(dx) = dx {
        spec = spec.with_dx(dx);
        spec.validate()?;
    }
    spec.build()?;
    Ok(spec)
}

/// Parses and validates scene TOML; `origin` (a file name) starts every error message.
pub fn parse_str(text: &str, origin: &str) -> Result<SceneSpec, SceneError> {
    let mut spec: SceneSpec = toml::from_str(text).map_err(|e| SceneError::Parse {
        file: origin.to_string(),
        message: e.to_string().trim_end().to_string(),
    })?;
    spec.origin = origin.to_string();
    spec.validate()?;
    Ok(spec)
}

impl SceneSpec {
    /// The same scene at particle spacing `dx` (m), for convergence studies; the boundary
    /// spacing, smoothing length and automatic domain follow. Validated again by `build`.
    pub fn with_dx(mut self, dx: Real) -> Self {
        self.dx_m = dx;
        self
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// Where the scene came from (the file path or `parse_str`'s origin).
    pub fn origin(&self) -> &str {
        &self.origin
    }

    /// Initial simulated time, s.
    pub fn start_time_s(&self) -> Real {
        self.start_time_s
    }

    /// Final simulated time, s.
    pub fn end_time_s(&self) -> Real {
        self.end_time_s
    }

    /// Interval between outputs, s.
    pub fn output_interval_s(&self) -> Real {
        self.output_interval_s
    }

    /// The resolved scene ([`SceneSpec::resolved`]: every default explicit) as TOML, headed by
    /// a comment naming its origin. Parsing it back builds the same setup. A scene that does
    /// not validate is written as it stands.
    pub fn to_toml(&self) -> String {
        let resolved = self.resolved().unwrap_or_else(|_| self.clone());
        let body = toml::to_string(&resolved)
            .unwrap_or_else(|e| format!("# the scene could not be written as TOML: {e}\n"));
        let from = if self.origin.is_empty() {
            String::new()
        } else {
            format!(" from {}", self.origin)
        };
        format!("# Resolved scene{from}: every default made explicit.\n{body}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::{Integrator, ProbeKind, Vec3, WorldSetup};

    const DAM_BREAK: &str = include_str!("../../studies/scenes/dam_break.toml");
    const HYDROSTATIC: &str = include_str!("../../studies/scenes/hydrostatic.toml");

    /// A channel periodic in x and y: a floor plane and fluid spanning the period.
    const CHANNEL: &str = r#"
name = "channel"
dx_m = 0.01
end_time_s = 1.0
[fluid]
density_kg_m3 = 1000.0
initial_velocity_m_s = [0.1, 0.0, 0.0]
[rheology]
model = "newtonian"
viscosity_pa_s = 1.0
[domain]
min_m = [0.0, 0.0, -0.05]
max_m = [0.1, 0.08, 0.1]
periodic = ["x", "y"]
[[solid]]
kind = "plane"
point_m = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 2.0]
[[fluid_block]]
min_m = [0.0, 0.0, 0.0]
max_m = [0.1, 0.08, 0.03]
"#;

    /// An L-box in (x, z), depth 0.1 along y, the tower closed by a gate: a plate one
    /// spacing thick whose face is flush with the tower's wall x = 0.1.
    const L_BOX: &str = r#"
name = "l-box"
dx_m = 0.01
boundary_layers = 1
end_time_s = 1.0
[fluid]
density_kg_m3 = 2300.0
[rheology]
model = "bingham"
yield_stress_pa = 50.0
plastic_viscosity_pa_s = 20.0
[[solid]]
name = "L"
kind = "prism"
axis = "y"
polygon_m = [[0.0, 0.0], [0.7, 0.0], [0.7, 0.15], [0.1, 0.15], [0.1, 0.6], [0.0, 0.6]]
from_m = 0.0
to_m = 0.1
open_edges = [4]
[[solid]]
name = "gate"
kind = "rectangle"
remove_at_s = 0.5
corner_m = [0.105, 0.0, 0.0]
edge1_m = [0.0, 0.1, 0.0]
edge2_m = [0.0, 0.0, 0.15]
[[fluid_block]]
min_m = [0.0, 0.0, 0.0]
max_m = [0.5, 0.1, 0.5]
[[probe]]
name = "front"
kind = "front"
origin_m = [0.1, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
[[probe]]
name = "past"
kind = "count_past"
point_m = [0.4, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]
"#;

    /// A closed 0.1 x 0.1 x 0.3 box holding a 0.2 m column, plus `extra` TOML.
    fn column(extra: &str) -> String {
        format!(
            r#"
name = "column"
dx_m = 0.01
end_time_s = 1.0
{extra}
[fluid]
density_kg_m3 = 2300.0

[rheology]
model = "newtonian"
viscosity_pa_s = 50.0

[[solid]]
kind = "box"
min_m = [0.0, 0.0, 0.0]
max_m = [0.1, 0.1, 0.3]

[[fluid_block]]
min_m = [0.0, 0.0, 0.0]
max_m = [0.1, 0.1, 0.2]
"#
        )
    }

    fn err(text: &str) -> String {
        match parse_str(text, "scene.toml").and_then(|s| s.build().map(|_| ())) {
            Ok(()) => panic!("expected an error"),
            Err(e) => e.to_string(),
        }
    }

    fn build(text: &str) -> WorldSetup {
        parse_str(text, "scene.toml").unwrap().build().unwrap()
    }

    #[test]
    fn shipped_scenes_parse_and_build() {
        let dam = build(DAM_BREAK);
        assert_eq!(dam.fluid_positions.len(), 20 * 20 * 25);
        let hydro = build(HYDROSTATIC);
        assert_eq!(hydro.fluid_positions.len(), 10 * 10 * 20);
        assert!((hydro.smoothing_length - 0.013).abs() < 1e-15);
        assert_eq!(hydro.boundary_solid.len(), hydro.boundary_positions.len());
    }

    #[test]
    fn column_defaults() {
        let spec = parse_str(&column(""), "scene.toml").unwrap();
        assert_eq!(
            (spec.end_time_s(), spec.output_interval_s(), spec.name()),
            (1.0, 0.1, "column")
        );
        let w = spec.build().unwrap();
        // ceil(2h / dx) = 3 layers of cells: [-0.03, 0.13]^2 x [-0.03, 0.33] less the box
        assert_eq!(spec.boundary_layer_count(), 3);
        assert_eq!(w.boundary_positions.len(), 16 * 16 * 36 - 10 * 10 * 30);
        assert!((w.boundary_volume_m3 - 1e-6).abs() < 1e-18);
        assert_eq!(w.fluid_positions.len(), 2000);
        assert!(w.fluid_velocities.is_empty());
        assert_eq!(w.gravity, Vec3::new(0.0, 0.0, -9.81));
        // domain: the outermost boundary particles (2.5 dx out) expanded by 4h = 0.052 m
        assert!((w.domain_min - Vec3::new(-0.077, -0.077, -0.077)).norm() < 1e-12);
        assert!((w.domain_max - Vec3::new(0.177, 0.177, 0.377)).norm() < 1e-12);
        assert!(matches!(w.params.integrator, Integrator::Dfsph(_)));
        assert!(!w.stop.when_fluid_gone);
        assert_eq!(w.solids[0].name, "solid 0");
        // the first fluid particle sits half a spacing from three walls
        let d = w
            .distance
            .as_ref()
            .unwrap()
            .distance(w.fluid_positions[0], 0.0);
        assert!((d - 0.005).abs() < 1e-12);
    }

    #[test]
    fn unknown_key_names_the_key() {
        let e = err(&column("dxx = 1.0"));
        assert!(e.contains("unknown field `dxx`"), "{e}");
        assert!(e.starts_with("scene.toml: "), "{e}");
        assert!(e.contains("line"), "{e}");
        let e = err(&column("").replace("kind = \"box\"", "kind = \"box\"\nradius_m = 1.0"));
        assert!(e.contains("unknown field `radius_m`"), "{e}");
        let e = err(&column("").replace("kind = \"box\"", "kind = \"sphere\""));
        assert!(e.contains("unknown variant `sphere`"), "{e}");
    }

    #[test]
    fn bad_values_name_file_and_key() {
        let e = err(&column("").replace("dx_m = 0.01", "dx_m = 0.0"));
        assert_eq!(e, "scene.toml: dx_m = 0: expected a finite value > 0");
        let e = err(&column("").replace("dx_m = 0.01", "dx_m = -0.01"));
        assert!(e.contains("dx_m = -0.01"), "{e}");
        let e = err(&column("h_over_dx = nan"));
        assert!(e.contains("h_over_dx = NaN"), "{e}");
        let e = err(&column("start_time_s = 2.0"));
        assert!(
            e.contains("end_time_s = 1: expected a time > start_time_s = 2"),
            "{e}"
        );
        let bar = "[[solid]]\nkind = \"cylinder\"\naxis = \"y\"\ncenter_m = [0.05, 0.0, 0.1]\n\
                   radius_m = -0.1\nfrom_m = 0.0\nto_m = 0.1\n";
        let text = format!("{}\n{bar}", column(""));
        let plane =
            "[[solid]]\nkind = \"plane\"\npoint_m = [0.0, 0.0, -1.0]\nnormal = [0.0, 0.0, 1.0]\n";
        let text = text.replacen(
            "[[solid]]\nkind = \"box\"",
            &format!("{plane}[[solid]]\nkind = \"box\""),
            1,
        );
        let e = err(&text);
        assert_eq!(
            e,
            "scene.toml: solid[2].radius_m = -0.1: expected a finite value > 0"
        );
        let e = err(&column(
            "[[outlet]]\npoint_m = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 0.0]",
        ));
        assert!(
            e.contains("outlet[0].normal = [0, 0, 0]: expected a non-zero vector"),
            "{e}"
        );
        let e = err(&column("").replace("viscosity_pa_s = 50.0", "viscosity_pa_s = -5.0"));
        assert!(e.contains("rheology.viscosity_pa_s"), "{e}");
        let e = err(&column("[settling]\nviscosity_pa_s = 0.0"));
        assert_eq!(
            e,
            "scene.toml: settling.viscosity_pa_s = 0: expected a finite value > 0"
        );
    }

    #[test]
    fn settling_wraps_the_rheology_only_while_it_lasts() {
        let settled = build(&column(
            "start_time_s = -0.5\n[settling]\nviscosity_pa_s = 7.0",
        ));
        let input = |time| crate::sph::RheologyInput {
            position: Vec3::ZERO,
            velocity: Vec3::ZERO,
            strain_rate: crate::sph::Sym3::default(),
            shear_rate: 1.0,
            pressure: 0.0,
            wall_distance: 1.0,
            path_length: 0.0,
            dt: 1e-3,
            time,
            rest_density: 2300.0,
        };
        let mu = |w: &WorldSetup, t| {
            let mut st = w.rheology.initial_state();
            w.rheology.apparent_viscosity(&input(t), &mut st)
        };
        assert_eq!((mu(&settled, -0.1), mu(&settled, 0.0)), (7.0, 50.0));
        // a phase over before the start changes nothing
        let late = build(&column("[settling]\nviscosity_pa_s = 7.0\nuntil_s = -1.0"));
        assert_eq!(mu(&late, 0.0), 50.0);
    }

    #[test]
    fn polygon_and_rectangle_checks() {
        let prism = |poly: &str| {
            column("").replace(
                "kind = \"box\"\nmin_m = [0.0, 0.0, 0.0]\nmax_m = [0.1, 0.1, 0.3]",
                &format!(
                    "kind = \"prism\"\naxis = \"y\"\npolygon_m = {poly}\nfrom_m = 0.0\nto_m = 0.1"
                ),
            )
        };
        let e = err(&prism("[[0.0, 0.0], [0.1, 0.0]]"));
        assert!(
            e.contains("solid[0].polygon_m") && e.contains("at least 3 vertices"),
            "{e}"
        );
        let e = err(&prism("[[0.0, 0.0], [0.1, 0.0], [0.2, 0.0]]"));
        assert!(e.contains("zero area"), "{e}");
        let e = err(&prism("[[0.0, 0.0], [0.1, 0.3], [0.1, 0.0], [0.0, 0.2]]"));
        assert!(e.contains("intersects itself"), "{e}");
        assert!(
            build(&prism("[[0.0, 0.0], [0.1, 0.0], [0.1, 0.3], [0.0, 0.3]]"))
                .fluid_positions
                .len()
                == 2000
        );
        let gate = "[[solid]]\nkind = \"rectangle\"\ncorner_m = [0.0, 0.0, 0.25]\n\
                    edge1_m = [0.1, 0.0, 0.0]\nedge2_m = [0.05, 0.1, 0.0]\n";
        let e = err(&format!("{}\n{gate}", column("")));
        assert!(
            e.contains("solid[1].edge2_m") && e.contains("perpendicular"),
            "{e}"
        );
    }

    #[test]
    fn no_fluid_or_fluid_outside_is_an_error() {
        let no_block = column("").replace(
            "[[fluid_block]]\nmin_m = [0.0, 0.0, 0.0]\nmax_m = [0.1, 0.1, 0.2]",
            "",
        );
        let e = err(&no_block);
        assert!(
            e.contains("no fluid") && e.contains("[[fluid_block]]"),
            "{e}"
        );
        let outside = column("").replace(
            "min_m = [0.0, 0.0, 0.0]\nmax_m = [0.1, 0.1, 0.2]",
            "min_m = [0.2, 0.0, 0.0]\nmax_m = [0.25, 0.1, 0.2]",
        );
        let e = err(&outside);
        assert!(
            e.contains("fluid_block[0] lies outside every container"),
            "{e}"
        );
        let thin = column("").replace("max_m = [0.1, 0.1, 0.2]", "max_m = [0.1, 0.1, 0.005]");
        let e = err(&thin);
        assert!(e.contains("fluid_block[0] is 0.005 m thick along z"), "{e}");
        // a block in a closed cylinder's interior
        let bar = "[[solid]]\nkind = \"cylinder\"\naxis = \"x\"\ncenter_m = [0.0, 0.05, 0.1]\n\
                   radius_m = 0.04\nfrom_m = 0.0\nto_m = 0.1\n";
        let inside = format!("{}\n{bar}", column("")).replace(
            "min_m = [0.0, 0.0, 0.0]\nmax_m = [0.1, 0.1, 0.2]",
            "min_m = [0.0, 0.04, 0.09]\nmax_m = [0.1, 0.06, 0.11]",
        );
        let e = err(&inside);
        assert!(e.contains("inside the solid body of solid[1]"), "{e}");
    }

    #[test]
    fn bars_and_clearance_carve_the_fluid() {
        let bar = "[[solid]]\nname = \"bar\"\nkind = \"cylinder\"\naxis = \"y\"\n\
                   center_m = [0.05, 0.0, 0.1]\nradius_m = 0.02\nfrom_m = 0.0\nto_m = 0.1\n";
        let w = build(&format!("{}\n{bar}", column("")));
        assert!(w.fluid_positions.len() < 2000);
        let c = Vec3::new(0.05, 0.0, 0.1);
        for p in &w.fluid_positions {
            let r = (p[0] - c[0]).hypot(p[2] - c[2]);
            assert!(r >= 0.02 + 0.005 - 1e-12, "fluid at r = {r}");
        }
        assert!(w.boundary_solid.contains(&1));
        assert_eq!(w.solids[1].name, "bar");
    }

    #[test]
    fn gate_never_takes_wall_points() {
        // a lid over the box's top wall, listed first: where its particles coincide with the
        // wall's, the wall keeps them, so removing the lid leaves the wall whole
        let gate =
            "[[solid]]\nkind = \"rectangle\"\nremove_at_s = 0.5\ncorner_m = [-0.02, -0.02, 0.305]\n\
                    edge1_m = [0.14, 0.0, 0.0]\nedge2_m = [0.0, 0.14, 0.0]\n";
        let text =
            column("boundary_layers = 1").replacen("[[solid]]", &format!("{gate}\n[[solid]]"), 1);
        let w = build(&text);
        let count = |solid: u32| w.boundary_solid.iter().filter(|s| **s == solid).count();
        // one layer of cells: [-0.01, 0.11]^2 x [-0.01, 0.31] less the box
        assert_eq!(count(1), 12 * 12 * 32 - 10 * 10 * 30);
        // the lid's 14 x 14 cells less the 12 x 12 on the wall's top layer
        assert_eq!(count(0), 14 * 14 - 12 * 12);
        // the gate's own particles come first, as in the file
        assert_eq!(w.boundary_solid[0], 0);
        assert_eq!(w.fluid_positions.len(), 2000);
    }

    #[test]
    fn building_is_deterministic() {
        let spec = parse_str(DAM_BREAK, "dam_break.toml").unwrap();
        let (a, b) = (spec.build().unwrap(), spec.clone().build().unwrap());
        assert_eq!(a.fluid_positions, b.fluid_positions);
        assert_eq!(a.boundary_positions, b.boundary_positions);
        assert_eq!(a.boundary_solid, b.boundary_solid);
    }

    #[test]
    fn resolved_toml_round_trips() {
        for text in [DAM_BREAK, HYDROSTATIC, CHANNEL, L_BOX] {
            let spec = parse_str(text, "scene.toml").unwrap();
            let out = spec.to_toml();
            let back = parse_str(&out, "resolved.toml").unwrap_or_else(|e| panic!("{e}\n{out}"));
            assert!(back.domain.as_ref().is_some_and(|d| d.min_m.is_some()));
            assert!(back.solver.cfl.is_some());
            let (a, b) = (spec.build().unwrap(), back.build().unwrap());
            assert_eq!(a.fluid_positions, b.fluid_positions);
            assert_eq!(a.boundary_positions, b.boundary_positions);
            assert_eq!(a.domain_min, b.domain_min);
            // resolving again changes nothing
            let mut again = back.resolved().unwrap();
            again.origin = String::new();
            let mut once = spec.resolved().unwrap();
            once.origin = String::new();
            assert_eq!(again, once);
        }
    }

    #[test]
    fn the_viscous_number_needs_its_reference_viscosity() {
        let e = err(&column("[solver]\nmax_viscous_number = 7.0"));
        assert!(e.contains("solver.max_viscous_number"), "{e}");
        assert!(e.contains("viscous_reference_pa_s"), "{e}");
        let e = err(&column("[solver]\nviscous_reference_pa_s = 3000.0"));
        assert!(e.contains("solver.viscous_reference_pa_s"), "{e}");
        let e = err(&column(
            "[solver]\nmax_viscous_number = 0.0\nviscous_reference_pa_s = 3000.0",
        ));
        assert!(e.contains("solver.max_viscous_number"), "{e}");
        let w = build(&column(
            "[solver]\nmax_viscous_number = 7.0\nviscous_reference_pa_s = 3000.0",
        ));
        assert_eq!(w.params.max_viscous_number, Some((7.0, 3000.0)));
        assert_eq!(build(&column("")).params.max_viscous_number, None);
    }

    /// `coupling_viscous_weight` (stop 30): read into the DFSPH parameters, not negative, and a
    /// DFSPH key (an error under WCSPH).
    #[test]
    fn the_coupling_weight_is_a_non_negative_dfsph_key() {
        let w = build(&column(
            "[solver]\ncoupling_iterations = 3\ncoupling_viscous_weight = 1.0",
        ));
        match &w.params.integrator {
            crate::sph::Integrator::Dfsph(d) => assert_eq!(d.coupling_viscous_weight, 1.0),
            _ => panic!("not DFSPH"),
        }
        let e = err(&column("[solver]\ncoupling_viscous_weight = -1.0"));
        assert!(e.contains("solver.coupling_viscous_weight"), "{e}");
        let e = err(&column(
            "[solver]\nintegrator = \"wcsph\"\ncoupling_viscous_weight = 1.0",
        ));
        assert!(
            e.contains("solver.coupling_viscous_weight applies to integrator = \"dfsph\""),
            "{e}"
        );
    }

    /// `coupling_total_pressure` (stop 31): read into the DFSPH parameters (default false) and
    /// a DFSPH key.
    #[test]
    fn the_total_pressure_coupling_is_a_dfsph_key() {
        let dfsph = |w: &crate::sph::setup::WorldSetup| match &w.params.integrator {
            crate::sph::Integrator::Dfsph(d) => d.coupling_total_pressure,
            _ => panic!("not DFSPH"),
        };
        assert!(dfsph(&build(&column(
            "[solver]\ncoupling_iterations = 3\ncoupling_total_pressure = true"
        ))));
        assert!(!dfsph(&build(&column(""))));
        let e = err(&column(
            "[solver]\nintegrator = \"wcsph\"\ncoupling_total_pressure = true",
        ));
        assert!(
            e.contains("solver.coupling_total_pressure applies to integrator = \"dfsph\""),
            "{e}"
        );
    }

    #[test]
    fn solver_keys_follow_the_integrator() {
        let e = err(&column("[solver]\nsound_speed_m_s = 30.0"));
        assert!(
            e.contains("solver.sound_speed_m_s applies to integrator = \"wcsph\""),
            "{e}"
        );
        let e = err(&column(
            "[solver]\nintegrator = \"wcsph\"\nmax_iterations = 10",
        ));
        assert!(
            e.contains("solver.max_iterations applies to integrator = \"dfsph\""),
            "{e}"
        );
        let w = build(&column("[solver]\nintegrator = \"wcsph\"\ncfl = 0.3"));
        let Integrator::Wcsph(p) = &w.params.integrator else {
            panic!("wcsph expected")
        };
        // c0 = 10 sqrt(2 g H), H = 0.3 + 2 (2.5 dx + 4 h) = 0.454 m
        assert!((p.sound_speed_m_s - 10.0 * (2.0f64 * 9.81 * 0.454).sqrt()).abs() < 1e-9);
        assert_eq!((p.delta, p.cfl_acoustic, w.params.cfl), (0.1, 0.25, 0.3));
        let e = err(&column(
            "gravity_m_s2 = [0.0, 0.0, 0.0]\n[solver]\nintegrator = \"wcsph\"",
        ));
        assert!(
            e.contains("solver.sound_speed_m_s cannot be derived"),
            "{e}"
        );
    }

    #[test]
    fn periodic_domain_rules() {
        let e = err(&column("[domain]\nperiodic = [\"x\"]"));
        assert!(
            e.contains("domain.periodic = [\"x\"] needs an explicit domain"),
            "{e}"
        );
        let e = err(&column(
            "[domain]\nmin_m = [0.0, -0.1, -0.1]\nmax_m = [0.05, 0.2, 0.4]\nperiodic = [\"x\"]",
        ));
        assert!(e.contains("expected >= 3 support radii"), "{e}");
        let w = build(CHANNEL);
        assert_eq!(w.periodic, [true, true, false]);
        assert_eq!(w.fluid_positions.len(), 10 * 8 * 3);
        assert_eq!(w.fluid_velocities.len(), 240);
        // the plane tiles the periodic lengths: 3 layers of 10 x 8 points, none at x = 0.1 or
        // y = 0.08
        assert_eq!(w.boundary_positions.len(), 3 * 80);
        assert!(w
            .boundary_positions
            .iter()
            .all(|p| [-0.005, -0.015, -0.025]
                .iter()
                .any(|z| (p[2] - z).abs() < 1e-15)));
        assert!(w
            .boundary_positions
            .iter()
            .all(|p| p[0] < 0.1 - 1e-9 && p[1] < 0.08 - 1e-9));
    }

    #[test]
    fn l_box_keeps_fluid_in_the_tower() {
        let spec = parse_str(L_BOX, "lbox.toml").unwrap();
        let start = spec.clone();
        let w = spec.build().unwrap();
        // the tower (10 x 10 x 50) and, beyond the gate (x > 0.11), the low leg up to x = 0.5
        // (39 x 10 x 15); nothing in the gate nor in the notch above the low leg
        assert!(w
            .fluid_positions
            .iter()
            .all(|p| p[0] < 0.1 || (p[0] > 0.11 && p[2] < 0.15)));
        assert_eq!(w.fluid_positions.len(), 10 * 10 * 50 + 39 * 10 * 15);
        assert_eq!(w.probes.len(), 2);
        assert!(matches!(
            w.probes[0].kind,
            ProbeKind::Front { within: None, .. }
        ));
        let g = start.geometry().unwrap();
        // the gate counts before its opening time, not after
        let p = Vec3::new(0.125, 0.05, 0.05);
        assert!((g.distance_at(p, 0.0) - 0.015).abs() < 1e-12);
        assert!((g.distance_at(p, 0.5) - 0.05).abs() < 1e-12);
    }
}
