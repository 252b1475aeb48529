use calib::scene;
use calib::sph::kernel::CubicSpline;
use calib::sph::*;
fn main() {
    let mut spec = scene::load(std::path::Path::new(
        &std::env::var("SC").unwrap_or("studies/scenes/hydrostatic.toml".into()),
    ))
    .unwrap();
    if let Ok(m) = std::env::var("MU") {
        spec.rheology = calib::rheology::RheologyConfig::Newtonian {
            viscosity_pa_s: m.parse().unwrap(),
        };
    }
    let mut w = World::new(spec.build().unwrap()).unwrap();
    w.run(std::env::var("T").map(|s| s.parse().unwrap()).unwrap_or(1.0), 0.5, &mut |w, s| {
        let f = &w.fluid;
        let k = CubicSpline::new(0.013);
        let v = 1e-6;
        let (mut a1, mut a2, mut one, mut n) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..f.len() {
            let z = f.x[i][2]; if !(z > 0.03 && z < 0.15) { continue; }
            let xi = f.x[i]; if xi[0] < 0.03 || xi[0] > 0.07 || xi[1] < 0.03 || xi[1] > 0.07 { continue; }
            let (mut s1, mut s2, mut s3) = (0.0, 0.0, 0.0);
            for j in 0..f.len() { if i == j { continue; } let r = xi - f.x[j]; let d = r.norm(); if d >= 0.026 { continue; }
                let gz = k.grad_factor(d) * r[2] * v;
                s1 += (f.kappa[i] + f.kappa[j] + f.kappa_v[i] + f.kappa_v[j]) * gz; s2 += (f.kappa[j] - f.kappa[i]) * gz; s3 += gz; }
            a1 += -s1; a2 += -s2; one += s3; n += 1.0;
        }
        println!("t {:.2} n {} mean -B^T kappa (z) {:.3}, antisym part {:.3}, sum V gradW z {:.4}, 2 kappa * that {:.3}", s.time, n, a1/n, a2/n, one/n, a1/n - a2/n);
    }, &mut |_, _| {}).unwrap();
}
