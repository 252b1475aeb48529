//! A block sliding on a free-slip floor (issue 12, stop 21): the time step must not brake it.
//!
//! A 0.2 m cube of a viscous Newtonian fluid (480 Pa s, the V-funnel's plastic viscosity) rests
//! on a plane floor under gravity tilted by alpha (tan alpha = 0.5), the floor and side walls
//! free-slip (wall_slip with zero yield stress and zero slip viscosity), the block clear of the
//! back wall. No tangential force acts on the block from outside, so by Newton's second law
//! its centre of mass moves along the floor by exactly g sin(alpha) t^2 / 2 whatever it does
//! inside (it also spreads). Any excess brake is a discretisation artefact.
//!
//! Measured at 20 mm, 0.5 s (this file, `--include-ignored --nocapture`; stop 21, with the
//! wall-normal projection on; without it within 0.3 %), centre of mass over Newton's at dt =
//! 5 / 1.25 ms:
//! - block clear of the back wall, default solve: 1.009 / 1.003 (spread 0.098 / 0.097 m);
//! - block leaving the back wall, divergence solve with tension (calib's default): 0.934 /
//!   0.589: the wall holds the fluid leaving it, since each step the divergence solve undoes
//!   the expansion between the wall and the fluid moving away from it, whatever dt is, so the
//!   hold grows with the number of steps;
//! - the same without the tension (`divergence_tension = false`, SPlisHSPlasH's rule): 1.025 /
//!   1.017 (the wall's initial push makes it a little more than Newton's).
//!
//! In the V-funnel, though, the tension is not what moves the outflow time with dt: without it
//! after the settling (`divergence_tension_until_s = 0`) series 1 (20 mm, restraint off)
//! empties at 6.13 / 6.80 / 7.10 s at 5 / 2.5 / 1.25 ms, as with it (6.13 / 6.75 / 7.09).
//! The free-slip channel below is what moved it: see `free_slip_channel_column_falls_freely`.

use super::*;

const SIN_A: Real = 0.447214;
const G: Real = 9.81;

fn slide(max_dt: Real, divergence_tension: bool, x0: Real) -> String {
    format!(
        r#"
name = "free_slip_slide"
dx_m = 0.02
end_time_s = 0.5
output_interval_s = 0.5
gravity_m_s2 = [{gx}, 0.0, {gz}]
[fluid]
density_kg_m3 = 2322.3
[rheology]
model = "newtonian"
viscosity_pa_s = 480.0
[wall_slip]
yield_stress_pa = 0.0
viscosity_pa_s_per_m = 0.0
[solver]
max_dt_s = {max_dt}
divergence_tension = {divergence_tension}
[[solid]]
name = "tank"
kind = "box"
min_m = [0.0, 0.0, 0.0]
max_m = [1.4, 0.1, 0.5]
open_faces = ["+z"]
[[fluid_block]]
min_m = [{x0}, 0.0, 0.0]
max_m = [{x1}, 0.1, 0.2]
"#,
        gx = G * SIN_A,
        gz = -G * (1.0 - SIN_A * SIN_A).sqrt(),
        x1 = x0 + 0.2,
    )
}

/// After the run: the centre of mass's displacement along the floor over g sin(alpha) t^2 / 2,
/// and the block's spread, the standard deviation of x about it, m.
fn slide_of(max_dt: Real, divergence_tension: bool, x0: Real) -> (Real, Real) {
    let spec = scene_of(&slide(max_dt, divergence_tension, x0));
    let mut w = world_of(&spec);
    let moments = |w: &World| {
        let n = w.fluid.len() as Real;
        let m = w.fluid.x.iter().map(|x| x[0]).sum::<Real>() / n;
        let v = w.fluid.x.iter().map(|x| (x[0] - m).powi(2)).sum::<Real>() / n;
        (m, v.sqrt())
    };
    let (x0, _) = moments(&w);
    w.run(
        spec.end_time_s,
        spec.output_interval_s,
        &mut |_, _| {},
        &mut |_, _| {},
    )
    .expect("slide runs");
    let t = spec.end_time_s;
    let (x1, sd) = moments(&w);
    ((x1 - x0) / (0.5 * G * SIN_A * t * t), sd)
}

/// The block from `x0` at 5 and 1.25 ms: the centre of mass and the spread the same within
/// 2 %, and (with `newton`, for a block clear of the back wall) the centre of mass Newton's
/// within 3 %.
fn assert_converged(divergence_tension: bool, x0: Real, newton: bool) {
    let (c5, s5) = slide_of(5e-3, divergence_tension, x0);
    let (c125, s125) = slide_of(1.25e-3, divergence_tension, x0);
    eprintln!(
        "divergence tension {divergence_tension}, block from x = {x0} m: centre of mass / (g sin a t^2/2) = {c5:.4} \
         (5 ms), {c125:.4} (1.25 ms); spread {s5:.4} / {s125:.4} m"
    );
    if newton {
        for c in [c5, c125] {
            assert!((c - 1.0).abs() < 0.03, "centre of mass at {c} of Newton's");
        }
    }
    assert!(
        (c5 / c125 - 1.0).abs() < 0.02,
        "centre of mass {c5} with 5 ms, {c125} with 1.25 ms (of Newton's)"
    );
    assert!(
        (s5 / s125 - 1.0).abs() < 0.02,
        "spread {s5} m with 5 ms, {s125} m with 1.25 ms"
    );
}

#[test]
fn free_slip_slide_follows_newton_at_any_dt() {
    assert_converged(true, 0.1, true);
}

/// The block starts against the back wall and leaves it.
#[test]
fn free_slip_slide_leaving_a_wall_without_divergence_tension_converges_in_dt() {
    assert_converged(false, 0.0, false);
}

/// The same with the default divergence solve with tension: the wall holds the fluid leaving
/// it, a little more at every step, so the answer moves with dt (the record of why issue
/// 12's V-funnel outflow time is not converged in dt).
#[test]
#[ignore = "with the divergence solve's tension a wall holds the fluid leaving it, per step (issue 12, stop 21)"]
fn free_slip_slide_leaving_a_wall_with_divergence_tension_converges_in_dt() {
    assert_converged(true, 0.0, false);
}

/// A column of the same fluid in a vertical free-slip channel, periodic in z, 65 x 75 mm (the
/// V-funnel's outlet) at 20 mm: nothing holds it, so it falls freely, v = g t.
fn channel(max_dt: Real, projection: bool) -> String {
    channel_with(max_dt, projection, "mirror")
}

/// The channel with `[solver] wall_pressure = wall_pressure`.
fn channel_with(max_dt: Real, projection: bool, wall_pressure: &str) -> String {
    format!(
        r#"
name = "free_slip_channel"
dx_m = 0.02
end_time_s = 0.2
output_interval_s = 0.2
[fluid]
density_kg_m3 = 2322.3
[rheology]
model = "newtonian"
viscosity_pa_s = 480.0
[wall_slip]
yield_stress_pa = 0.0
viscosity_pa_s_per_m = 0.0
[solver]
max_dt_s = {max_dt}
wall_normal_projection = {projection}
wall_pressure = "{wall_pressure}"
[domain]
min_m = [-0.1, -0.1, 0.0]
max_m = [0.165, 0.175, 0.4]
periodic = ["z"]
[[solid]]
name = "channel"
kind = "box"
min_m = [0.0, 0.0, 0.0]
max_m = [0.065, 0.075, 0.4]
open_faces = ["+z", "-z"]
[[fluid_block]]
min_m = [0.0, 0.0, 0.0]
max_m = [0.065, 0.075, 0.4]
"#
    )
}

/// The column's mean downward speed after 0.2 s over g t.
fn fall_ratio(max_dt: Real, projection: bool) -> Real {
    fall_ratio_of(&channel(max_dt, projection))
}

fn fall_ratio_of(scene: &str) -> Real {
    let spec = scene_of(scene);
    let mut w = world_of(&spec);
    w.run(
        spec.end_time_s,
        spec.output_interval_s,
        &mut |_, _| {},
        &mut |_, _| {},
    )
    .expect("channel runs");
    let vz = w.fluid.v.iter().map(|v| v[2]).sum::<Real>() / w.fluid.len() as Real;
    -vz / (G * spec.end_time_s)
}

/// Measured (stop 21): 1.0000 / 1.0000 at 5 / 1.25 ms with the wall-normal projection
/// (`wall_normal_projection = true`, not the default); without it (the rule of stops 1-20) the column reaches only 0.75 g t (mean speed
/// about 1.47 m/s against 1.96), the boundary particles' corrugation braking it at every step.
#[test]
fn free_slip_channel_column_falls_freely() {
    assert_falls_freely("mirror");
}

/// The projected channel with `wall_pressure` at 5 and 1.25 ms: the mean speed g t within 1 %.
fn assert_falls_freely(wall_pressure: &str) {
    for dt in [5e-3, 1.25e-3] {
        let r = fall_ratio_of(&channel_with(dt, true, wall_pressure));
        eprintln!(
            "free-slip channel, wall pressure {wall_pressure}, dt = {dt}: mean speed / (g t) = {r:.4}"
        );
        assert!(
            (r - 1.0).abs() < 0.01,
            "mean speed {r} of g t with dt = {dt}"
        );
    }
}

#[test]
#[ignore = "without the wall-normal projection (the default) the dummy particles' corrugation brakes a free fall (stop 21: 0.75 g t)"]
fn free_slip_channel_column_falls_freely_without_the_wall_projection() {
    let r = fall_ratio(5e-3, false);
    eprintln!("free-slip channel, unprojected: mean speed / (g t) = {r:.4}");
    assert!((r - 1.0).abs() < 0.01, "mean speed {r} of g t");
}

/// With the wall pressure extrapolated with its own gradient (`wall_pressure = "pressure"`,
/// see `hydrostatic::resting_column_with_extrapolated_wall_pressure`) a falling column is not
/// held: its pressure acceleration is zero. Measured (stop 23): 0.9911 / 1.0001 at 5 / 1.25 ms
/// ("relative", g - a: 0.9916 / 0.9979); the first step extrapolates with g, nothing known yet.
#[test]
fn free_slip_channel_column_falls_freely_with_extrapolated_wall_pressure() {
    assert_falls_freely("pressure");
}

/// The record of why the extrapolation uses g - a: with g alone (Adami's wall at rest) the side
/// walls hold a falling column up.
#[test]
#[ignore = "the hydrostatic wall pressure holds a falling column beside a free-slip wall (stop 23)"]
fn free_slip_channel_column_falls_freely_with_hydrostatic_wall_pressure() {
    let r = fall_ratio_of(&channel_with(5e-3, true, "hydrostatic"));
    eprintln!("free-slip channel, hydrostatic wall pressure: mean speed / (g t) = {r:.4}");
    assert!((r - 1.0).abs() < 0.01, "mean speed {r} of g t");
}
