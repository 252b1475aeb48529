//! A plane Bingham dam break coming to rest: the deposit's static profile against the
//! lubrication (shallow-layer) balance of a yield-stress layer on a no-slip floor.
//!
//! At rest, a thin layer whose basal shear stress has just fallen to the yield stress obeys
//! rho g h |dh/dx| = tau_0, so h^2 = 2 tau_0 (x_f - x)/(rho g) (Nye's perfectly plastic
//! profile, J.F. Nye, "The flow of glaciers and ice-sheets as a problem in plasticity",
//! Proc. R. Soc. A 207 (1951) 554-572; for the deposits of yield-stress fluids: P. Coussot,
//! S. Proust, C. Ancey, "Rheological interpretation of deposits of yield stress fluids",
//! J. Non-Newtonian Fluid Mech. 66 (1996) 55-70). A 2D Bingham dam break approaches this
//! arrested state asymptotically, its perturbations decaying as 1/t (G.P. Matson, A.J. Hogg,
//! "Two-dimensional dam break flows of Herschel-Bulkley fluids: the approach to the arrested
//! state", J. Non-Newtonian Fluid Mech. 142 (2007) 79-94, lubrication model; full 2D
//! computations against it: Y. Liu, N.J. Balmforth, S. Hormozi, D.R. Hewitt, "Two-dimensional
//! viscoplastic dambreaks", J. Non-Newtonian Fluid Mech. 238 (2016) 65-79).
//! The back wall at x = 0 is a symmetry line of that profile; the front x_f follows from the
//! released area A = int_0^x_f h dx = (2/3) sqrt(k) x_f^(3/2), k = 2 tau_0/(rho g).
//!
//! Issue 12 ("same answer at any resolution") measured that such deposits stop short; this test
//! holds the numbers it asks for: extent within 5 %, wall height within 10 %, and no static
//! region holding more than 1.2 tau_0 at its base.

use super::*;

/// Density rho, kg/m^3; yield stress tau_0, Pa; plastic viscosity eta_b, Pa s. With these and
/// the column below: k = 2 tau_0/(rho g) = 6.1 mm, x_f = 0.267 m, h_0 = 0.040 m = 8 dx at the
/// wall, h_0/x_f = 0.15 (shallow). eta_b = 5 Pa s arrests the flow within about 1.5 s (the
/// approach to arrest is faster the smaller eta_b/tau_0); the slump is then moderately
/// inertial (Re = rho U h/eta_b of a few), so the deposit may lie beyond the steepest static
/// profile but never inside it: within the lubrication balance (basal shear alone) x_f is a
/// lower bound of the extent of any static deposit, and rho g h |dh/dx| <= tau_0 holds in any
/// static deposit whatever its history. Beyond it, a layer that comes to rest while yielded in
/// extension (as the SPH deposit does) also carries a longitudinal deviatoric stress of order
/// tau_0, a correction of relative order k/h ~ h_0/x_f to that balance (an estimate of calib,
/// not a published bound): with a depth- and x-uniform tau_xx = c tau_0 and the pressure
/// p = rho g (h - z) - tau_xx (a stress-free surface), the depth-integrated balance
/// d/dx (-rho g h^2/2 + 2 c tau_0 h) = tau_0 gives h^2 - 2 c k h = k (x_f' - x), and the same
/// released area then stops at x_f' = x_f (1 - 15.3 %), (1 - 9.7 %), (1 - 6.1 %) for c = 1 at
/// tau_0 = 30, 15, 7.5 Pa (c = 1/2: -7.7, -4.8, -3.0 %).
const RHO: Real = 1000.0;
const TAU0: Real = 30.0;
const ETA_B: Real = 5.0;
const G: Real = 9.81;
/// Spacing dx, m (the test's; the variant takes others from BINGHAM_DX); column width and
/// height, m (a low column, released area 0.0072 m^2); periodic depth (y), m.
const DX: Real = 0.005;
/// Width of the bins of the height profile, m: two spacings (a one-spacing bin aliases with
/// the particles' columns, which pack against the back wall).
const BIN: Real = 2.0 * DX;
const COL_W: Real = 0.12;
const COL_H: Real = 0.06;
const DEPTH: Real = 8.0 * DX;

/// The scene: a column against the back wall x = 0 on the floor z = 0 (no-slip planes),
/// periodic in y, bi-viscous Bingham (unyielded viscosity 1e4 Pa s, 200 eta_b: material below
/// the yield stress creeps at tau_0/1e4 = 3e-3 1/s, 0.3 % strain a second). It stops when the
/// kinetic energy is that of the whole mass at 2 mm/s (the approach to the arrested state is
/// algebraic, ~1/t [Matson & Hogg 2007], so "static" needs a threshold), or at 6 s.
pub fn scene(solver_extra: &str, max_viscosity: Real, eta_b: Real) -> String {
    scene_at(DX, solver_extra, max_viscosity, eta_b)
}

/// [`scene`] at spacing `dx` (the bins, the depth and the stop threshold stay as they are).
pub fn scene_at(dx: Real, solver_extra: &str, max_viscosity: Real, eta_b: Real) -> String {
    let mass = RHO * COL_W * COL_H * DEPTH;
    let ke = 0.5 * mass * 4e-6;
    format!(
        r#"
name = "bingham_dam_break"
dx_m = {dx}
end_time_s = 6.0
output_interval_s = 0.25
gravity_m_s2 = [0.0, 0.0, -{G}]
[fluid]
density_kg_m3 = {RHO}
[rheology]
model = "bingham"
yield_stress_pa = {TAU0}
plastic_viscosity_pa_s = {eta_b}
regularisation = {{ kind = "biviscous", max_viscosity_pa_s = {max_viscosity} }}
[solver]
{solver_extra}
[stop]
kinetic_energy_below_j = {ke:e}
min_time_s = 2.0
[domain]
min_m = [-0.03, 0.0, -0.03]
max_m = [0.45, {DEPTH}, 0.2]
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
max_m = [{COL_W}, {DEPTH}, {COL_H}]
[[probe]]
name = "front_x_m"
kind = "front"
origin_m = [0.0, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
"#
    )
}

/// The measured deposit.
#[derive(Debug)]
pub struct Deposit {
    /// Front x (m): the n-th farthest particle centre, n the particles of one column of the
    /// periodic depth (8 at 5 mm: a column, so a stray particle does not count), plus half a
    /// spacing.
    pub extent: Real,
    /// Height (m) of the first bin (0 <= x < 2 dx), against the wall.
    pub wall_height: Real,
    /// Mean height (m) of the bins over the station (see `STATION`).
    pub station_height: Real,
    /// Largest basal stress over tau_0 on the stations (see `basal_ratios`).
    pub max_ratio: Real,
    /// Basal stress over tau_0 of the straight-line fit of h^2 over the whole station range.
    pub mean_ratio: Real,
    /// The basal stress the material itself carries, over tau_0: per bin of the windows' range
    /// (2 h_0 to 0.8 x_f), the median of mu |gamma_dot| (the stress magnitude, an upper bound
    /// of its shear part) over the particles of the first layer (centres below one spacing);
    /// the largest bin. A diagnostic, not a test of the deposit: a bi-viscous law gives at most
    /// tau_0 + eta_b |gamma_dot| whatever the flow, so it tells where the profile reading's
    /// excess sits (not at the base), not whether the deposit is right.
    pub material_basal_max: Real,
    pub time: Real,
    pub stop: StopReason,
    pub steps: u64,
    /// Largest depth (m) of a fluid centre behind a wall surface, and how many are.
    pub penetration: (Real, usize),
    /// Height profile: (bin centre x, h) per bin of width `BIN`.
    pub profile: Vec<(Real, Real)>,
    /// The arrested extent x_inf (m) and the coefficient A (m s) of x(t) = x_inf - A/t fitted
    /// to the run's extents ([`arrest_extrapolation`]); None for a run too short to fit.
    pub arrest: Option<(Real, Real)>,
}

/// End of the run from which the deposit test extrapolates the arrested extent, s.
const ARREST_END_S: Real = 6.0;

/// The height station, m: one to one and a half deposit heights (h_0 = 0.040 m) from the back
/// wall. Against the wall itself the no-slip wall carries part of the weight by its own shear
/// (a plastic region about one height wide, outside the lubrication balance), so the height is
/// compared where the wall's support has died out.
const STATION: (Real, Real) = (0.04, 0.06);

/// Analytical front x_f (m), height at the wall h_0 (m) and mean height over the station (m)
/// of the plastic profile.
pub fn plastic_profile() -> (Real, Real, Real) {
    plastic_profile_at(TAU0)
}

/// [`plastic_profile`] for the yield stress `tau0` (Pa).
pub fn plastic_profile_at(tau0: Real) -> (Real, Real, Real) {
    let k = 2.0 * tau0 / (RHO * G);
    let area = COL_W * COL_H;
    let xf = (1.5 * area / k.sqrt()).powf(2.0 / 3.0);
    // mean of h over the station: int h dx = (2/3) sqrt(k) [(x_f - a)^1.5 - (x_f - b)^1.5]
    let (a, b) = STATION;
    let mean = 2.0 / 3.0 * k.sqrt() * ((xf - a).powf(1.5) - (xf - b).powf(1.5)) / (b - a);
    (xf, (k * xf).sqrt(), mean)
}

/// Basal stress over tau_0 on windows of the deposit: in the lubrication balance the basal
/// shear stress is rho g h |dh/dx| = (rho g / 2) |d(h^2)/dx|, so a least-squares line through
/// h^2 over a window of 5 bins (5 cm) gives it without differentiating noise twice. The windows lie
/// between 2 h_0 from the back wall (its own shear holds the corner) and 0.8 x_f (near the
/// front the layer is too thin for a bin-average and for lubrication). Returns the ratio per
/// window (centre x, ratio) and the ratio of one fit over the whole range.
pub fn basal_ratios(
    profile: &[(Real, Real)],
    (xf, h0): (Real, Real),
    tau0: Real,
) -> (Vec<(Real, Real)>, Real) {
    // the slope of h^2 against x
    let fit = |pts: &[(Real, Real)]| {
        let sq: Vec<(Real, Real)> = pts.iter().map(|&(x, h)| (x, h * h)).collect();
        line_fit(&sq).1
    };
    let ratio = |slope: Real| 0.5 * RHO * G * slope.abs() / tau0;
    let stations: Vec<(Real, Real)> = profile
        .iter()
        .copied()
        .filter(|&(x, _)| x >= 2.0 * h0 && x <= 0.8 * xf)
        .collect();
    let windows = stations
        .windows(5)
        .map(|w| (w[2].0, ratio(fit(w))))
        .collect();
    (windows, ratio(fit(&stations)))
}

/// The extent of the deposit in `w` (m): the particle as far in as one column of the
/// periodic depth holds (so one stray particle does not count), plus half a spacing.
fn extent_of(w: &World, dx: Real) -> Real {
    let mut xs: Vec<Real> = w.fluid.x.iter().map(|x| x[0]).collect();
    xs.sort_by(|a, b| b.total_cmp(a));
    let column = (DEPTH / dx).round() as usize;
    xs[(column - 1).min(xs.len() - 1)] + 0.5 * dx
}

/// The arrested extent extrapolated from the extents `(t, x)` sampled during the run: a
/// Bingham dam break approaches its arrested state as x(t) = x_inf - A/t [Matson & Hogg 2007:
/// perturbations decay as 1/t^n, n = 1 for Bingham], so x is a straight line in 1/t; the
/// line is fitted by least squares over the samples from half the run's end time on (at least
/// 1 s). Returns (x_inf, A) or None with fewer than 3 such samples.
pub fn arrest_extrapolation(samples: &[(Real, Real)]) -> Option<(Real, Real)> {
    let t_end = samples.last()?.0;
    let pts: Vec<(Real, Real)> = samples
        .iter()
        .filter(|p| p.0 >= (0.5 * t_end).max(1.0))
        .map(|&(t, x)| (1.0 / t, x))
        .collect();
    if pts.len() < 3 {
        return None;
    }
    let (x_inf, slope) = line_fit(&pts);
    Some((x_inf, -slope))
}

/// [`Deposit::material_basal_max`] of the deposit in `w`.
fn material_basal_max(w: &World, dx: Real, (xf, h0): (Real, Real), tau0: Real) -> Real {
    let f = &w.fluid;
    let mut bins: Vec<Vec<Real>> = Vec::new();
    let (lo, hi) = (2.0 * h0, 0.8 * xf);
    let nb = ((hi - lo) / BIN).floor().max(0.0) as usize;
    bins.resize(nb, Vec::new());
    for i in 0..f.len() {
        let x = f.x[i];
        let k = ((x[0] - lo) / BIN).floor();
        if x[2] < dx && k >= 0.0 && (k as usize) < nb {
            bins[k as usize].push(f.mu[i] * f.shear_rate[i]);
        }
    }
    bins.iter_mut()
        .filter(|b| !b.is_empty())
        .map(|b| {
            b.sort_by(|p, q| p.total_cmp(q));
            b[b.len() / 2] / tau0
        })
        .fold(0.0, Real::max)
}

/// Runs the scene (yield stress `tau0`, Pa) to rest and measures the deposit.
pub fn run_deposit(text: &str, tau0: Real) -> Deposit {
    let spec = scene_of(text);
    let dx = spec.dx_m;
    let mut w = world_of(&spec);
    let mut extents = Vec::new();
    let stop = w
        .run(
            spec.end_time_s,
            spec.output_interval_s,
            &mut |w, s| {
                let e = extent_of(w, dx);
                extents.push((s.time, e));
                eprintln!(
                    "t = {:.2} s: extent {:.4} m (front particle {:.4} m), KE {:.3e} J, vmax {:.4} m/s",
                    s.time, e, s.probes[0], s.kinetic_energy, s.max_speed
                )
            },
            &mut |_, _| {},
        )
        .expect("dam break runs");
    let xmax = spec
        .domain
        .as_ref()
        .and_then(|d| d.max_m)
        .map_or(0.45, |m| m[0]);
    let nbins = (xmax / BIN) as usize;
    let mut count = vec![0usize; nbins];
    for x in &w.fluid.x {
        let k = (x[0] / BIN).floor();
        if k >= 0.0 && (k as usize) < nbins {
            count[k as usize] += 1;
        }
    }
    // h = (particles in the bin) x (rest volume dx^3) / (bin area x depth)
    let profile: Vec<(Real, Real)> = count
        .iter()
        .enumerate()
        .map(|(k, &c)| {
            (
                (k as Real + 0.5) * BIN,
                c as Real * dx.powi(3) / (BIN * DEPTH),
            )
        })
        .collect();
    let extent = extent_of(&w, dx);
    let wall_height = profile[0].1;
    let at_station: Vec<Real> = profile
        .iter()
        .filter(|p| p.0 >= STATION.0 && p.0 < STATION.1)
        .map(|p| p.1)
        .collect();
    let station_height = at_station.iter().sum::<Real>() / at_station.len() as Real;
    let (xf, h0, _) = plastic_profile_at(tau0);
    let (windows, mean_ratio) = basal_ratios(&profile, (xf, h0), tau0);
    let max_ratio = windows.iter().map(|w| w.1).fold(0.0, Real::max);
    let material_basal_max = material_basal_max(&w, dx, (xf, h0), tau0);
    eprintln!("basal stress / tau_0 by window: {windows:.2?}");
    Deposit {
        extent,
        wall_height,
        station_height,
        max_ratio,
        mean_ratio,
        material_basal_max,
        time: w.time(),
        stop,
        steps: w.steps(),
        penetration: wall_penetration(&spec, &w),
        profile,
        arrest: arrest_extrapolation(&extents),
    }
}

/// No fluid particle centre behind the floor or the back wall when the slump comes to rest
/// (issue 12), checked by the scene's exact geometry.
#[test]
fn bingham_slump_leaves_no_fluid_behind_a_wall() {
    let d = run_deposit(&scene("", 1.0e4, ETA_B), TAU0);
    assert_eq!(d.penetration, (0.0, 0), "fluid behind a wall");
}

#[test]
#[ignore = "fails, issue 12: the deposit extrapolated to arrest (x = x_inf - A/t over 3-6 s) lies at -10.7 % of the lubrication x_f with stop 20's density solve without tension (-13.4 % with tension; stopped at 2 s by kinetic energy it was -16.7 %); station height +13.2 % (unchanged), basal stress max 2.00 tau_0 (the material's own 1.015). Not resolution (at 30 Pa the spacing ladder 5 / 3.33 / 2.5 mm gave -20.7 / -17.6 / -17.9 % at the 2 s stop), not the back wall (a symmetric slump without it: -15.9 % at its stop), not the pressure solve's tension, surface threshold, tolerances, regularisation or warm start, the trace of D, or the hourglass weight (all within 3 points); the wall's viscous traction factor moves it (viscosity_boundary_factor 0.5 / 1 / 2: -9.6 / -16.7 / -23.1 % at the stop). Near arrest the whole layer is yielded in extension at tau_0 (the lubrication balance neglects that longitudinal stress, O(h_0/x_f)): extrapolated, 15 Pa (h_0/x_f 0.095) gives -9.6 % at 5 mm and -7.9 % at 3.33 mm, 7.5 Pa (0.060, 5 dx thick) -13.3 % at 5 mm and -9.0 % at 3.33 mm (not converged); a layer at tau_xx = tau_0 would stop at -15.3 / -9.7 / -6.1 % (see the reference's doc); see the issue 12 notes"]
fn bingham_dam_break_deposit_matches_plastic_profile() {
    let t0 = std::time::Instant::now();
    // Run to the scene's end (6 s), so the arrested extent can be extrapolated: the
    // kinetic-energy stop comes at its 2 s minimum, while the front still moves 3 mm/s.
    let text = scene("", 1.0e4, ETA_B)
        .replace("min_time_s = 2.0", &format!("min_time_s = {ARREST_END_S}"));
    let d = run_deposit(&text, TAU0);
    let (xf, h0, hs) = plastic_profile();
    let (x_inf, a) = d.arrest.expect("a run of 6 s fits the approach to arrest");
    let e_err = x_inf / xf - 1.0;
    let h_err = d.station_height / hs - 1.0;
    eprintln!(
        "bingham dam break: stopped {:?} at t = {:.2} s after {} steps ({:.1} s wall)\n  \
         extent {:.4} m, extrapolated to arrest {:.4} m (A = {:.4} m s) vs x_f {:.4} m ({:+.1} %); \
         height at {:?} m {:.4} m vs {:.4} m \
         ({:+.1} %), against the wall {:.4} m vs {:.4} m ({:+.1} %)\n  \
         basal stress / tau_0: max {:.2}, whole-range fit {:.2} (the material's own: max {:.3})\n  \
         penetration: deepest {:.2e} m ({:.2} dx), {} particles behind a wall\n  profile {:.4?}",
        d.stop,
        d.time,
        d.steps,
        t0.elapsed().as_secs_f64(),
        d.extent,
        x_inf,
        a,
        xf,
        100.0 * e_err,
        STATION,
        d.station_height,
        hs,
        100.0 * h_err,
        d.wall_height,
        h0,
        100.0 * (d.wall_height / h0 - 1.0),
        d.max_ratio,
        d.mean_ratio,
        d.material_basal_max,
        d.penetration.0,
        d.penetration.0 / DX,
        d.penetration.1,
        d.profile
    );
    assert!(
        e_err.abs() < 0.05,
        "arrested extent off by {:+.1} %",
        100.0 * e_err
    );
    assert!(
        h_err.abs() < 0.10,
        "height at the station off by {:+.1} %",
        100.0 * h_err
    );
    assert!(
        d.max_ratio < 1.2,
        "a static region holds {:.2} tau_0 at its base",
        d.max_ratio
    );
}

/// Diagnostics (issue 12): the same dam break with `[solver]` lines from the environment
/// variable BINGHAM_SOLVER (e.g. `integrator = "wcsph"`; `\\n` separates lines), the
/// unyielded viscosity from BINGHAM_MAX_VISCOSITY (Pa s, default 1e4), eta_b from BINGHAM_ETA
/// (Pa s), the spacing from BINGHAM_DX (m, default 5 mm), the yield stress from BINGHAM_TAU0
/// (Pa, default 30; the same column, so a lower one gives a shallower deposit: h_0/x_f =
/// sqrt(k/x_f), 0.15 at 30 Pa, 0.094 at 15 Pa, 0.059 at 7.5 Pa; the domain reaches 1.4 x_f),
/// ending at BINGHAM_END_S (s, default 6) at the latest; prints the figures, asserts only that
/// it ran.
#[test]
#[ignore = "diagnostic: run by hand with --ignored --nocapture"]
fn bingham_dam_break_variant() {
    let var = |k: &str| std::env::var(k).ok();
    let num = |k: &str, d: Real| var(k).and_then(|s| s.parse().ok()).unwrap_or(d);
    let extra = var("BINGHAM_SOLVER").unwrap_or_default();
    let (mu_max, eta_b) = (
        num("BINGHAM_MAX_VISCOSITY", 1.0e4),
        num("BINGHAM_ETA", ETA_B),
    );
    let t0 = std::time::Instant::now();
    let dx = num("BINGHAM_DX", DX);
    let tau0 = num("BINGHAM_TAU0", TAU0);
    let (xf, h0, hs) = plastic_profile_at(tau0);
    let mut text = scene_at(dx, &extra.replace("\\n", "\n"), mu_max, eta_b)
        .replace(
            &format!("yield_stress_pa = {TAU0}"),
            &format!("yield_stress_pa = {tau0}"),
        )
        .replace(
            "max_m = [0.45,",
            &format!("max_m = [{},", (1.4 * xf).max(0.45)),
        );
    if let Some(end) = var("BINGHAM_END_S") {
        text = text.replace("end_time_s = 6.0", &format!("end_time_s = {end}"));
    }
    let d = run_deposit(&text, tau0);
    eprintln!(
        "VARIANT [{extra}] tau0 {tau0} (h0/xf {:.3}) eta_b {eta_b} mu_max {mu_max:e}: {:?} t = {:.2} s, {} steps, \
         {:.1} s wall; extent {:+.1} % (extrapolated to arrest {}), station height {:+.1} %, wall height {:+.1} %, \
         basal max {:.2}, fit {:.2}; penetration {:.2} dx ({})",
        h0 / xf,
        d.stop,
        d.time,
        d.steps,
        t0.elapsed().as_secs_f64(),
        100.0 * (d.extent / xf - 1.0),
        d.arrest.map_or("n/a".to_string(), |(x, _)| format!("{:+.1} %", 100.0 * (x / xf - 1.0))),
        100.0 * (d.station_height / hs - 1.0),
        100.0 * (d.wall_height / h0 - 1.0),
        d.max_ratio,
        d.mean_ratio,
        d.penetration.0 / dx,
        d.penetration.1
    );
}

/// The arrest extrapolation recovers x_inf and A of an exact x_inf - A/t series, and uses only
/// the second half of the run.
#[test]
fn arrest_extrapolation_recovers_a_one_over_t_approach() {
    let mut samples: Vec<(Real, Real)> = (0..=8).map(|k| (k as Real, 0.0)).collect();
    for s in samples.iter_mut().filter(|s| s.0 >= 4.0) {
        s.1 = 0.2303 - 0.0208 / s.0;
    }
    let (x, a) = arrest_extrapolation(&samples).expect("five samples");
    assert!(
        (x - 0.2303).abs() < 1e-12 && (a - 0.0208).abs() < 1e-12,
        "{x} {a}"
    );
    assert!(arrest_extrapolation(&samples[..3]).is_none());
}
