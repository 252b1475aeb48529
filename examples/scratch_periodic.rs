use calib::rheology::RheologyConfig;
use calib::sph::*;
fn main() {
    let dx = 0.01;
    let n = 12;
    let mut fluid = Vec::new();
    let mut vel = Vec::new();
    let mut s = 1u64;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                fluid.push(Vec3::new(
                    (i as Real + 0.5) * dx,
                    (j as Real + 0.5) * dx,
                    (k as Real + 0.5) * dx,
                ));
                vel.push(Vec3::new(rnd(), rnd(), rnd()) * 0.5);
            }
        }
    }
    let hr: Real = std::env::var("HR")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1.3);
    let setup = WorldSetup {
        spacing: dx,
        smoothing_length: hr * dx,
        rest_density: 1000.0,
        gravity: Vec3::ZERO,
        fluid_positions: fluid,
        fluid_velocities: vel,
        boundary_positions: vec![],
        boundary_volume_m3: 1e-6,
        boundary_solid: vec![],
        solids: vec![],
        domain_min: Vec3::ZERO,
        domain_max: Vec3::new(n as Real * dx, n as Real * dx, n as Real * dx),
        periodic: [true; 3],
        outlets: vec![],
        probes: vec![],
        stop: StopConditions::default(),
        distance: None,
        rheology: RheologyConfig::Newtonian {
            viscosity_pa_s: 0.0,
        }
        .build(),
        params: SolverParams::default(),
        start_time_s: 0.0,
    };
    let mut w = World::new(setup).unwrap();
    for _ in 0..3 {
        let r = w.step(1.0);
        println!("{:?}", r);
    }
}
