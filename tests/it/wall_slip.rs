//! Wall slip (spec section 4): a viscous block on an inclined floor, periodic along and across
//! the slope. The wall traction balances the block's weight along the slope,
//! tau_w = rho g sin(alpha) H; the block sticks while tau_w < tau_sy and slides at
//! v = (tau_w - tau_sy) / eta_s beyond it.

use super::*;

const RHO: Real = 2300.0;
const G: Real = 9.81;
const TAU_SY: Real = 80.0; // Table 2, series 2
const ETA_S: Real = 500.0;

fn incline(sin_a: Real, dx: Real, layers: usize, end: Real, solver: &str) -> String {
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
[solver]
{solver}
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
    slide_with(sin_a, "")
}

/// [`slide`] with `solver` lines in `[solver]`.
fn slide_with(sin_a: Real, solver: &str) -> (Real, Real) {
    let (dx, layers) = (0.005, 10);
    let spec = scene_of(&incline(sin_a, dx, layers, 1.5, solver));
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

/// The block's internal shear: the mean speed over the bottom layer's, rho g sin(a) H^2 / (3 mu)
/// (H = 50 mm, mu = 1e4 Pa s).
fn internal_shear(sin_a: Real) -> Real {
    RHO * G * sin_a * 0.05f64.powi(2) / (3.0 * 1.0e4)
}

/// With the wall-normal projection the dummy walls' corrugation no longer brakes the block, and
/// the slip law alone must hold it (stop 22). Linearised at the step's start velocity
/// (`slip_drag_from_start_velocity`) the regularised stick branch gives the law's creep,
/// v = tau_w / (eta_s + tau_sy / v_c), plus the block's internal shear. Measured (stop 22):
/// 7.76e-4 m/s against 7.95e-4 (-2.3 %).
#[test]
fn block_creeps_at_the_law_when_the_drag_is_linearised_at_the_start_velocity() {
    let (v, tau_w) = slide_with(
        0.05,
        "wall_normal_projection = true\nslip_drag_from_start_velocity = true",
    );
    let expect = tau_w / (ETA_S + TAU_SY / 1e-3) + internal_shear(0.05);
    eprintln!("stick, projected, start-velocity drag: {v:.3e} m/s, law + shear {expect:.3e} m/s");
    assert!((v - expect).abs() < 0.05 * expect, "creeps at {v} m/s");
}

/// The diagnosis of stop 22: linearised at the predicted velocity v* = v + dt g sin(a) (the
/// default), the drag coefficient eta_s + tau_sy / |v*| sees one step of acceleration more
/// than the solution, so the block creeps at the root of tau_w = (eta_s + tau_sy / (v + dt g
/// sin a)) v (dt = the 5 ms cap), plus its internal shear: 5.15e-3 m/s, measured 5.28e-3
/// (+2.4 %; the law allows 7.0e-4). Without the projection the dummy walls' corrugation
/// friction hides it: `block_sticks_below_the_slip_yield_stress` measures 6.89e-4.
#[test]
fn block_creeps_at_the_predicted_velocity_linearisations_root_with_the_projection() {
    let (v, tau_w) = slide_with(0.05, "wall_normal_projection = true");
    let a_dt = G * 0.05 * 5e-3;
    // bisection on f(v) = (eta_s + tau_sy / (v + a dt)) v - tau_w, increasing in v
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if (ETA_S + TAU_SY / (mid + a_dt)) * mid > tau_w {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let expect = 0.5 * (lo + hi) + internal_shear(0.05);
    eprintln!("stick, projected, predicted-velocity drag: {v:.3e} m/s, root + shear {expect:.3e}");
    assert!((v - expect).abs() < 0.05 * expect, "creeps at {v} m/s");
}

/// The drag's Picard passes (`slip_drag_passes = 3`, stop 27): each viscosity solve after the
/// first linearises the drag at the last one's solution, so that the fixed point is the law at
/// the step's end velocity, and the block creeps at the law's speed plus its internal shear, as
/// with the start-velocity linearisation but without its lag of a step. Measured (stop 27):
/// 7.78e-4 m/s against 7.95e-4 (-2.1 %) with 3 and with 5 passes; with 2, 1.51e-3.
#[test]
fn block_creeps_at_the_law_with_the_drags_picard_passes() {
    let (v, tau_w) = slide_with(0.05, "wall_normal_projection = true\nslip_drag_passes = 3");
    let expect = tau_w / (ETA_S + TAU_SY / 1e-3) + internal_shear(0.05);
    eprintln!("stick, projected, 3 drag passes: {v:.3e} m/s, law + shear {expect:.3e} m/s");
    assert!((v - expect).abs() < 0.05 * expect, "creeps at {v} m/s");
}
