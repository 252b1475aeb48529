use calib::rheology::RheologyConfig;
use calib::sph::*;
fn main() {
    let mu: Real = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(460.0);
    let hr: Real = std::env::args()
        .nth(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(1.3);
    let dx = 0.01;
    let (lx, ly, lz) = (0.6, 0.22, 0.4);
    let mut fluid = Vec::new();
    for i in 0..21 {
        for j in 0..21 {
            for k in 0..26 {
                fluid.push(Vec3::new(
                    (i as Real + 0.5) * dx,
                    (j as Real + 0.5) * dx,
                    (k as Real + 0.5) * dx,
                ));
            }
        }
    }
    let mut b = Vec::new();
    let n = [60i64, 22, 40];
    let l = (2.0 * hr).ceil() as i64;
    for i in -l..n[0] + l {
        for j in -l..n[1] + l {
            for k in -l..n[2] + l {
                let inside = i >= 0 && j >= 0 && k >= 0 && i < n[0] && j < n[1] && k < n[2];
                if !inside {
                    b.push(Vec3::new(
                        (i as Real + 0.5) * dx,
                        (j as Real + 0.5) * dx,
                        (k as Real + 0.5) * dx,
                    ));
                }
            }
        }
    }
    let nb = b.len();
    let setup = WorldSetup {
        spacing: dx,
        smoothing_length: hr * dx,
        rest_density: 2300.0,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        fluid_positions: fluid,
        fluid_velocities: vec![],
        boundary_positions: b,
        boundary_volume_m3: 1e-6,
        boundary_solid: vec![0; nb],
        solids: vec![SolidInfo {
            name: "box".into(),
            remove_at_s: None,
        }],
        domain_min: Vec3::new(-0.05, -0.05, -0.05),
        domain_max: Vec3::new(lx + 0.05, ly + 0.05, lz + 0.05),
        periodic: [false; 3],
        outlets: vec![],
        probes: vec![Probe {
            name: "front".into(),
            kind: ProbeKind::Front {
                origin: Vec3::ZERO,
                direction: Vec3::new(1.0, 0.0, 0.0),
                within: None,
            },
        }],
        stop: StopConditions::default(),
        distance: None,
        rheology: RheologyConfig::Newtonian { viscosity_pa_s: mu }.build(),
        params: SolverParams::default(),
        start_time_s: 0.0,
    };
    let mut w = World::new(setup).unwrap();
    let t0 = std::time::Instant::now();
    w.run(
        2.0,
        0.25,
        &mut |w, s| {
            println!(
                "t {:.2} front {:.3} ke {:.3e} vmax {:.3} derr {:.1e} {:?}",
                s.time,
                s.probes[0],
                s.kinetic_energy,
                s.max_speed,
                s.density_error,
                w.last_step()
            )
        },
        &mut |_, _| {},
    )
    .unwrap();
    let c = &w.counters;
    println!(
        "wall {:.2}s steps {} mean dt {:.2e} iters visc {} pres {} div {}",
        t0.elapsed().as_secs_f64(),
        c.steps,
        2.0 / c.steps as f64,
        c.viscosity_iterations,
        c.pressure_iterations,
        c.divergence_iterations
    );
    for (n, t) in c.stages() {
        println!("  {n:20} {t:.2}s");
    }
}
