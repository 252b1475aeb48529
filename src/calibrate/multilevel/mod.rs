//! The default fit: a and b searched in the coordinates the data can identify, coarse
//! simulations to find the optimum and as few simulations at the data's spacing as the answer
//! needs (issue 14).
//!
//! # Coordinates
//! Eq. 12 [Li2019] gives the restraint stress sigma_r(gamma) = b gamma - a gamma^2 for
//! gamma < gamma_f and its value at gamma_f beyond. A V-funnel curve determines essentially one
//! number of it, the stress at the strain limit (the earlier 2D fits' finding, see
//! [`super::uncertainty`]):
//!   d_sigma = gamma_f b - gamma_f^2 a,
//! and a shape, here the vertex of the parabola relative to gamma_f,
//!   v = b / (2 a gamma_f)   (v = 1: the stress rises to its cap with zero slope there;
//!                            v -> infinity: linear in gamma; v > 1/2 keeps a, b >= 0).
//! Back: c = 1 / (2 v - 1), a = c d_sigma / gamma_f^2, b = (1 + c) d_sigma / gamma_f. For a
//! fixed v the box bounds of a and b map to an interval of d_sigma ([`d_sigma_range`]).
//!
//! # Levels
//! 1. Coarse ([`MultilevelSpec::coarse_dx_m`], default 20 mm, a few seconds a run): the curve is
//!    simulated on a grid of d_sigma over its whole range (in parallel); the curves, interpolated
//!    in d_sigma per data time (monotone cubic, [FC80]), are a surrogate whose misfit Brent's
//!    method minimises [Brent73]; each minimum is confirmed by a simulation, which joins the grid,
//!    until two agree.
//! 2. Shape: at the coarse optimum, the curve at a profile of vertices; the report says whether
//!    some vertex lowers the sum of squares by more than the 95 % chi-square quantile of one
//!    degree of freedom times the residual variance. The vertex is held unless
//!    [`MultilevelSpec::fit_vertex`] asks to adopt it (that threshold assumes white residuals,
//!    which the simulations' jitter is not).
//! 3. Fine (the fit's spacing): space mapping [Bandler04]: the fine curve at the coarse optimum is
//!    matched by the coarse surrogate at a shifted d_sigma; the shifted (and output-corrected)
//!    surrogate gives the next point; then a root search on the fine curves alone: the
//!    residual projected on the direction of the first two fine curves' change is a scalar
//!    function of d_sigma, zero at the optimum; without a bracket, secant steps on it times
//!    [`OVERSHOOT`] (the curves' response steepens with d_sigma, so plain secant steps from
//!    above fall short: on series 2 at 10 mm they went 515 -> 407 -> 386 -> 370 Pa towards the
//!    generating 327 Pa; a parabola through three of them and an input map of the coarse model
//!    stopped near 370 and 400 Pa), then linear interpolation in the closest bracket; until the
//!    step is below the tolerance. (A coarse model mapped onto all fine points, input space mapping with a linear
//!    map, was tried: on series 2 at 20 -> 10 mm its minimum stayed at 400 Pa where the fine
//!    curves' own secant went on to the generating 327 Pa, because the 20 mm curves respond to
//!    d_sigma with another time profile than the 10 mm ones.) The reported point is the fine
//!    simulation with the lowest misfit (at one level, the grid's simulations are at the fit's
//!    spacing too and count: the main job of stop 18 reported 322.6 Pa at 0.124 kg RMS from
//!    the refine stage while its grid held 325.9 Pa at 0.078 kg). A coarse level at 15 mm
//!    instead of 20 mm does not help series 2: its best lies on the bound 0 Pa too (0.58 kg
//!    RMS, 7 simulations, `--coarse-dx 0.015` on 1dd2caa), so the coarse funnel's outflow at
//!    any d_sigma is slower than the 10 mm data (issue 12's series-2 spacing ladder).
//!
//! # Uncertainty
//! - Statistical: s / |J|, s^2 = SSR / (n - 1) at the reported point, J = d(curve)/d(d_sigma)
//!   of the line through it and its nearest fine neighbour (or the mapped coarse surrogate's
//!   slope when they lie closer than [`MIN_SECANT_FRACTION`] of d_sigma), combined with the
//!   simulations' jitter in d_sigma (the three nearest fine points' scatter about their line;
//!   counted once for the data, a curve of the same chaotic flow, and half for the two-point
//!   line), which the white part misses: a jittered curve is shifted in time as a whole.
//! - Resolution: the fine answer minus the coarse answer, the change of the fitted value between
//!   two spacings (a discretisation error bar, not a statistical one).
//!
//! # References
//! - [Li2019] Li et al., Constr. Build. Mater. 198 (2019) 379-389, Eqs. 12-13.
//! - [Brent73] R. P. Brent, Algorithms for Minimization without Derivatives (1973), ch. 5
//!   (argmin's `BrentOpt`).
//! - [FC80] F. N. Fritsch, R. E. Carlson, Monotone piecewise cubic interpolation, SIAM J. Numer.
//!   Anal. 17 (1980) 238-246.
//! - [Bandler04] J. W. Bandler et al., Space mapping: the state of the art, IEEE Trans.
//!   Microwave Theory Tech. 52 (2004) 337-361 (input and output space mapping).

mod coarse;
mod coords;
mod error_bar;
mod fine;
mod surrogate;

pub use coords::{coords_of, d_sigma_range, to_pa};
pub use fine::OVERSHOOT;
pub use surrogate::pchip;

use super::objective::Objective;
use super::FitError;
use crate::check;
use crate::sph::Real;
use coarse::{coarse_level, report_best, CoarseAnswer, Lvl};
use error_bar::error_bar;
use fine::fine_search;
use serde::{Deserialize, Serialize};

/// 95 % quantile of chi-square with one degree of freedom.
const CHI2_1_95: Real = 3.841;
/// The fine secant is used for the standard error when its two points are at least this
/// fraction of d_sigma apart (closer, their difference is mostly the simulation's jitter).
pub const MIN_SECANT_FRACTION: Real = 0.1;
/// A fine secant step's partner lies at most this fraction of d_sigma away (the curves'
/// response to d_sigma is convex: on series 2 at 10 mm the secant over 407-515 Pa stepped
/// to 386 Pa where the generating value is 327 Pa).
pub const MAX_SECANT_FRACTION: Real = 0.4;

/// How a multilevel fit runs.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct MultilevelSpec {
    /// Spacing of the coarse level, m. At or above the fit's own spacing the fit is one level.
    pub coarse_dx_m: Real,
    /// Coarse grid of d_sigma: number of points over its range (>= 3).
    pub grid_points: usize,
    /// Start (and held) vertex v = b / (2 a gamma_f). Default 1: the restraint stress reaches
    /// its cap with zero slope, so Eq. 12 is smooth at gamma_f; the paper's own fitted values
    /// lie there (series 1: 0.999, series 2: 0.992, Table 2 of [Li2019]). An assumption of
    /// calib, `--vertex` to change.
    pub vertex: Real,
    /// Vertices of the shape profile (those whose (d_sigma, v) fall outside the bounds are
    /// skipped); empty: the shape is not examined.
    pub vertex_profile: Vec<Real>,
    /// Fit the vertex when the profile finds a significantly better one (off by default: the
    /// threshold assumes white residuals, and the simulations' jitter, correlated in time,
    /// passes it: on a 20 mm test curve the profile "chose" vertex 3 and moved d_sigma from
    /// the generating 200 Pa to 86 Pa). The profile and its verdict are reported either way.
    pub fit_vertex: bool,
    /// Most simulations at the fine level.
    pub max_fine_simulations: usize,
    /// Fine steps stop below this many Pa, or a quarter of the standard error if larger.
    pub tolerance_pa: Real,
}

impl Default for MultilevelSpec {
    fn default() -> MultilevelSpec {
        MultilevelSpec {
            coarse_dx_m: 0.02,
            grid_points: 7,
            vertex: 1.0,
            vertex_profile: vec![0.6, 0.75, 1.5, 3.0],
            fit_vertex: false,
            max_fine_simulations: 5,
            tolerance_pa: 2.0,
        }
    }
}

/// One simulated point of a level: d_sigma, the masses at the data's times (None: diverged)
/// and the misfit.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct LevelPoint {
    pub d_sigma_pa: Real,
    pub vertex: Real,
    pub cost_kg: Real,
    #[serde(skip)]
    pub masses: Option<Vec<Real>>,
}

/// A level of the fit.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Level {
    pub name: String,
    pub dx_m: Real,
    /// Simulations run at this level in this invocation (cache misses).
    pub simulations_run: u64,
    /// Points evaluated (cache hits included), in order.
    pub points: Vec<LevelPoint>,
    /// The level's answer, Pa.
    pub d_sigma_pa: Real,
    pub cost_kg: Real,
}

/// The shape's verdict.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Shape {
    /// The vertex used for the answer.
    pub vertex: Real,
    /// True when the data chose it (the profile found a significantly better one).
    pub fitted: bool,
    /// (vertex, misfit kg) at the coarse optimum's d_sigma.
    pub profile: Vec<(Real, Real)>,
    /// Largest RMS change of the curve over the profile, kg.
    pub curve_change_kg: Real,
    /// The sum-of-squares threshold for "the data tell", kg^2.
    pub threshold_kg2: Real,
    pub verdict: String,
}

/// The result of a multilevel fit (fit.json's `multilevel`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct MultilevelReport {
    pub strain_limit: Real,
    pub d_sigma_pa: Real,
    /// Statistical standard error of d_sigma, Pa.
    pub d_sigma_se_pa: Real,
    /// How the slope behind the standard error was obtained.
    pub slope_from: String,
    /// The fine simulations' jitter in d_sigma, Pa (None: fewer than three fine points or one
    /// level).
    pub jitter_pa: Option<Real>,
    /// Fine answer minus coarse answer, Pa (0 for a one-level fit).
    pub d_sigma_resolution_pa: Real,
    /// Coarse d_sigma shift that reproduces the first fine curve (space mapping), Pa.
    pub mapping_shift_pa: Real,
    pub shape: Shape,
    pub levels: Vec<Level>,
    pub residual_sd_kg: Real,
    pub verdict: String,
}

/// What a multilevel fit reports as it goes.
pub struct Step<'s> {
    pub level: &'s str,
    pub simulations: u64,
    pub best_d_sigma_pa: Real,
    pub best_cost_kg: Real,
    pub best_pa: [Real; 2],
}

/// The report's verdict line: d_sigma with its statistical and resolution error bars.
fn verdict(
    d_sigma: Real,
    se: Real,
    resolution: Real,
    gamma_f: Real,
    dx_m: (Real, Real),
    one_level: bool,
    shape: &str,
) -> String {
    let (coarse_dx, fine_dx) = dx_m;
    if one_level {
        format!(
            "d_sigma = gamma_f b - gamma_f^2 a = {:.1} +- {:.1} Pa (gamma_f = {gamma_f}, one \
             level at {:.1} mm; no resolution error bar); {}",
            d_sigma,
            se,
            1e3 * coarse_dx,
            shape
        )
    } else {
        format!(
            "d_sigma = gamma_f b - gamma_f^2 a = {:.1} +- {:.1} Pa (statistical) {:+.1} Pa \
             (resolution: the {:.1} mm answer minus the {:.1} mm one) (gamma_f = {gamma_f}); {}",
            d_sigma,
            se,
            resolution,
            1e3 * fine_dx,
            1e3 * coarse_dx,
            shape
        )
    }
}

/// The bound of the d_sigma range (Pa) that the coarse answer lies on, if it does (within the
/// search's tolerance).
fn on_bound(
    c: &CoarseAnswer,
    coarse: &Objective<'_>,
    spec: &MultilevelSpec,
    gamma_f: Real,
) -> Option<Real> {
    let range = d_sigma_range(&coarse.bounds, c.v, gamma_f)?;
    bound_at(c.d_c, range, spec.tolerance_pa)
}

/// The end of `range` (Pa) within max(`tol`, 1e-3 of its width) of `d`, if any.
fn bound_at(d: Real, (lo, hi): (Real, Real), tol: Real) -> Option<Real> {
    let tol = tol.max(1e-3 * (hi - lo));
    if d <= lo + tol {
        Some(lo)
    } else if d >= hi - tol {
        Some(hi)
    } else {
        None
    }
}

/// Runs the multilevel fit: `coarse` and `fine` are the objectives at the two spacings (the
/// same object for a one-level fit), `one_level` says which. Returns the report and the
/// fitted (a, b).
pub fn run(
    coarse: &Objective<'_>,
    fine: &Objective<'_>,
    one_level: bool,
    spec: &MultilevelSpec,
    progress: &mut dyn FnMut(&Step<'_>),
) -> Result<(MultilevelReport, [Real; 2]), FitError> {
    let gamma_f = fine.base.mix.mix.restraint.strain_limit;
    check::greater_than("vertex", spec.vertex, 0.5)
        .map_err(|e| FitError::BadJob(e.option().unit("b / (2 a gamma_f)").to_string()))?;
    let n_data = fine.data.mass.value.len();
    let data = &fine.data.mass.value;
    let coarse_name = format!(
        "{} {:.1} mm",
        if one_level { "single" } else { "coarse" },
        1e3 * coarse.base.dx_m
    );
    let cl = Lvl {
        obj: coarse,
        gamma_f,
    };
    let c = coarse_level(&cl, spec, &coarse_name, progress)?;
    if !one_level {
        if let Some(bound) = on_bound(&c, coarse, spec, gamma_f) {
            // The coarse curves cannot reach the data (e.g. a coarse funnel that jams): there is
            // no coarse optimum for the fine level to map, so the fit runs at the fine spacing
            // alone, and no resolution error bar can be given.
            let note = format!(
                "{coarse_name} (best on the bound {bound:.1} Pa: the fit goes on at one level)"
            );
            let runs = c.level.simulations_run;
            report_best(&c.level.points, &note, runs, gamma_f, progress);
            let (mut report, pa) = run(fine, fine, true, spec, progress)?;
            report.verdict = format!(
                "{}; the {coarse_name} level's best d_sigma lay on the bound {bound:.1} Pa \
                 (its curves cannot reach the data), so the fit ran at one level",
                report.verdict
            );
            report.levels.insert(0, c.level);
            return Ok((report, pa));
        }
    }
    let coarse_sims = c.level.simulations_run;
    let fine_name = format!(
        "{} {:.1} mm",
        if one_level { "refine" } else { "fine" },
        1e3 * fine.base.dx_m
    );
    let fl = Lvl { obj: fine, gamma_f };
    let fmisses0 = fine.cache.misses();
    let (fpoints, shift) = fine_search(&fl, spec, &c, one_level, &mut |pts| {
        let sims = coarse_sims + fine.cache.misses() - fmisses0;
        report_best(pts, &fine_name, sims, gamma_f, progress)
    })?;
    // the answer: the fine simulation with the lowest misfit (its curve is the one drawn); at
    // one level the surrogate's own points are simulations at the fit's spacing too, and count
    let grid: &[LevelPoint] = if one_level { &c.level.points } else { &[] };
    let candidates: Vec<LevelPoint> = grid
        .iter()
        .filter(|p| p.vertex == c.v)
        .chain(&fpoints)
        .cloned()
        .collect();
    let best = candidates
        .iter()
        .filter(|p| p.masses.is_some())
        .min_by(|a, b| a.cost_kg.total_cmp(&b.cost_kg))
        .cloned()
        .expect("a fine point finished");
    let bar = error_bar(&candidates, &best, data, &c.surrogate, shift, n_data);
    let fine_level = Level {
        name: fine_name.clone(),
        dx_m: fine.base.dx_m,
        simulations_run: fine.cache.misses() - fmisses0,
        points: fpoints,
        d_sigma_pa: best.d_sigma_pa,
        cost_kg: best.cost_kg,
    };
    let s2 = n_data as Real * best.cost_kg * best.cost_kg / (n_data.max(2) - 1) as Real;
    let resolution = if one_level {
        0.0
    } else {
        best.d_sigma_pa - c.d_c
    };
    let verdict = verdict(
        best.d_sigma_pa,
        bar.se_pa,
        resolution,
        gamma_f,
        (coarse.base.dx_m, fine.base.dx_m),
        one_level,
        &c.shape.verdict,
    );
    Ok((
        MultilevelReport {
            strain_limit: gamma_f,
            d_sigma_pa: best.d_sigma_pa,
            d_sigma_se_pa: bar.se_pa,
            slope_from: bar.slope_from,
            jitter_pa: bar.jitter_pa,
            d_sigma_resolution_pa: resolution,
            mapping_shift_pa: shift,
            shape: c.shape,
            levels: vec![c.level, fine_level],
            residual_sd_kg: s2.sqrt(),
            verdict,
        },
        to_pa(best.d_sigma_pa, c.v, gamma_f),
    ))
}

#[cfg(test)]
mod tests {
    use super::bound_at;

    #[test]
    fn a_coarse_answer_on_either_end_of_the_range_is_on_a_bound() {
        // the series 2 fit of stop 17: the 20 mm optimum at 0.0 Pa of (0, 825)
        assert_eq!(bound_at(0.0, (0.0, 825.0), 2.0), Some(0.0));
        assert_eq!(bound_at(1.9, (0.0, 825.0), 2.0), Some(0.0));
        assert_eq!(bound_at(824.0, (0.0, 825.0), 2.0), Some(825.0));
        assert_eq!(bound_at(2.1, (0.0, 825.0), 2.0), None);
        assert_eq!(bound_at(327.25, (0.0, 825.0), 2.0), None);
        // a wide range: the tolerance grows with it (1e-3 of the width)
        assert_eq!(bound_at(9.0, (0.0, 10_000.0), 2.0), Some(0.0));
    }
}
