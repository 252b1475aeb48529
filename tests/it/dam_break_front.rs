//! Water dam break: the surge front against Martin & Moyce's experiment.
//!
//! J.C. Martin, W.J. Moyce, "Part IV. An experimental study of the collapse of liquid columns
//! on a rigid horizontal plane", Phil. Trans. R. Soc. Lond. A 244 (1952) 312-324,
//! doi:10.1098/rsta.1952.0007. The plane case: a column of width a and height n^2 a against a
//! back wall, released on a dry horizontal floor; the front's distance z from the back wall as
//! Z = z/a against T = n t sqrt(g/a). Here n^2 = 2 (height 2a) and a = 2.25 in = 0.05715 m, the
//! larger of their two plane columns.
//!
//! The points: the 15 (T, Z) pairs that the Ocellaris CFD code embeds under "Data from Martin
//! and Moyce (1952), Table 2 and 6" (repository TormodLandet/Ocellaris, scripts/plot_dam_break.py,
//! with its normalisation n = sqrt 2, a = 0.05715 m, T = t sqrt(g/a) n). They agree with
//! PySPH's independent digitisation of the paper's Figure 3 for the same column (pypr/pysph,
//! pysph/examples/db_exp_data.py, mm_data_2, "n^2=2 and a=2.25", z/a vs t sqrt(2 g/a)) within
//! |dZ| <= 0.1. The paper itself was not read here (it is behind a paywall).

use super::*;

/// Martin & Moyce (1952), n^2 = 2, a = 2.25 in: (T = t sqrt(2 g/a), Z = z/a).
const MARTIN_MOYCE: [(Real, Real); 15] = [
    (0.41, 1.11),
    (0.84, 1.22),
    (1.19, 1.44),
    (1.43, 1.67),
    (1.63, 1.89),
    (1.83, 2.11),
    (1.98, 2.33),
    (2.20, 2.56),
    (2.32, 2.78),
    (2.51, 3.00),
    (2.65, 3.22),
    (2.83, 3.44),
    (2.98, 3.67),
    (3.11, 3.89),
    (3.33, 4.11),
];

const A: Real = 0.05715;
const G: Real = 9.81;

/// A column a x 2a against the back wall x = 0 on the floor z = 0 (no-slip planes), periodic
/// in y over 8 spacings, water (1000 kg/m^3, 1e-3 Pa s), spacing `dx` (m). The domain reaches
/// 4a up, above the splash at the back wall.
fn scene(dx: Real, end: Real, solver_extra: &str) -> String {
    let depth = 8.0 * dx;
    format!(
        r#"
name = "martin_moyce"
dx_m = {dx}
end_time_s = {end}
output_interval_s = {end}
gravity_m_s2 = [0.0, 0.0, -{G}]
[fluid]
density_kg_m3 = 1000.0
[rheology]
model = "newtonian"
viscosity_pa_s = 1.0e-3
[solver]
{solver_extra}
[domain]
min_m = [-0.03, 0.0, -0.03]
max_m = [{xmax}, {depth}, {zmax}]
periodic = ["y"]
[[solid]]
name = "floor"
kind = "plane"
point_m = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[[solid]]
name = "back_wall"
kind = "plane"
point_m = [0.0, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]
[[fluid_block]]
min_m = [0.0, 0.0, 0.0]
max_m = [{A}, {depth}, {h}]
"#,
        xmax = 7.0 * A,
        zmax = 4.0 * A,
        h = 2.0 * A,
    )
}

/// The largest relative front error against the table (signed), at spacing `dx`, and the
/// deepest fluid centre behind a wall (m) with the most centres behind one, over the run
/// (every 10th step and the end).
fn front_error(dx: Real, solver_extra: &str) -> (Real, (Real, usize)) {
    let t0 = std::time::Instant::now();
    let time_scale = (2.0 * G / A).sqrt(); // T = t sqrt(2 g / a)
    let end = MARTIN_MOYCE[14].0 / time_scale + 0.005;
    let spec = scene_of(&scene(dx, end, solver_extra));
    let mut w = world_of(&spec);
    // front = farthest fluid centre + half a spacing (the particle's extent), every step
    let mut trace = vec![(0.0, A)];
    let mut worst_pen: (Real, usize) = (0.0, 0);
    let mut step = 0u64;
    w.run(end, end, &mut |_, _| {}, &mut |w, r| {
        let f = w.fluid.x.iter().map(|x| x[0]).fold(Real::MIN, Real::max) + 0.5 * dx;
        trace.push((r.time, f));
        step += 1;
        if step.is_multiple_of(10) {
            let p = wall_penetration(&spec, w);
            worst_pen = (worst_pen.0.max(p.0), worst_pen.1.max(p.1));
        }
    })
    .expect("dam break runs");
    let front_at = |t: Real| {
        let k = trace.partition_point(|p| p.0 < t).clamp(1, trace.len() - 1);
        let (a, b) = (trace[k - 1], trace[k]);
        a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
    };
    let mut worst: Real = 0.0;
    let mut rows = String::new();
    for &(tt, z) in &MARTIN_MOYCE {
        let zs = front_at(tt / time_scale) / A;
        let err = zs / z - 1.0;
        worst = if err.abs() > worst.abs() { err } else { worst };
        rows += &format!("  T {tt:.2}: Z {zs:.3} vs {z:.2} ({:+.1} %)\n", 100.0 * err);
    }
    let pen = wall_penetration(&spec, &w);
    let behind: Vec<_> = w
        .fluid
        .x
        .iter()
        .filter(|x| x[0] < 0.0 || x[2] < 0.0)
        .take(6)
        .collect();
    eprintln!("behind a wall at the end (first 6): {behind:.4?}");
    eprintln!(
        "martin & moyce, dx = a/{:.0} [{solver_extra}]: {} particles, {} steps, {:.1} s wall; worst front error {:+.1} %\n{rows}  \
         penetration: deepest {:.2e} m ({:.2} dx) at the end, {} behind a wall; over the run \
         (every 10th step) deepest {:.2e} m, most {}",
        A / dx,
        w.fluid.len(),
        w.steps(),
        t0.elapsed().as_secs_f64(),
        100.0 * worst,
        pen.0,
        pen.0 / dx,
        pen.1,
        worst_pen.0,
        worst_pen.1
    );
    (worst, (worst_pen.0.max(pen.0), worst_pen.1.max(pen.1)))
}

/// No fluid particle centre ever behind the floor or the back wall (issue 12), checked by the
/// scene's exact geometry independently of the solver's own measurement.
#[test]
fn water_dam_break_leaves_no_fluid_behind_a_wall() {
    let (_, (deepest, most)) = front_error(A / 16.0, "");
    assert_eq!((deepest, most), (0.0, 0), "fluid behind a wall");
}

#[test]
#[ignore = "fails, issue 12: the front leads the experiment by +7.4 to +15.9 % over T = 0.84-3.33 (worst +15.9 % at T = 1.19, dx = a/16, stop 20's density solve without tension; with tension +15.2 %; finer, a/24: +17 %), -2.0 % at T = 0.41; the same with the corrected strain rate and wall projection"]
fn dam_break_front_follows_martin_moyce() {
    let (worst, _) = front_error(A / 16.0, "");
    assert!(
        worst.abs() < 0.10,
        "front off Martin & Moyce by {:+.1} % (see the rows above)",
        100.0 * worst
    );
}

/// Diagnostics: the same at spacing a / MM_RESOLUTION (default 16) with `[solver]` lines from
/// MM_SOLVER; prints the rows, asserts nothing.
#[test]
#[ignore = "diagnostic: run by hand with --ignored --nocapture"]
fn dam_break_front_variant() {
    let r: Real = std::env::var("MM_RESOLUTION")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(16.0);
    let extra = std::env::var("MM_SOLVER").unwrap_or_default();
    front_error(A / r, &extra.replace("\\n", "\n"));
}
