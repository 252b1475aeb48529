//! Diagnostic: the fit cost along lines through a point, for the recovery-test data.
//! cargo run --release --example landscape -- DX END A0 B0 DIR_A DIR_B STEP N
use calib::calibrate::{Bounds, Objective, Series, SimCache};
use calib::case::Hooks;
use calib::concrete::{ConcreteCase, MixBook, TestSpec};

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|s| s.parse().unwrap())
        .collect();
    let (dx, end, a0, b0, da, db, step, n) = (
        args[0],
        args[1],
        args[2],
        args[3],
        args[4],
        args[5],
        args[6],
        args[7] as i64,
    );
    let truth = [1500.0, 900.0];
    let mut mix = MixBook::shipped().get("series2").unwrap();
    let mut test = TestSpec::preset("jsce").unwrap();
    if let TestSpec::Vfunnel(v) = &mut test {
        v.end_time_s = end;
    }
    mix.mix.restraint.a_pa = truth[0];
    mix.mix.restraint.b_pa = truth[1];
    let o = ConcreteCase::new(test.clone(), mix.clone(), true, dx)
        .run(Hooks::default())
        .unwrap();
    let dir = std::path::PathBuf::from("/tmp/landscape");
    std::fs::create_dir_all(&dir).unwrap();
    let mut text = String::from("time_s,mass_kg\n");
    for (t, m) in o.time_s.iter().zip(&o.outflow_mass_kg) {
        text.push_str(&format!("{t},{m}\n"));
    }
    let p = dir.join("data.csv");
    std::fs::write(&p, text).unwrap();
    let data = Series::load(&p).unwrap();
    let cache = SimCache::new(dir.join("cache"));
    let pm = o.fill_mass_kg / o.fluid_particles as f64;
    let base = ConcreteCase::new(test, mix, true, dx);
    let obj = Objective::new(&data, base, Bounds::default(), &cache);
    let pts: Vec<[f64; 2]> = (-n..=n)
        .map(|k| [a0 + k as f64 * step * da, b0 + k as f64 * step * db])
        .collect();
    let ev = obj.simulate_batch(&pts).unwrap();
    println!("k,a,b,cost_kg,cost_particles,resid_particles");
    for (k, e) in (-n..=n).zip(&ev) {
        let c = obj.cost_of(e);
        let r: Vec<String> = obj
            .residuals(e.outcome.as_ref().unwrap())
            .iter()
            .map(|x| format!("{:.0}", x / pm))
            .collect();
        println!(
            "{k},{:.1},{:.1},{:.5},{:.3},{}",
            e.a_pa,
            e.b_pa,
            c,
            c / pm,
            r.join(" ")
        );
    }
}
