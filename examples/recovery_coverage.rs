//! Diagnostic: how often `calib fit`'s reported uncertainty covers the truth. For several
//! generating (a, b) and starts, simulates series-2 data at dx = 20 mm (1.5 s), fits it as the
//! recovery test does, and prints the error of the identifiable quantity in standard errors.
//!
//! cargo run --release --example recovery_coverage [-- CACHE_DIR]
use calib::calibrate::{self, Bounds, Fidelity, FitJob, Identifiability, Series};
use calib::case::Hooks;
use calib::concrete::{ConcreteCase, MixBook, TestSpec};

fn main() {
    let cache = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "/tmp/recovery_coverage".into());
    let cache = std::path::PathBuf::from(cache);
    std::fs::create_dir_all(&cache).unwrap();
    // the first nine were used while developing the valley trace (the last four of them first
    // run as a hold-out, which then led to the strain-limit direction); the last three were
    // run once the method was frozen
    let cases: [([f64; 2], [f64; 2]); 12] = [
        ([1500.0, 900.0], [400.0, 2200.0]),
        ([1500.0, 900.0], [2600.0, 300.0]),
        ([1100.0, 1200.0], [2500.0, 2500.0]),
        ([600.0, 1800.0], [2200.0, 600.0]),
        ([2200.0, 1500.0], [500.0, 500.0]),
        ([300.0, 600.0], [2700.0, 2700.0]),
        ([2700.0, 2400.0], [300.0, 300.0]),
        ([1800.0, 2600.0], [200.0, 1000.0]),
        ([1000.0, 500.0], [2000.0, 2800.0]),
        ([800.0, 2400.0], [2800.0, 200.0]),
        ([2000.0, 800.0], [200.0, 2600.0]),
        ([1300.0, 1600.0], [100.0, 100.0]),
    ];
    println!("truth_a,truth_b,start_a,start_b,fit_a,fit_b,cost_kg,evals,identifiable,quantity,value,truth,se,error_in_se");
    for (k, (truth, start)) in cases.iter().enumerate() {
        let mut mix = MixBook::shipped().get("series2").unwrap();
        mix.mix.restraint.a_pa = truth[0];
        mix.mix.restraint.b_pa = truth[1];
        let mut test = TestSpec::preset("jsce").unwrap();
        if let TestSpec::Vfunnel(v) = &mut test {
            v.end_time_s = 1.5;
        }
        let o = ConcreteCase::new(test, mix, true, 0.02)
            .run(Hooks::default())
            .unwrap();
        let mut text = String::from("time_s,mass_kg\n");
        for (t, m) in o.time_s.iter().zip(&o.outflow_mass_kg) {
            text.push_str(&format!("{t},{m}\n"));
        }
        let p = cache.join(format!("data{k}.csv"));
        std::fs::write(&p, text).unwrap();
        let data = Series::load(&p).unwrap();
        let mix = MixBook::shipped().get("series2").unwrap();
        let mut job = FitJob::new(data, mix, cache.join("sims"));
        job.fidelity = Fidelity::Coarse;
        job.dx_m = 0.02;
        job.bounds = Bounds::default();
        job.start_pa = Some(*start);
        job.max_iters = 40;
        job.cost_tolerance_kg = 2e-4;
        let (r, _) = calibrate::fit(&job, |_| {}).unwrap();
        let u = r.uncertainty.unwrap();
        eprintln!(
            "case {k}: sd {:.4} ({}) jitter {:?} eig {:?} se {:?} {:?} corr {:?}",
            u.residual_sd_kg,
            u.residual_sd_from,
            u.jitter_sd_kg,
            u.eigenvalues,
            u.standard_error_a_pa,
            u.standard_error_b_pa,
            u.correlation
        );
        if let Some(v) = &u.valley {
            eprintln!(
                "  valley {:?} along {:?} ssr {:?} se {:?} lowest {:?} local err {:.1} deg bend {:?} rises {} se_along {:?} strain-limit angle {:.2} se {:?} uses {}",
                v.points_pa, v.along_pa, v.ssr_kg2, v.ssr_se_kg2, v.lowest_cost_kg, v.local_error_deg, v.bend_pa, v.rises, v.standard_error_along_pa, v.strain_limit_angle_deg, v.chord_angle_se_deg, v.uses_strain_limit
            );
        }
        let (q, v, t, se) = match u.identifiable {
            Identifiability::Both => {
                // the worse of the two, in standard errors
                let ea = (r.a_pa - truth[0]) / u.standard_error_a_pa.unwrap();
                let eb = (r.b_pa - truth[1]) / u.standard_error_b_pa.unwrap();
                if ea.abs() >= eb.abs() {
                    (
                        "a".to_string(),
                        r.a_pa,
                        truth[0],
                        u.standard_error_a_pa.unwrap(),
                    )
                } else {
                    (
                        "b".to_string(),
                        r.b_pa,
                        truth[1],
                        u.standard_error_b_pa.unwrap(),
                    )
                }
            }
            _ => {
                let c = &u.best_combination;
                (
                    format!("{:.3}a+{:.3}b", c.coef_a, c.coef_b),
                    c.value_pa,
                    c.coef_a * truth[0] + c.coef_b * truth[1],
                    c.standard_error_pa,
                )
            }
        };
        println!(
            "{},{},{},{},{:.1},{:.1},{:.4},{},{:?},{q},{v:.1},{t:.1},{se:.1},{:.2}",
            truth[0],
            truth[1],
            start[0],
            start[1],
            r.a_pa,
            r.b_pa,
            r.cost_kg,
            r.evaluations,
            u.identifiable,
            (v - t) / se
        );
    }
}
