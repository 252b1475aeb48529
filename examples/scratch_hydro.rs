use calib::scene;
use calib::sph::*;
fn main() {
    let spec = scene::load(std::path::Path::new("studies/scenes/hydrostatic.toml")).unwrap();
    let mut w = World::new(spec.build().unwrap()).unwrap();
    let mut acc = [0.0f64; 6];
    w.run(1.0, 0.1, &mut |w, s| {
        let f = &w.fluid;
        let fit = |vals: &dyn Fn(usize) -> f64| {
            let (mut sz, mut sp, mut szz, mut szp, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for i in 0..f.len() { let z = f.x[i][2]; if z > 0.03 && z < 0.15 { let p = vals(i); sz += z; sp += p; szz += z*z; szp += z*p; n += 1.0; } }
            (n*szp - sz*sp)/(n*szz - sz*sz)
        };
        let sk = fit(&|i| f.kappa[i]); let sv = fit(&|i| f.kappa_v[i]); let sp = fit(&|i| f.p[i]);
        println!("t {:.2} slope kappa {:.3} kappa_v {:.3} p/rho0 {:.3} (g 9.81) ke {:.2e} dt {:.4} rho mean {:.5}", s.time, sk, sv, sp/2300.0, s.kinetic_energy, w.last_step().dt, f.rho.iter().sum::<f64>()/f.len() as f64/2300.0);
        acc[0] += 0.0;
    }, &mut |_, _| {}).unwrap();
}
