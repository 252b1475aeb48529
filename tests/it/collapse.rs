//! A very viscous column (1e4 Pa s) collapsing in a box: the implicit viscosity keeps the CFL
//! time step, and mass is conserved exactly.

use super::*;

pub const COLLAPSE: &str = r#"
name = "viscous_collapse"
dx_m = 0.01
end_time_s = 1.0
output_interval_s = 0.25
[fluid]
density_kg_m3 = 2300.0
[rheology]
model = "newtonian"
viscosity_pa_s = 10000.0
[[solid]]
name = "tank"
kind = "box"
min_m = [0.0, 0.0, 0.0]
max_m = [0.4, 0.1, 0.3]
open_faces = ["+z"]
[[fluid_block]]
min_m = [0.0, 0.0, 0.0]
max_m = [0.1, 0.1, 0.2]
[[probe]]
name = "front_x"
kind = "front"
origin_m = [0.0, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
"#;

#[test]
fn very_viscous_collapse_is_stable_at_cfl_step() {
    let spec = scene_of(COLLAPSE);
    let mut w = world_of(&spec);
    let n0 = w.fluid.len();
    let mass0 = n0 as Real * w.mass();
    let mut samples = Vec::new();
    let mut min_dt = Real::INFINITY;
    w.run(
        spec.end_time_s,
        spec.output_interval_s,
        &mut |_, s| samples.push(s.clone()),
        &mut |_, r| min_dt = min_dt.min(r.dt),
    )
    .expect("collapse runs without diverging");
    let steps = w.steps();
    let max_dt = 5e-3;
    // The viscous limit dt <= 0.125 h^2 rho / mu would be 2.4e-5 s here; the CFL step is kept.
    assert!(min_dt > 0.4 * max_dt, "time step shrank to {min_dt}");
    assert!(
        steps as Real <= spec.end_time_s / max_dt * 1.05 + 2.0,
        "{steps} steps"
    );
    assert_eq!(w.fluid.len(), n0);
    let mass = w.fluid.len() as Real * w.mass() + w.outflow_mass();
    assert_eq!(mass, mass0, "mass conserved exactly");
    for x in &w.fluid.x {
        assert!(
            x[0] > 0.0 && x[0] < 0.4 && x[1] > 0.0 && x[1] < 0.1 && x[2] > 0.0,
            "particle outside the tank at {x:?}"
        );
    }
    let f0 = samples.first().unwrap().probes[0];
    let f1 = samples.last().unwrap().probes[0];
    eprintln!("front {f0:.3} -> {f1:.3} m in {steps} steps, min dt {min_dt:.2e}");
    // Between no-slip side walls 0.1 m apart the slump is Hele-Shaw-like, u ~ rho g b^2/(12 mu)
    // ~ 2 mm/s: slow, but it moves.
    assert!(f1 > f0 + 0.0005, "the column slumps: front {f0} -> {f1}");
    assert!(samples.iter().all(|s| s.kinetic_energy.is_finite()));
}
