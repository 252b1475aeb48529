//! The pressure-viscosity split at a stiff viscosity (issue 12, stop 22): the V-funnel's
//! outflow must not depend on the time step.
//!
//! Scene: the JSCE V-funnel filled to the rim with a Newtonian 480 Pa s fluid (the mixes'
//! plastic viscosity, Table 2), free-slip walls, 20 mm (`studies/scenes/vfunnel_newtonian.toml`),
//! mass out at 0.5 and 1.0 s after the trap door opens. Here dt mu / (rho dx^2) = 2.6 at 5 ms:
//! the implicit viscosity is stiff, and the pressure-first split of stops 1-21 (pressure, then
//! viscosity) carries an error of that order, which no halving of dt removes quickly.
//!
//! Measured (stop 22), mass out at 0.5 s / 1.0 s:
//! - this file (`--include-ignored --nocapture`; samples every 0.5 s), dt = 5 / 1.25 ms:
//!   default split 4.77 / 4.22 kg and 9.75 / 8.73 kg (12.9 %, 11.7 % apart); lagged pressure
//!   with the wall-normal projection 4.98 / 4.95 kg and 9.53 / 9.42 kg (0.6 %, 1.2 %);
//! - `calib sim` on the same scene (samples every 0.1 s, so the steps land a little
//!   differently), dt = 5 / 2.5 / 1.25 ms: default 4.62 / 4.26 / 4.22 and 9.75 / 9.24 / 8.73
//!   kg (2.76 / 7.09 kg at 0.625 ms); the projection only 4.95 / 4.91 / 4.91 and 10.26 / 9.71
//!   / 9.55; the lagged pressure only 4.73 / 4.29 / 4.29 and 9.39 / 9.15 / 8.88; both 4.98 /
//!   4.98 / 4.95 and 9.53 / 9.49 / 9.46.
//!
//! Both together are an option, not the default: with them the hydrostatic column's bottom
//! wall carries 3999 Pa instead of rho g H = 4513 Pa (tests/it/hydrostatic.rs at 5 mm), a block
//! on an incline below the slip yield stress creeps at 5.3e-3 m/s (tests/it/wall_slip.rs), and
//! the VGM V-funnel (series 1, restraint off) still empties at 5.47 / 6.28 / 6.31 s with masses
//! at 3 s of 12.48 / 11.42 / 10.80 kg: the remaining dt dependence is the pressure-dependent
//! yield stress's (with both VGM angles 0: 3.58 / 3.79 / 3.85 s), not the split's.

use super::*;

const SCENE: &str = include_str!("../../studies/scenes/vfunnel_newtonian.toml");

/// Mass out (kg) at 0.5 and 1.0 s with the time-step cap `max_dt` and the split's options.
fn mass_out(max_dt: Real, lagged: bool, projected: bool) -> (Real, Real) {
    let mut spec = scene_of(SCENE);
    spec.solver.max_dt_s = Some(max_dt);
    spec.solver.lagged_pressure = Some(lagged);
    spec.solver.wall_normal_projection = Some(projected);
    let [a, b] = mass_out_at(&spec, [0.5, 1.0]);
    eprintln!(
        "dt {max_dt}, lagged {lagged}, projected {projected}: {a:.2} kg at 0.5 s, {b:.2} kg at 1.0 s"
    );
    (a, b)
}

/// Mass out (kg) of the funnel `spec` at the output times `times` (s).
fn mass_out_at<const N: usize>(spec: &SceneSpec, times: [Real; N]) -> [Real; N] {
    let mut w = world_of(spec);
    let mut at = [Real::NAN; N];
    w.run(
        spec.end_time_s,
        spec.output_interval_s,
        &mut |w, s| {
            for (k, t) in times.iter().enumerate() {
                if (s.time - t).abs() < 1e-6 {
                    at[k] = w.outflow_mass();
                }
            }
        },
        &mut |_, _| {},
    )
    .expect("the funnel runs");
    at
}

fn converges(lagged: bool, projected: bool) {
    let coarse = mass_out(0.005, lagged, projected);
    let fine = mass_out(0.00125, lagged, projected);
    for (c, f) in [(coarse.0, fine.0), (coarse.1, fine.1)] {
        let d = (c - f).abs() / f;
        assert!(
            d < 0.02,
            "5 ms {c:.3} kg vs 1.25 ms {f:.3} kg: {:.1} %",
            100.0 * d
        );
    }
}

#[test]
fn lagged_pressure_with_wall_projection_converges_in_dt() {
    converges(true, true);
}

#[test]
#[ignore = "the default split does not converge in dt at a stiff viscosity (stop 22: 4.77 vs \
            4.22 kg at 0.5 s)"]
fn default_split_converges_in_dt() {
    converges(false, false);
}

/// Mass out (kg) at 1.0 and 1.5 s of the funnel holding a Newtonian fluid of `mu` Pa s, with
/// `coupling_iterations` passes of the pressure-first split and the Cahouet-Chabard weight `w`
/// (`coupling_viscous_weight`), the default walls.
fn coupled_mass_out(mu: Real, max_dt: Real, passes: usize, w: Real) -> [Real; 2] {
    let text = SCENE.replace(
        "plastic_viscosity_pa_s = 480.0",
        &format!("plastic_viscosity_pa_s = {mu:.1}"),
    );
    assert_ne!(text, SCENE);
    let mut spec = scene_of(&text);
    spec.end_time_s = 1.5;
    spec.solver.max_dt_s = Some(max_dt);
    spec.solver.coupling_iterations = Some(passes);
    spec.solver.coupling_viscous_weight = Some(w);
    let at = mass_out_at(&spec, [1.0, 1.5]);
    eprintln!(
        "{mu} Pa s, dt {max_dt}, {passes} passes, w {w}: {:.3} kg at 1.0 s, {:.3} kg at 1.5 s",
        at[0], at[1]
    );
    at
}

/// `coupling_viscous_weight` (stop 30): at 3000 Pa s (dt mu / (rho dx^2) = 16 at 5 ms, 20 mm)
/// the default split (one pass) lets the funnel run 30 % fast at 5 ms; up to six coupling
/// passes with the viscous term in the pressure update (they stop once the viscosity leaves
/// the velocity within the density tolerance) give the 1.25 ms answer at 5 ms.
#[test]
fn the_coupled_split_converges_in_dt() {
    let fine = coupled_mass_out(3000.0, 0.00125, 6, 1.0);
    let coarse = coupled_mass_out(3000.0, 0.005, 6, 1.0);
    for (c, f) in coarse.iter().zip(fine.iter()) {
        let d = (c - f).abs() / f;
        assert!(
            d < 0.03,
            "5 ms {c:.3} kg vs 1.25 ms {f:.3} kg: {:.1} %",
            100.0 * d
        );
    }
    let split = coupled_mass_out(3000.0, 0.005, 1, 0.0);
    let d = (split[0] - fine[0]).abs() / fine[0];
    assert!(
        d > 0.15,
        "the default split at 5 ms: {:.3} kg vs {:.3} kg ({:.1} %)",
        split[0],
        fine[0],
        100.0 * d
    );
}

/// The steps of the funnel `spec` taken after the door opens (t > 0.01 s), to 0.2 s.
fn steps_after_the_door(mut spec: SceneSpec) -> Vec<Real> {
    spec.end_time_s = 0.2;
    let mut w = world_of(&spec);
    let mut dts = Vec::new();
    w.run(
        spec.end_time_s,
        spec.output_interval_s,
        &mut |_, _| {},
        &mut |w, s| {
            if w.time() > 0.01 {
                dts.push(s.dt);
            }
        },
    )
    .expect("the funnel runs");
    dts
}

/// `[solver] max_viscous_number` (stop 29): with D = 1 at the fluid's 480 Pa s every step is
/// at most D rho0 dx^2 / mu = 1 x 2322.3 x 0.02^2 / 480 = 1.935 ms, well under the 5 ms cap
/// and the CFL step, and the steps sit at that limit.
#[test]
fn the_viscous_number_caps_every_step() {
    let mut spec = scene_of(SCENE);
    spec.solver.max_viscous_number = Some(1.0);
    spec.solver.viscous_reference_pa_s = Some(480.0);
    let limit = 2322.3 * 0.02 * 0.02 / 480.0;
    let dts = steps_after_the_door(spec);
    let max = dts.iter().cloned().fold(0.0, Real::max);
    let min = dts.iter().cloned().fold(Real::INFINITY, Real::min);
    assert!(max <= limit * (1.0 + 1e-12), "{max} > {limit}");
    assert!(
        min > 0.9 * limit,
        "{min}: the steps are not at the viscous limit {limit}"
    );
    // without the option the same run steps at up to 5 ms (the cap) after the door
    let longest = steps_after_the_door(scene_of(SCENE))
        .into_iter()
        .fold(0.0, Real::max);
    assert!(longest > 2.0 * limit, "{longest}");
}

/// The coupling passes' guard (stop 31, `coupling_total_pressure`): a pass that leaves the
/// velocity further from the density constraint than the pass before is undone and ends the
/// passes. The VGM L-box at 30 mm (restraint on, 2 columns) holds particles of very different
/// apparent viscosity, where a particle's own mu overstates the coupled system's Schur
/// complement: without the guard, six passes with w = 1 diverged at 0.01 s (the error the
/// viscosity left, as first measured with |r| on the pressed particles too, grew 2.7e-2,
/// 3.0e-2, 6.1e-2, 0.18, 1.07 over one step's passes, and a particle left the domain). With it
/// the case runs to 0.5 s, every output's density error below 1 % (measured 0.19 %).
#[test]
fn coupling_passes_that_overshoot_are_undone() {
    let dir = tempfile::tempdir().unwrap();
    let calib = |args: &[&str]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_calib"))
            .args(args)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let first = dir.path().join("first");
    let first_s = first.to_str().unwrap();
    calib(&[
        "sim",
        "lbox",
        "--restraint",
        "on",
        "--columns",
        "2",
        "--dx",
        "0.03",
        "--end-time",
        "0.005",
        "--quiet",
        "--out",
        first_s,
    ]);
    let resolved = std::fs::read_to_string(first.join("scene.resolved.toml")).unwrap();
    let (head, rest) = resolved.split_once("[solver]\n").expect("a [solver] table");
    let text = format!(
        "{}[solver]\ncoupling_iterations = 6\ncoupling_viscous_weight = 1.0\n\
         coupling_total_pressure = true\n{rest}",
        head.replace("end_time_s = 0.005", "end_time_s = 0.5")
    );
    assert!(text.contains("end_time_s = 0.5\n"), "{text}");
    let scene = dir.path().join("lbox.toml");
    std::fs::write(&scene, text).unwrap();
    let out = dir.path().join("lbox");
    calib(&[
        "sim",
        scene.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = head
        .iter()
        .position(|h| *h == "density error [-]")
        .expect("a density error column");
    let (mut rows, mut worst) = (0, 0.0_f64);
    for l in lines {
        let e: f64 = l.split(',').nth(col).unwrap().parse().unwrap();
        worst = worst.max(e);
        rows += 1;
    }
    assert!(rows >= 5, "{rows} outputs");
    assert!(worst < 0.01, "density error up to {worst}");
}
