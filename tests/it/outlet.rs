//! Outlets remove fluid and count its mass; the run stops when all fluid is gone. (A blob
//! falling through an open tube without touching its walls: a wetting film would stay.)

use super::*;
use calib::sph::world::StopReason;

#[test]
fn outlet_removes_all_fluid_and_counts_its_mass() {
    let spec = scene_of(
        r#"
name = "drain"
dx_m = 0.01
end_time_s = 2.0
output_interval_s = 0.05
[fluid]
density_kg_m3 = 2300.0
[rheology]
model = "newtonian"
viscosity_pa_s = 1.0
[[solid]]
name = "tube"
kind = "box"
min_m = [0.0, 0.0, 0.0]
max_m = [0.1, 0.1, 0.1]
open_faces = ["-z", "+z"]
[[fluid_block]]
min_m = [0.03, 0.03, 0.03]
max_m = [0.07, 0.07, 0.07]
[[outlet]]
point_m = [0.0, 0.0, -0.02]
normal = [0.0, 0.0, -1.0]
"#,
    );
    let mut w = world_of(&spec);
    let n0 = w.fluid.len();
    let m = w.mass();
    let mut last = Vec::new();
    let stop = w
        .run(
            spec.end_time_s,
            spec.output_interval_s,
            &mut |_, s| last.push(s.clone()),
            &mut |_, _| {},
        )
        .expect("drains");
    eprintln!(
        "stop {stop:?} at {:.2} s, {} of {n0} particles left",
        w.time(),
        w.fluid.len()
    );
    assert_eq!(stop, StopReason::FluidGone);
    assert_eq!(w.fluid.len(), 0);
    assert_eq!(
        w.outflow_mass(),
        n0 as Real * m,
        "outflow mass is every particle's"
    );
    // outflow is monotone in time
    assert!(last
        .windows(2)
        .all(|p| p[1].outflow_mass >= p[0].outflow_mass));
    eprintln!("drained {n0} particles by t = {:.2} s", w.time());
}
