use calib::rheology::RheologyConfig;
use calib::sph::*;

fn box_walls(min: Vec3, max: Vec3, s: Real, layers: usize) -> Vec<Vec3> {
    // lattice cells outside [min,max] within `layers` cells, centred half a spacing out
    let mut out = Vec::new();
    let n: Vec<i64> = (0..3)
        .map(|d| ((max[d] - min[d]) / s).round() as i64)
        .collect();
    let l = layers as i64;
    for i in -l..n[0] + l {
        for j in -l..n[1] + l {
            for k in -l..n[2] + l {
                let inside = i >= 0 && j >= 0 && k >= 0 && i < n[0] && j < n[1] && k < n[2];
                if !inside {
                    out.push(Vec3::new(
                        min[0] + (i as Real + 0.5) * s,
                        min[1] + (j as Real + 0.5) * s,
                        min[2] + (k as Real + 0.5) * s,
                    ));
                }
            }
        }
    }
    out
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mu: Real = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(50.0);
    let layers: usize = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(1);
    let bs: Real = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(1.0);
    let dx = 0.01;
    let (lx, ly, _hz) = (0.1, 0.1, 0.2);
    let mut fluid = Vec::new();
    for i in 0..10 {
        for j in 0..10 {
            for k in 0..20 {
                fluid.push(Vec3::new(
                    (i as Real + 0.5) * dx,
                    (j as Real + 0.5) * dx,
                    (k as Real + 0.5) * dx,
                ));
            }
        }
    }
    let b = box_walls(Vec3::ZERO, Vec3::new(lx, ly, 0.3), bs * dx, layers);
    let nb = b.len();
    let setup = WorldSetup {
        spacing: dx,
        smoothing_length: std::env::var("HR")
            .ok()
            .and_then(|s| s.parse::<Real>().ok())
            .unwrap_or(1.3)
            * dx,
        rest_density: 2300.0,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        fluid_positions: fluid,
        fluid_velocities: vec![],
        boundary_positions: b,
        boundary_volume_m3: (bs * dx).powi(3),
        boundary_solid: vec![0; nb],
        solids: vec![SolidInfo {
            name: "box".into(),
            remove_at_s: None,
        }],
        domain_min: Vec3::new(-0.05, -0.05, -0.05),
        domain_max: Vec3::new(0.15, 0.15, 0.35),
        periodic: [false; 3],
        outlets: vec![],
        probes: vec![],
        stop: StopConditions::default(),
        distance: None,
        rheology: RheologyConfig::Newtonian { viscosity_pa_s: mu }.build(),
        params: SolverParams::default(),
        start_time_s: 0.0,
    };
    let mut w = World::new(setup).unwrap();
    let t0 = std::time::Instant::now();
    w.run(1.0, 0.1, &mut |w, s| {
        let f = &w.fluid;
        // bottom-layer pressures & linear fit
        let (mut sz, mut sp, mut szz, mut szp, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let mut minz: Real = 1.0;
        for i in 0..f.len() { let z = f.x[i][2]; minz = minz.min(z); if z > 0.03 && z < 0.15 { sz += z; sp += f.p[i]; szz += z*z; szp += z*f.p[i]; n += 1.0; } }
        let slope = (n*szp - sz*sp)/(n*szz - sz*sz); let icpt = (sp - slope*sz)/n;
        let maxz = f.x.iter().map(|x| x[2]).fold(0.0, Real::max);
        println!("t {:.3} ke {:.3e} vmax {:.3e} derr {:.2e} p(0) fit {:.1} (rho g H {:.1}) slope {:.1} (-rho g {:.1}) minz {:.4} maxz {:.4} step {:?}", s.time, s.kinetic_energy, s.max_speed, s.density_error, icpt, 2300.0*9.81*0.2, slope, -2300.0*9.81, minz, maxz, w.last_step());
    }, &mut |_, _| {}).unwrap();
    println!(
        "wall {:.2}s counters {:?}",
        t0.elapsed().as_secs_f64(),
        w.counters
    );
}
