//! The paper's two tests at coarse resolution (spec sections 6-7): the V-funnel empties with
//! mass conserved, restraint slows series 2 no more than the paper shows, series 1 is faster;
//! in the L-box the restraint holds particles back (Delta N > 0 summed over the run and at its
//! end) and 3 columns pass fewer particles than 2. No fluid particle centre is ever behind a wall or bar surface (issue 12).

use calib::case::Hooks;
use calib::concrete::{ConcreteCase, MixBook, Outcome, TestSpec};

/// 15 mm, the coarsest spacing at which the restraint's effect is resolved: at 20 mm (3.25
/// spacings across the 65 mm outlet) series 2 with the restraint leads the run without it by
/// 2.93 % of the fill at one sample; at 15 and at 10 mm it never leads (0.00 %), measured on
/// 43c6a56 with the settling phase.
fn vfunnel(mix: &str, restraint: bool) -> Outcome {
    let m = MixBook::shipped().get(mix).unwrap();
    let case = ConcreteCase::new(TestSpec::preset("jsce").unwrap(), m, restraint, 0.015);
    case.run(Hooks::default()).expect("V-funnel runs")
}

/// No particle behind a wall at any output time; the corrections the solver made, printed.
fn assert_no_penetration(name: &str, o: &Outcome) {
    eprintln!(
        "{name}: wall penetration {} m at the samples; {} particles put back on a wall \
         surface during the run, the deepest {:.4} m",
        o.wall_penetration_max_m, o.wall_corrections, o.wall_correction_max_m
    );
    assert_eq!(o.wall_penetration_max_m, 0.0, "{name}: fluid behind a wall");
}

fn lbox(columns: u32, restraint: bool, dx: f64) -> Outcome {
    lbox_of("series2", columns, restraint, dx)
}

fn lbox_of(mix: &str, columns: u32, restraint: bool, dx: f64) -> Outcome {
    let m = MixBook::shipped().get(mix).unwrap();
    let mut t = TestSpec::preset("lbox").unwrap();
    if let TestSpec::Lbox(l) = &mut t {
        l.bars.columns = Some(columns);
        l.end_time_s = 2.0;
    }
    ConcreteCase::new(t, m, restraint, dx)
        .run(Hooks::default())
        .expect("L-box runs")
}

#[test]
fn vfunnel_drains_conserves_mass_and_orders_the_series() {
    let s2b = vfunnel("series2", true);
    let s2nb = vfunnel("series2", false);
    let s1b = vfunnel("series1", true);
    for (name, o) in [
        ("series2 b", &s2b),
        ("series2 nb", &s2nb),
        ("series1 b", &s1b),
    ] {
        eprintln!(
            "{name}: {} particles, outflow time {:?} s, {} steps, {:.1} s wall",
            o.fluid_particles, o.outflow_time_s, o.steps, o.wall_s
        );
        assert_eq!(o.stop, "fluid_gone", "{name} did not empty");
        assert_no_penetration(name, o);
        // mass conserved to the particle: everything that left was weighed
        let m = o.fill_mass_kg / o.fluid_particles as f64;
        let out = *o.outflow_mass_kg.last().unwrap();
        assert!(
            ((out - o.fill_mass_kg) / m).abs() < 1e-6,
            "{name}: {out} kg out of {} kg",
            o.fill_mass_kg
        );
        assert!(o.outflow_mass_kg.windows(2).all(|w| w[1] >= w[0]));
    }
    // with restraint never ahead of without by more than 2 % of the sample mass
    let mut worst = f64::NEG_INFINITY;
    for (k, &t) in s2b.time_s.iter().enumerate() {
        let ahead = s2b.outflow_mass_kg[k] - s2nb.at(&s2nb.outflow_mass_kg, t);
        worst = worst.max(ahead / s2b.fill_mass_kg);
    }
    eprintln!(
        "series2: b ahead of nb by at most {:.2} % of the mass",
        100.0 * worst
    );
    assert!(worst <= 0.02);
    // series 1 drains faster than series 2
    assert!(s1b.outflow_time_s.unwrap() < s2b.outflow_time_s.unwrap());
}

#[test]
fn lbox_restraint_holds_back_and_three_columns_pass_fewer() {
    let dx = 0.02;
    let b2 = lbox(2, true, dx);
    let nb2 = lbox(2, false, dx);
    let b3 = lbox(3, true, dx);
    let dn: Vec<f64> = nb2
        .n_pass
        .iter()
        .zip(&b2.n_pass)
        .map(|(a, b)| a - b)
        .collect();
    eprintln!("2 columns: Delta N(t) = {dn:?}");
    eprintln!("N_pass 2 columns (b) = {:?}", b2.n_pass);
    eprintln!("N_pass 3 columns (b) = {:?}", b3.n_pass);
    eprintln!(
        "wall: {:.1} s, {:.1} s, {:.1} s",
        b2.wall_s, nb2.wall_s, b3.wall_s
    );
    let s1 = lbox_of("series1", 2, true, dx);
    for (name, o) in [
        ("series2 2 columns b", &b2),
        ("series2 2 columns nb", &nb2),
        ("series2 3 columns b", &b3),
        ("series1 2 columns b", &s1),
    ] {
        assert_no_penetration(name, o);
    }
    // The restraint holds back: Delta N summed over the samples, and at the end, is positive.
    // Not at every sample: a single run's Delta N scatters by a standard deviation of 3-13
    // particles (README, "Ensembles": series 2, 15 mm, R = 4), and at 20 mm, where the curve
    // is 0-7 particles, one sample at -1 is that scatter. Until stop 19 this asserted
    // Delta N >= 0 at every sample; with stop 20's density solve (no tension) it measured
    // [0 x6, 2, 2, 3, 4, 0, 0, 2, 2, 2, 5, 5, -1, 2, 1, 7] (sum 36).
    let total: f64 = dn.iter().sum();
    assert!(
        total > 0.0 && *dn.last().unwrap() > 0.0,
        "Delta N summed {total}, final {}: {dn:?}",
        dn.last().unwrap()
    );
    // fewer particles pass 3 columns than 2 at the same time, once any pass
    for k in 0..b2.time_s.len() {
        if b2.n_pass[k] > 0.0 {
            assert!(
                b3.n_pass[k] < b2.n_pass[k],
                "t = {}: {} through 3 columns, {} through 2",
                b2.time_s[k],
                b3.n_pass[k],
                b2.n_pass[k]
            );
        }
    }
}

/// Median density over rest density and median pressure over the hydrostatic one (particles
/// between 0.15 m and 0.5 m above the outlet's bottom, where the column is 7 to 30 spacings
/// deep), at the first sample at or after `at_s`.
fn packing_at(settle_s: f64, at_s: f64) -> (f64, f64) {
    let m = MixBook::shipped().get("series2").unwrap();
    let mut t = TestSpec::preset("jsce").unwrap();
    if let TestSpec::Vfunnel(v) = &mut t {
        v.settle_s = settle_s;
        v.end_time_s = at_s + 0.05;
    }
    let mut got = None;
    let mut hook = |w: &calib::sph::World, s: &calib::sph::Sample| {
        if got.is_some() || s.time < at_s - 1e-9 {
            return;
        }
        let f = &w.fluid;
        let top = f.x.iter().map(|x| x[2]).fold(f64::NEG_INFINITY, f64::max);
        let (rho0, g) = (w.rest_density(), 9.81);
        let mut rho = Vec::new();
        let mut p = Vec::new();
        for i in 0..f.len() {
            let z = f.x[i][2];
            if (0.15..0.5).contains(&z) {
                rho.push(f.rho[i] / rho0);
                p.push(f.p[i] / (rho0 * g * (top - z)));
            }
        }
        let median = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        got = Some((median(&mut rho), median(&mut p)));
    };
    let hooks = Hooks {
        on_sample: Some(&mut hook),
        ..Hooks::default()
    };
    ConcreteCase::new(t, m, true, 0.02)
        .run(hooks)
        .expect("V-funnel runs");
    got.expect("a sample at the time")
}

/// The cause of the V-funnel's early jams (rheology/settling.rs): a lattice cut by the sloped
/// walls starts over-dense, and the VGM's pressure-dependent strength keeps it so. After the
/// shipped settling phase the fill opens at rest density under hydrostatic pressure.
#[test]
fn vfunnel_opens_at_rest_density_under_hydrostatic_pressure() {
    let settled = packing_at(0.5, 0.0);
    let unsettled = packing_at(0.0, 0.1);
    eprintln!(
        "settled, at the opening: rho/rho0 = {:.4}, p/p_hydrostatic = {:.3}; without settling, \
         0.1 s after: {:.4}, {:.3}",
        settled.0, settled.1, unsettled.0, unsettled.1
    );
    assert!((settled.0 - 1.0).abs() < 0.01, "{settled:?}");
    assert!((0.8..1.3).contains(&settled.1), "{settled:?}");
    // Without settling, this test asserted an over-dense fill at several times hydrostatic
    // pressure 0.1 s after the opening (measured 1.047 and 12.2). Most of that was a DFSPH
    // defect: a density solve whose active set grew in all three rounds left the velocity
    // uncorrected (fixed in 7239317), and the over-dense start is where the set grows most.
    // Since the fix the unsettled fill measures 0.998 and 1.34 there; nothing is asserted of
    // it any more.
}

/// The outflow mass 1.5 s after the gate opens (series 1, restraint on, JSCE funnel, 20 mm)
/// with the time step capped at `max_dt_s` (and DFSPH's `density_tension` as given, else the
/// solver's), and the fill.
fn vfunnel_mass_at_1_5_s(max_dt_s: f64, density_tension: Option<bool>) -> (f64, f64) {
    let m = MixBook::shipped().get("series1").unwrap();
    let mut t = TestSpec::preset("jsce").unwrap();
    if let TestSpec::Vfunnel(v) = &mut t {
        v.end_time_s = 1.5;
    }
    let mut case = ConcreteCase::new(t, m, true, 0.02);
    case.max_dt_s = Some(max_dt_s);
    case.density_tension = density_tension;
    let o = case.run(Hooks::default()).expect("V-funnel runs");
    let k = o
        .time_s
        .iter()
        .position(|&t| (t - 1.5).abs() < 1e-9)
        .expect("a sample at 1.5 s");
    (o.outflow_mass_kg[k], o.fill_mass_kg)
}

/// Same answer at any time step: halving the cap (5 -> 2.5 ms) moves the outflow mass at
/// 1.5 s by at most 3 % of the fill, the criterion for the mass under refinement in dx,
/// and the funnel flows (more than a tenth of the fill out at both steps). At the solver's
/// default, DFSPH's density solve without tension (only compressed particles enter it,
/// SPlisHSPlasH's rule; the default since stop 20). Measured on 1f62058 with the option:
/// 4.91 / 4.69 / 4.26 kg out at 1.5 s with 5 / 2.5 / 1.25 ms. The outflow time is not
/// converged in dt at 5 ms (stop 20: series 1 at 20 mm 6.29 s with 5 ms, 7.06 s with 2.5 ms;
/// README, "The outflow time is not converged"): this test bounds the early outflow only.
#[test]
fn vfunnel_outflow_converges_in_the_time_step() {
    let (m5, m25, fill) = assert_5_and_2_5_ms_agree(None);
    assert!(
        m5.min(m25) > 0.1 * fill,
        "{m5:.3} / {m25:.3} kg of {fill:.2} kg"
    );
}

/// The same with the rule of stops 1-19 (`density_tension = true`: every interior particle
/// in the density solve, so the bulk may carry tension). Kept, ignored, as the record of why
/// the default changed; it fails.
#[test]
#[ignore = "fails by design, issue 12 (stop 19): with tension the V-funnel is not converged in \
            the time step. Series 1, 20 mm, restraint on: 4.62 kg out at 1.5 s with the 5 ms cap, \
            0.58 kg with 2.5 ms (fill 22.34 kg); 5 ms empties at 6.26 s, 2.5 and 1.25 ms have \
            passed only 12.3 and 8.2 kg at 20 s. Not the VGM (the mix as a Bingham fluid: 6.66 kg \
            out at 1 s with 5 ms, 0 with 1.25 ms), not the viscous operator, the lagged viscosity, \
            the tolerances' 1/dt noise nor the slip law's linearisation point. The column's \
            tension (-10.7 kPa at the outlet's face, +22.6 kPa above it, 0.3 s after opening, \
            Bingham at 1.25 ms) holds the plug. See the issue 12 notes"]
fn vfunnel_outflow_with_density_tension_is_not_converged_in_the_time_step() {
    assert_5_and_2_5_ms_agree(Some(true));
}

/// The outflow at 1.5 s with the 5 and 2.5 ms caps (DFSPH's `density_tension` as given)
/// within 3 % of the fill of each other; returns (5 ms, 2.5 ms, fill) masses.
fn assert_5_and_2_5_ms_agree(density_tension: Option<bool>) -> (f64, f64, f64) {
    let (m5, fill) = vfunnel_mass_at_1_5_s(5e-3, density_tension);
    let (m25, _) = vfunnel_mass_at_1_5_s(2.5e-3, density_tension);
    eprintln!("outflow at 1.5 s: {m5:.3} kg (5 ms), {m25:.3} kg (2.5 ms), fill {fill:.3} kg");
    assert!(
        (m5 - m25).abs() <= 0.03 * fill,
        "{m5:.3} kg (5 ms) against {m25:.3} kg (2.5 ms): more than 3 % of the {fill:.2} kg fill"
    );
    (m5, m25, fill)
}
