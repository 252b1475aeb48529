//! Hydrostatic column (spec section 8): p(z) = rho g (H - z).

use super::*;
use calib::scene::schema::ViscosityOperatorKind;

const SCENE: &str = include_str!("../../studies/scenes/hydrostatic.toml");

/// With the default viscous operator, the deferred stress divergence (a fluid at rest has no
/// stress, so the pressure alone carries the weight whatever the operator). Until stop 23 a
/// second test ran the same column with that operator named explicitly: since it became the
/// default the two ran the same bits (4593.7 Pa both), so it went, for the test below.
#[test]
fn resting_column_has_hydrostatic_pressure() {
    column(None);
}

/// The same column with the pressure extrapolated into the walls with its own gradient
/// (`[solver] wall_pressure = "pressure"`, after Adami et al. 2012): beside a side wall the
/// mirrored pressure adds nothing along the wall, so those particles lack part of their support
/// (the kernel's fluid share is truncated); the extrapolated pressure supplies it. Measured at
/// 5 mm (stop 23), bottom wall / bulk line / gradient against rho g H and rho g: -0.49 / -0.51
/// / +0.02 % with "pressure", -0.46 / -0.53 / -0.11 % with "relative", +1.80 / +1.67 / +1.96 %
/// with "mirror" (the default); held here to 1 %.
#[test]
fn resting_column_with_extrapolated_wall_pressure() {
    let text = format!("{SCENE}\n[solver]\nwall_pressure = \"pressure\"\n");
    column_text(&text, None, 0.01);
}

/// The same column with the wall-normal projection of the pressure systems (`[solver]
/// wall_normal_projection = true`, not the default) by its span rule (`wall_projection_span =
/// true`: each particle's wall sum in the span of the wall normals it sees,
/// `sph::boundary::NormalSpan`) and the extrapolated wall pressure. Measured at 5 mm (stop
/// 27): bottom wall / bulk line / gradient -0.37 / -0.48 / +0.09 %; held to 1 % as the column
/// above. The projection's other rule (`wall_projection_span = false`, stop 21's), each
/// boundary particle's term on its own wall's normal, fails here (stop 26: wall -4.9 %) and
/// leaves the bottom corners short of rho g (H - z) (the worst bottom-layer particle by 49 %)
/// with a checkerboard beside the side walls, which `assert_bottom_layer` catches. With the
/// mirrored pressure (`wall_pressure = "mirror"`) the projected column measures +3.2 % on the
/// bottom wall at 5 mm: the side walls' lattice no longer holds the particles beside them up,
/// the mirror's missing support along a side wall (see `WallPressure::Mirror`) is all that is
/// left; not held by a test.
#[test]
fn resting_column_with_the_wall_normal_projection() {
    let text = format!(
        "{SCENE}\n[solver]\nwall_pressure = \"pressure\"\nwall_normal_projection = true\n\
         wall_projection_span = true\n"
    );
    assert_bottom_layer(column_text(&text, None, 0.01));
}

fn column(operator: Option<ViscosityOperatorKind>) {
    column_text(SCENE, operator, 0.03);
}

/// With the projection, the bottom layer's particles, corners included, each within 5 % of
/// rho g (H - z) (measured at 5 mm, stop 27: the largest deviation -1.20 %; with the
/// per-particle rule of stop 21 restored in a scratch build, -49.1 % and the wall 4290.3 Pa).
/// Not asserted for the columns above: with the mirrored pressure and no projection the
/// largest deviation is +5.7 %, with the extrapolated pressure -1.6 %.
fn assert_bottom_layer(deviation: Real) {
    assert!(deviation.abs() < 0.05, "bottom layer off by {deviation}");
}

/// The column of `scene` at 5 mm: bottom wall pressure, the bulk line's bottom pressure and its
/// gradient within `tol` (relative) of rho g H and rho g.
fn column_text(scene: &str, operator: Option<ViscosityOperatorKind>, tol: Real) -> Real {
    // dx = 5 mm (20 x 20 x 40 particles). At the shipped 10 mm the same checks measure +5 %
    // (wall) and +3.8 % (extrapolated): the error halves per halving of dx (+1.1 %, +0.8 % here).
    let mut spec = scene_of(scene).with_dx(0.005);
    spec.solver.viscosity_operator = operator;
    let mut w = world_of(&spec);
    let (rho0, g) = (2300.0, 9.81);
    let dx = spec.dx_m;
    // fluid height from the particle count: N dx^3 / A
    let n0 = w.fluid.len();
    let h_fluid = n0 as Real * dx.powi(3) / (0.1 * 0.1);
    assert!((h_fluid - 0.2).abs() < 1e-9);
    // Time-average the pressure of every particle over the last 0.4 s of steps (the DFSPH
    // pressure is a per-step Lagrange multiplier; its step-to-step noise averages out).
    let mut sum_p = vec![0.0; n0];
    let mut sum_z = vec![0.0; n0];
    let mut count = 0usize;
    let mut wall_fz = 0.0;
    let mut max_err: Real = 0.0;
    w.run(
        spec.end_time_s,
        spec.output_interval_s,
        &mut |_, s| {
            if s.time > 0.5 {
                max_err = max_err.max(s.density_error);
            }
        },
        &mut |w, _| {
            if w.time() > 0.6 {
                for i in 0..w.fluid.len() {
                    let id = w.fluid.id[i] as usize;
                    sum_p[id] += w.fluid.p[i];
                    sum_z[id] += w.fluid.x[i][2];
                }
                count += 1;
                // force on the bottom wall: boundary particles below its surface z = 0
                wall_fz += w.pressure_force_on(&|x, _| x[2] < 0.0)[2];
            }
        },
    )
    .expect("column runs");
    assert_eq!(w.fluid.len(), n0, "no particle lost");
    // No particle outside the walls.
    for x in &w.fluid.x {
        assert!(
            x[0] > 0.0 && x[0] < 0.1 && x[1] > 0.0 && x[1] < 0.1 && x[2] > 0.0,
            "particle outside the box at {x:?}"
        );
    }
    assert!(max_err < 0.01, "density error {max_err}");
    // Least-squares line p = p0 + s z over the bulk (away from the bottom and surface layers).
    let pts: Vec<(Real, Real)> = (0..n0)
        .map(|i| (sum_z[i] / count as Real, sum_p[i] / count as Real))
        .filter(|(z, _)| *z > 0.03 && *z < 0.15)
        .collect();
    let (p_bottom, slope) = line_fit(&pts);
    // The bottom layer (centres below one spacing), corners included: the largest relative
    // deviation of a particle's mean pressure from rho g (H - z), returned.
    let bottom_layer = (0..n0)
        .filter(|&i| sum_z[i] / (count as Real) < dx)
        .map(|i| {
            let (z, p) = (sum_z[i] / count as Real, sum_p[i] / count as Real);
            p / (rho0 * g * (h_fluid - z)) - 1.0
        })
        .fold(0.0, |a: Real, b| if b.abs() > a.abs() { b } else { a });
    eprintln!(
        "bottom layer: largest deviation {:+.2} % of rho g (H - z)",
        100.0 * bottom_layer
    );
    let expected = rho0 * g * h_fluid;
    // The bottom pressure: the load on the bottom wall over its area (side walls carry none).
    let p_wall = -wall_fz / count as Real / (0.1 * 0.1);
    eprintln!("bottom wall pressure {p_wall:.1} Pa vs rho g H {expected:.1} Pa");
    assert!(
        (p_wall - expected).abs() < tol * expected,
        "bottom wall pressure {p_wall} vs {expected}"
    );
    eprintln!("bottom pressure {p_bottom:.1} Pa vs rho g H {expected:.1} Pa; gradient {slope:.1} vs {:.1}; density error {max_err:.2e}", -rho0 * g);
    assert!(
        (p_bottom - expected).abs() < tol * expected,
        "bottom pressure {p_bottom} vs {expected}"
    );
    assert!(
        (slope + rho0 * g).abs() < tol * rho0 * g,
        "pressure gradient {slope}"
    );
    bottom_layer
}
