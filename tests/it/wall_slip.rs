//! Wall slip (spec section 4): a viscous block on an inclined floor, periodic along and across
//! the slope. The wall traction balances the block's weight along the slope,
//! tau_w = rho g sin(alpha) H; the block sticks while tau_w < tau_sy and slides at
//! v = (tau_w - tau_sy) / eta_s beyond it.

use super::*;

const RHO: Real = 2300.0;
const G: Real = 9.81;
const TAU_SY: Real = 80.0; // Table 2, series 2
const ETA_S: Real = 500.0;

fn incline(sin_a: Real, dx: Real, layers: usize, end: Real) -> String {
    let cos_a = (1.0 - sin_a * sin_a).sqrt();
    let l = 8.0 * dx;
    let h = layers as Real * dx;
    format!(
        r#"
name = "incline"
dx_m = {dx}
end_time_s = {end}
output_interval_s = {end}
gravity_m_s2 = [{gx}, 0.0, {gz}]
[fluid]
density_kg_m3 = {RHO}
[rheology]
model = "newtonian"
viscosity_pa_s = 1.0e4
[wall_slip]
yield_stress_pa = {TAU_SY}
viscosity_pa_s_per_m = {ETA_S}
[domain]
min_m = [0.0, 0.0, -0.05]
max_m = [{l}, {l}, {top}]
periodic = ["x", "y"]
[[solid]]
name = "floor"
kind = "plane"
point_m = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[[fluid_block]]
min_m = [0.0, 0.0, 0.0]
max_m = [{l}, {l}, {h}]
"#,
        gx = G * sin_a,
        gz = -G * cos_a,
        top = h + 0.1,
    )
}

/// Mean velocity along the slope at the end, and the wall stress the block's weight exerts.
fn slide(sin_a: Real) -> (Real, Real) {
    let (dx, layers) = (0.005, 10);
    let spec = scene_of(&incline(sin_a, dx, layers, 1.5));
    let mut w = world_of(&spec);
    w.run(
        spec.end_time_s,
        spec.output_interval_s,
        &mut |_, _| {},
        &mut |_, _| {},
    )
    .expect("incline runs");
    let n = w.fluid.len();
    let v = w.fluid.v.iter().map(|v| v[0]).sum::<Real>() / n as Real;
    // weight per unit floor area along the slope: (n m / A) g sin(alpha)
    let area = (8.0 * dx) * (8.0 * dx);
    let tau_w = n as Real * w.mass() / area * G * sin_a;
    (v, tau_w)
}

#[test]
fn block_sticks_below_the_slip_yield_stress() {
    let (v, tau_w) = slide(0.05);
    eprintln!("stick: tau_w = {tau_w:.1} Pa < tau_sy = {TAU_SY} Pa, block speed {v:.2e} m/s");
    assert!(tau_w < TAU_SY);
    // the stick branch is a drag of tau_sy / v_c (v_c = 1e-3 m/s): creep below v_c tau_w/tau_sy
    assert!(v.abs() < 1e-3 * tau_w / TAU_SY * 1.05, "creeps at {v} m/s");
}

#[test]
fn block_slides_at_the_speed_of_the_slip_law() {
    let (v, tau_w) = slide(0.2);
    let expect = (tau_w - TAU_SY) / ETA_S;
    // the block also shears internally: mean excess over the bottom of rho g sin H^2 / (3 mu)
    let shear = RHO * G * 0.2 * 0.05f64.powi(2) / (3.0 * 1.0e4);
    let err = (v - expect - shear).abs() / expect;
    eprintln!(
        "slide: tau_w = {tau_w:.1} Pa, block speed {v:.4} m/s, slip law {expect:.4} m/s \
         (+ internal shear {shear:.1e}), deviation {:.2} %",
        100.0 * err
    );
    assert!(err < 0.05);
}
