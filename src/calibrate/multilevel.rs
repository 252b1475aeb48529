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
//!    simulation with the lowest misfit.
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

use super::objective::{Bounds, Objective};
use super::FitError;
use crate::sph::Real;
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::brent::BrentOpt;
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

/// (a, b), Pa, of d_sigma and vertex v at strain limit gamma_f.
pub fn to_pa(d_sigma: Real, v: Real, gamma_f: Real) -> [Real; 2] {
    let c = 1.0 / (2.0 * v - 1.0);
    [
        c * d_sigma / (gamma_f * gamma_f),
        (1.0 + c) * d_sigma / gamma_f,
    ]
}

/// (d_sigma, v) of (a, b) at strain limit gamma_f (v infinite when a = 0).
pub fn coords_of(p: [Real; 2], gamma_f: Real) -> (Real, Real) {
    let d = gamma_f * p[1] - gamma_f * gamma_f * p[0];
    let v = if p[0] > 0.0 {
        p[1] / (2.0 * p[0] * gamma_f)
    } else {
        Real::INFINITY
    };
    (d, v)
}

/// The interval of d_sigma >= 0 whose (a, b) at vertex v lie in the bounds (None: empty).
pub fn d_sigma_range(bounds: &Bounds, v: Real, gamma_f: Real) -> Option<(Real, Real)> {
    // a and b are linear in d: a = ka d, b = kb d (ka, kb >= 0 for v > 1/2)
    let [ka, kb] = to_pa(1.0, v, gamma_f);
    let (mut lo, mut hi): (Real, Real) = (0.0, Real::INFINITY);
    for (k, (l, h)) in [(ka, bounds.a_pa), (kb, bounds.b_pa)] {
        if k > 0.0 {
            lo = lo.max(l / k);
            hi = hi.min(h / k);
        } else if !(l <= 0.0 && h >= 0.0) {
            return None;
        }
    }
    (hi > lo && hi.is_finite()).then_some((lo, hi))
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

/// The curves of a level as a function of d_sigma: a monotone cubic per data time.
struct Surrogate {
    d: Vec<Real>,
    /// masses[k][i]: the curve at d[k], data time i.
    masses: Vec<Vec<Real>>,
}

impl Surrogate {
    fn new(points: &[LevelPoint]) -> Surrogate {
        let mut pts: Vec<(Real, &Vec<Real>)> = points
            .iter()
            .filter_map(|p| p.masses.as_ref().map(|m| (p.d_sigma_pa, m)))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        pts.dedup_by(|a, b| a.0 == b.0);
        Surrogate {
            d: pts.iter().map(|p| p.0).collect(),
            masses: pts.iter().map(|p| p.1.clone()).collect(),
        }
    }

    fn range(&self) -> (Real, Real) {
        (self.d[0], self.d[self.d.len() - 1])
    }

    /// The curve at d (clamped to the range).
    fn at(&self, d: Real) -> Vec<Real> {
        let n = self.masses[0].len();
        (0..n)
            .map(|i| {
                let y: Vec<Real> = self.masses.iter().map(|m| m[i]).collect();
                pchip(&self.d, &y, d)
            })
            .collect()
    }

    /// d(curve)/d(d_sigma) at d, by a centred difference of the interpolant.
    fn slope(&self, d: Real) -> Vec<Real> {
        let (lo, hi) = self.range();
        let h = 1e-3 * (hi - lo);
        let (a, b) = ((d - h).max(lo), (d + h).min(hi));
        let (ca, cb) = (self.at(a), self.at(b));
        ca.iter().zip(&cb).map(|(x, y)| (y - x) / (b - a)).collect()
    }
}

/// Fritsch-Carlson monotone cubic Hermite interpolation of (x, y) at t (x increasing; t
/// clamped to [x_0, x_last]).
pub fn pchip(x: &[Real], y: &[Real], t: Real) -> Real {
    let n = x.len();
    if n == 1 {
        return y[0];
    }
    let t = t.clamp(x[0], x[n - 1]);
    let k = x.partition_point(|&v| v <= t).clamp(1, n - 1) - 1;
    let h: Vec<Real> = x.windows(2).map(|w| w[1] - w[0]).collect();
    let s: Vec<Real> = (0..n - 1).map(|j| (y[j + 1] - y[j]) / h[j]).collect();
    let slope = |j: usize| -> Real {
        if n == 2 {
            return s[0];
        }
        if j == 0 || j == n - 1 {
            // one-sided three-point end slope, kept monotone [FC80]
            let (s0, s1, h0, h1) = if j == 0 {
                (s[0], s[1], h[0], h[1])
            } else {
                (s[n - 2], s[n - 3], h[n - 2], h[n - 3])
            };
            let m = ((2.0 * h0 + h1) * s0 - h0 * s1) / (h0 + h1);
            if m.signum() != s0.signum() {
                0.0
            } else if s0.signum() != s1.signum() && m.abs() > 3.0 * s0.abs() {
                3.0 * s0
            } else {
                m
            }
        } else if s[j - 1] * s[j] <= 0.0 {
            0.0
        } else {
            // weighted harmonic mean (Fritsch-Butland form of [FC80])
            let (w1, w2) = (2.0 * h[j] + h[j - 1], h[j] + 2.0 * h[j - 1]);
            (w1 + w2) / (w1 / s[j - 1] + w2 / s[j])
        }
    };
    let (m0, m1) = (slope(k), slope(k + 1));
    let u = (t - x[k]) / h[k];
    let (u2, u3) = (u * u, u * u * u);
    (2.0 * u3 - 3.0 * u2 + 1.0) * y[k]
        + (u3 - 2.0 * u2 + u) * h[k] * m0
        + (-2.0 * u3 + 3.0 * u2) * y[k + 1]
        + (u3 - u2) * h[k] * m1
}

/// The coarse surrogate mapped onto the fine points (input space mapping with a linear map and
/// an output correction [Bandler04]): M(d) = S_c(alpha + beta d) + c, (alpha, beta) minimising
/// sum_k |S_c(alpha + beta d_k) - F_k|^2 (beta = 1 while the fine points span less than
/// [`MIN_SECANT_FRACTION`] of d_sigma), c the fine points' mean remaining difference.
#[allow(dead_code)] // beta, slope, jitter and points: read by the unit test (the fit's first step uses the shift)
struct MapFit {
    alpha: Real,
    beta: Real,
    /// d_sigma minimising |M(d) - y|, Pa.
    minimum: Real,
    /// dM/dd at the minimum, kg/Pa per data time.
    slope: Vec<Real>,
    /// d_sigma-equivalent scatter of the fine points about M, Pa (None below 3 points).
    jitter_pa: Option<Real>,
    /// Standard error of d_sigma, Pa: white residuals at the minimum, plus the jitter counted
    /// once for the data (a curve of a chaotic flow carries it, as a sample of the same flow
    /// does) and 1/N for the model; the jitter's temporal correlation (a jittered curve is
    /// shifted in time as a whole) is what the white part misses.
    se_pa: Real,
    points: usize,
}

fn map_fit(
    s: &Surrogate,
    points: &[LevelPoint],
    y: &[Real],
    range: (Real, Real),
) -> Result<MapFit, FitError> {
    let fin: Vec<(Real, &Vec<Real>)> = points
        .iter()
        .filter_map(|p| p.masses.as_ref().map(|m| (p.d_sigma_pa, m)))
        .collect();
    let n = fin.len();
    let (lo, hi) = s.range();
    let (dmin, dmax) = fin
        .iter()
        .fold((Real::INFINITY, Real::NEG_INFINITY), |(l, h), p| {
            (l.min(p.0), h.max(p.0))
        });
    let err = |alpha: Real, beta: Real| -> Real {
        fin.iter()
            .map(|(d, f)| {
                let r = rms_diff(&s.at(alpha + beta * d), f);
                r * r
            })
            .sum()
    };
    let best_alpha = |beta: Real| -> Result<Real, FitError> {
        let (a0, a1) = (lo - beta * dmin, hi - beta * dmax);
        if a1 <= a0 {
            return Ok(0.5 * (a0 + a1));
        }
        minimise_n(&|a| err(a, beta), a0.min(a1), a0.max(a1), 40)
    };
    let spans = n >= 2 && dmax - dmin >= MIN_SECANT_FRACTION * dmax.abs();
    let beta = if spans {
        minimise_n(
            &|b| best_alpha(b).map_or(Real::INFINITY, |a| err(a, b)),
            0.25,
            4.0,
            40,
        )?
    } else {
        1.0
    };
    let alpha = best_alpha(beta)?;
    let c: Vec<Real> = (0..y.len())
        .map(|i| {
            fin.iter()
                .map(|(d, f)| f[i] - s.at(alpha + beta * d)[i])
                .sum::<Real>()
                / n.max(1) as Real
        })
        .collect();
    let model = |d: Real| -> Vec<Real> {
        s.at(alpha + beta * d)
            .iter()
            .zip(&c)
            .map(|(a, b)| a + b)
            .collect()
    };
    // the minimum over the d whose mapped coarse d lies in the surrogate's range
    let (x0, x1) = ((lo - alpha) / beta, (hi - alpha) / beta);
    let (a, b) = (x0.min(x1).max(range.0), x0.max(x1).min(range.1));
    let minimum = if b > a {
        minimise(&|d| rms_diff(&model(d), y), a, b)?
    } else {
        dmax
    };
    let slope: Vec<Real> = s
        .slope(alpha + beta * minimum)
        .iter()
        .map(|g| g * beta)
        .collect();
    let jj: Real = slope.iter().map(|x| x * x).sum();
    let jitter_pa = (n > 2 && jj > 0.0).then(|| {
        let ss: Real = fin
            .iter()
            .map(|(d, f)| {
                let m = model(*d);
                let z: Real = slope
                    .iter()
                    .zip(*f)
                    .zip(&m)
                    .map(|((j, f), m)| j * (f - m))
                    .sum();
                (z / jj).powi(2)
            })
            .sum();
        (ss / (n - 2) as Real).sqrt()
    });
    let white = white_se(&slope, rms_diff(&model(minimum), y), y.len());
    let j = jitter_pa.unwrap_or(0.0);
    let se_pa = (white * white + j * j * (1.0 + 1.0 / n as Real)).sqrt();
    Ok(MapFit {
        alpha,
        beta,
        minimum,
        slope,
        jitter_pa,
        se_pa,
        points: n,
    })
}

/// Factor on a secant step of the projected residual before a bracket exists: the curves'
/// response to d_sigma steepens as d_sigma grows, so secant steps from above fall short (on
/// series 2 at 10 mm: 515 -> 407 -> 386 -> 370 Pa towards the generating 327 Pa); doubling
/// them brackets the root, which interpolation then shrinks.
pub const OVERSHOOT: Real = 2.0;

/// The direction of the fine curves' change with d_sigma: the line through the first two fine
/// points when they lie at least [`MIN_SECANT_FRACTION`] apart, else the mapped coarse slope.
fn direction(points: &[LevelPoint], s: &Surrogate, shift: Real) -> Vec<Real> {
    let fin: Vec<&LevelPoint> = points.iter().filter(|p| p.masses.is_some()).collect();
    if fin.len() >= 2 {
        let (a, b) = (fin[0], fin[1]);
        let dd = b.d_sigma_pa - a.d_sigma_pa;
        if dd.abs() >= MIN_SECANT_FRACTION * a.d_sigma_pa.abs().max(b.d_sigma_pa.abs()) {
            let (ma, mb) = (a.masses.as_ref().unwrap(), b.masses.as_ref().unwrap());
            return ma.iter().zip(mb).map(|(x, y)| (y - x) / dd).collect();
        }
    }
    s.slope(fin[0].d_sigma_pa + shift)
}

/// The next d_sigma from the projected residual z(d) = J0.(F(d) - y)/|J0|^2 (in Pa; zero at the
/// optimum along J0): between the closest pair of fine points whose z differ in sign, linear
/// interpolation (regula falsi); without one, the secant of the two latest points, times
/// [`OVERSHOOT`], at most [`MAX_SECANT_FRACTION`] of d_sigma. Returns it and the white
/// standard error with J0.
fn root_step(points: &[LevelPoint], y: &[Real], j0: &[Real], n_data: usize) -> (Real, Real) {
    let jj: Real = j0.iter().map(|x| x * x).sum();
    let z = |m: &Vec<Real>| -> Real {
        j0.iter()
            .zip(m)
            .zip(y)
            .map(|((j, m), y)| j * (m - y))
            .sum::<Real>()
            / jj
    };
    let fin: Vec<(Real, Real, Real)> = points
        .iter()
        .filter_map(|p| p.masses.as_ref().map(|m| (p.d_sigma_pa, z(m), p.cost_kg)))
        .collect();
    let last = *fin.last().expect("a finished point");
    let se = white_se(j0, last.2, n_data);
    let mut sorted = fin.clone();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let bracket = sorted
        .windows(2)
        .filter(|w| w[0].1 * w[1].1 < 0.0)
        .min_by(|a, b| (a[1].0 - a[0].0).total_cmp(&(b[1].0 - b[0].0)));
    if let Some(w) = bracket {
        let (a, b) = (w[0], w[1]);
        return (a.0 - a.1 * (b.0 - a.0) / (b.1 - a.1), se);
    }
    let prev = fin[fin.len() - 2];
    let secant = if (last.1 - prev.1).abs() > 0.0 && (last.1 - prev.1) / (last.0 - prev.0) > 0.0 {
        last.0 - last.1 * (last.0 - prev.0) / (last.1 - prev.1)
    } else {
        // no usable secant (jitter): the projection's own step along J0
        last.0 - last.1
    };
    let limit = MAX_SECANT_FRACTION * last.0.abs();
    let step = (OVERSHOOT * (secant - last.0)).clamp(-limit, limit);
    (last.0 + step, se)
}

/// The secant partner of `last`: the finished fine point farthest from it within
/// [`MAX_SECANT_FRACTION`] of its d_sigma, at least [`MIN_SECANT_FRACTION`] away.
fn secant_partner(points: &[LevelPoint], last: &LevelPoint) -> Option<LevelPoint> {
    let d = last.d_sigma_pa;
    points
        .iter()
        .filter(|p| p.masses.is_some())
        .filter(|p| {
            let r = (p.d_sigma_pa - d).abs();
            r >= MIN_SECANT_FRACTION * d.abs() && r <= MAX_SECANT_FRACTION * d.abs()
        })
        .max_by(|a, b| {
            (a.d_sigma_pa - d)
                .abs()
                .total_cmp(&(b.d_sigma_pa - d).abs())
        })
        .cloned()
}

/// A line through fine points, per data time (least squares in d_sigma).
struct LocalLine {
    slope: Vec<Real>,
}

/// The line through the last `k` finished points of `points` (None when they span less than
/// [`MIN_SECANT_FRACTION`] of d_sigma: their difference would be mostly jitter).
fn local_line(points: &[LevelPoint], y: &[Real], k: usize) -> Option<LocalLine> {
    let fin: Vec<(Real, &Vec<Real>)> = points
        .iter()
        .filter_map(|p| p.masses.as_ref().map(|m| (p.d_sigma_pa, m)))
        .collect();
    if fin.len() < k.max(2) {
        return None;
    }
    let pts = &fin[fin.len() - k.max(2)..];
    let (lo, hi) = pts
        .iter()
        .fold((Real::INFINITY, Real::NEG_INFINITY), |(l, h), p| {
            (l.min(p.0), h.max(p.0))
        });
    if hi - lo < MIN_SECANT_FRACTION * hi.abs() {
        return None;
    }
    let n = pts.len() as Real;
    let md = pts.iter().map(|p| p.0).sum::<Real>() / n;
    let sdd: Real = pts.iter().map(|p| (p.0 - md) * (p.0 - md)).sum();
    let m = y.len();
    let mean: Vec<Real> = (0..m)
        .map(|i| pts.iter().map(|p| p.1[i]).sum::<Real>() / n)
        .collect();
    let slope: Vec<Real> = (0..m)
        .map(|i| {
            pts.iter()
                .map(|p| (p.0 - md) * (p.1[i] - mean[i]))
                .sum::<Real>()
                / sdd
        })
        .collect();
    Some(LocalLine { slope })
}

/// s / |J| with s^2 = SSR / (n - 1): the standard error for white residuals.
fn white_se(j: &[Real], cost_kg: Real, n: usize) -> Real {
    let jj: Real = j.iter().map(|x| x * x).sum();
    let s2 = n as Real * cost_kg * cost_kg / (n.max(2) - 1) as Real;
    if jj > 0.0 {
        (s2 / jj).sqrt()
    } else {
        Real::INFINITY
    }
}

fn rms_diff(a: &[Real], b: &[Real]) -> Real {
    let s: Real = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    (s / a.len().max(1) as Real).sqrt()
}

struct Cost1d<'f>(&'f dyn Fn(Real) -> Real);

impl CostFunction for Cost1d<'_> {
    type Param = Real;
    type Output = Real;
    fn cost(&self, d: &Real) -> Result<Real, argmin::core::Error> {
        Ok((self.0)(*d))
    }
}

/// The minimum of f over [lo, hi]: the best of a scan, refined by Brent's method in the scan
/// cell around it.
fn minimise(f: &dyn Fn(Real) -> Real, lo: Real, hi: Real) -> Result<Real, FitError> {
    minimise_n(f, lo, hi, 200)
}

/// [`minimise`] with a scan of `scan` cells.
fn minimise_n(f: &dyn Fn(Real) -> Real, lo: Real, hi: Real, scan: usize) -> Result<Real, FitError> {
    let scan_n = scan.max(2);
    let xs: Vec<Real> = (0..=scan_n)
        .map(|k| lo + (hi - lo) * k as Real / scan_n as Real)
        .collect();
    let fx: Vec<Real> = xs.iter().map(|&x| f(x)).collect();
    let k = (0..=scan_n)
        .min_by(|&i, &j| fx[i].total_cmp(&fx[j]))
        .unwrap_or(0);
    let (a, b) = (xs[k.saturating_sub(1)], xs[(k + 1).min(scan_n)]);
    let res = Executor::new(
        Cost1d(f),
        BrentOpt::new(a, b).set_tolerance(1e-8, 1e-6 * (hi - lo)),
    )
    .configure(|s| s.max_iters(100))
    .run()
    .map_err(|e| FitError::Optimiser(format!("Brent: {e:#}")))?;
    let x = *res.state().get_best_param().unwrap_or(&xs[k]);
    Ok(if f(x) <= fx[k] { x } else { xs[k] })
}

/// One level's objective with the vertex and strain limit that map d_sigma to (a, b).
struct Lvl<'o, 'a> {
    obj: &'o Objective<'a>,
    gamma_f: Real,
}

impl Lvl<'_, '_> {
    fn points(&self, dv: &[(Real, Real)]) -> Result<Vec<LevelPoint>, FitError> {
        let pa: Vec<[Real; 2]> = dv.iter().map(|&(d, v)| to_pa(d, v, self.gamma_f)).collect();
        let evals = self.obj.simulate_batch(&pa)?;
        Ok(dv
            .iter()
            .zip(evals)
            .map(|(&(d, v), e)| LevelPoint {
                d_sigma_pa: d,
                vertex: v,
                cost_kg: self.obj.cost_of(&e),
                masses: e.outcome.as_ref().map(|o| {
                    let r = self.obj.residuals(o);
                    r.iter()
                        .zip(&self.obj.data.mass_kg)
                        .map(|(r, m)| r + m)
                        .collect()
                }),
            })
            .collect())
    }
}

/// The coarse stage at vertex v: grid, surrogate minimum, confirmations.
fn coarse_stage(
    lvl: &Lvl<'_, '_>,
    spec: &MultilevelSpec,
    v: Real,
    range: (Real, Real),
    points: &mut Vec<LevelPoint>,
    report: &mut dyn FnMut(&[LevelPoint]),
) -> Result<(Real, Surrogate), FitError> {
    let data = &lvl.obj.data.mass_kg;
    let n = spec.grid_points.max(3);
    let grid: Vec<(Real, Real)> = (0..n)
        .map(|k| {
            (
                range.0 + (range.1 - range.0) * k as Real / (n - 1) as Real,
                v,
            )
        })
        .collect();
    points.extend(lvl.points(&grid)?);
    report(points);
    let mut last = Real::NAN;
    for _ in 0..4 {
        let here: Vec<LevelPoint> = points.iter().filter(|p| p.vertex == v).cloned().collect();
        let s = Surrogate::new(&here);
        if s.d.len() < 2 {
            return Err(FitError::Optimiser(format!(
                "the coarse level: {} of {} simulations diverged",
                here.len() - s.d.len(),
                here.len()
            )));
        }
        let (lo, hi) = s.range();
        let d = minimise(&|d| rms_diff(&s.at(d), data), lo, hi)?;
        let tol = spec.tolerance_pa.max(1e-3 * (hi - lo));
        if (d - last).abs() <= tol || here.iter().any(|p| (p.d_sigma_pa - d).abs() <= 0.5 * tol) {
            return Ok((d, s));
        }
        points.extend(lvl.points(&[(d, v)])?);
        report(points);
        last = d;
    }
    let here: Vec<LevelPoint> = points.iter().filter(|p| p.vertex == v).cloned().collect();
    let s = Surrogate::new(&here);
    Ok((last, s))
}

/// Runs the multilevel fit: `coarse` and `fine` are the objectives at the two spacings (the
/// same object for a one-level fit), `fine_is_coarse` says which. Returns the report and
/// the fitted (a, b).
pub fn run(
    coarse: &Objective<'_>,
    fine: &Objective<'_>,
    one_level: bool,
    spec: &MultilevelSpec,
    progress: &mut dyn FnMut(&Step<'_>),
) -> Result<(MultilevelReport, [Real; 2]), FitError> {
    let gamma_f = fine.base.mix.mix.restraint.strain_limit;
    let bounds = fine.bounds;
    if !(spec.vertex.is_finite() && spec.vertex > 0.5) {
        return Err(FitError::BadJob(format!(
            "vertex {}: expected a finite value > 0.5 (b / (2 a gamma_f))",
            spec.vertex
        )));
    }
    let n_data = fine.data.mass_kg.len();
    let data = &fine.data.mass_kg;
    let cl = Lvl {
        obj: coarse,
        gamma_f,
    };
    let coarse_name = format!(
        "{} {:.1} mm",
        if one_level { "single" } else { "coarse" },
        1e3 * coarse.base.dx_m
    );
    let misses0 = coarse.cache.misses();
    let best_seen = |pts: &[LevelPoint], level: &str, progress: &mut dyn FnMut(&Step<'_>)| {
        if let Some(p) = pts.iter().min_by(|a, b| a.cost_kg.total_cmp(&b.cost_kg)) {
            progress(&Step {
                level,
                simulations: coarse.cache.misses() - misses0,
                best_d_sigma_pa: p.d_sigma_pa,
                best_cost_kg: p.cost_kg,
                best_pa: to_pa(p.d_sigma_pa, p.vertex, gamma_f),
            });
        }
    };

    // 1. coarse d_sigma at the start vertex
    let mut v = spec.vertex;
    let range = d_sigma_range(&bounds, v, gamma_f).ok_or_else(|| {
        FitError::BadJob(format!(
            "no d_sigma > 0 at vertex {v} lies inside the bounds a={}:{},b={}:{}",
            bounds.a_pa.0, bounds.a_pa.1, bounds.b_pa.0, bounds.b_pa.1
        ))
    })?;
    let mut cpoints: Vec<LevelPoint> = Vec::new();
    let (mut d_c, mut surrogate) = coarse_stage(&cl, spec, v, range, &mut cpoints, &mut |p| {
        best_seen(p, &coarse_name, progress)
    })?;

    // 2. the shape at the coarse optimum
    let c_at = |pts: &[LevelPoint], d: Real, v: Real| {
        pts.iter()
            .filter(|p| p.vertex == v)
            .min_by(|a, b| {
                (a.d_sigma_pa - d)
                    .abs()
                    .total_cmp(&(b.d_sigma_pa - d).abs())
            })
            .cloned()
    };
    let base_pt = match c_at(&cpoints, d_c, v) {
        Some(p) if (p.d_sigma_pa - d_c).abs() <= spec.tolerance_pa.max(1e-3 * d_c) => p,
        _ => {
            let p = cl.points(&[(d_c, v)])?.remove(0);
            cpoints.push(p.clone());
            p
        }
    };
    let profile_v: Vec<(Real, Real)> = spec
        .vertex_profile
        .iter()
        .copied()
        .filter(|&pv| {
            pv > 0.5 && pv != v && {
                let p = to_pa(d_c, pv, gamma_f);
                bounds.contains(p)
            }
        })
        .map(|pv| (d_c, pv))
        .collect();
    let prof = cl.points(&profile_v)?;
    cpoints.extend(prof.iter().cloned());
    best_seen(&cpoints, &coarse_name, progress);
    let ssr = |c: Real| n_data as Real * c * c;
    let s2_c = ssr(base_pt.cost_kg) / (n_data.max(2) - 1) as Real;
    let threshold = CHI2_1_95 * s2_c;
    let mut profile: Vec<(Real, Real)> = prof.iter().map(|p| (p.vertex, p.cost_kg)).collect();
    profile.push((v, base_pt.cost_kg));
    profile.sort_by(|a, b| a.0.total_cmp(&b.0));
    let curve_change = prof
        .iter()
        .filter_map(|p| Some(rms_diff(p.masses.as_ref()?, base_pt.masses.as_ref()?)))
        .fold(0.0, Real::max);
    let best_prof = prof
        .iter()
        .filter(|p| p.masses.is_some())
        .min_by(|a, b| a.cost_kg.total_cmp(&b.cost_kg));
    let prefers = match best_prof {
        Some(p) => ssr(base_pt.cost_kg) - ssr(p.cost_kg) > threshold,
        None => false,
    };
    let shape_fitted = prefers && spec.fit_vertex;
    let shape_verdict = if profile_v.is_empty() {
        format!("vertex held at {v} (no profile)")
    } else if prefers {
        let p = best_prof.expect("a preferred shape has a best point");
        format!(
            "the vertex profile prefers {} (sum of squares {:.4} kg^2 below vertex {v}'s, more \
             than the white-residual 95 % threshold {:.4} kg^2, which the simulations' jitter \
             can pass); {}",
            p.vertex,
            ssr(base_pt.cost_kg) - ssr(p.cost_kg),
            threshold,
            if spec.fit_vertex {
                format!("fitted at {}", p.vertex)
            } else {
                format!("held at {v} (--fit-vertex to adopt it)")
            }
        )
    } else {
        format!(
            "the shape is not determined by the data: over vertices {:?} the curve changes by at \
             most {curve_change:.4} kg RMS and no vertex lowers the sum of squares by more than \
             {threshold:.4} kg^2 (95 %); held at {v}",
            profile.iter().map(|p| p.0).collect::<Vec<_>>()
        )
    };
    if shape_fitted {
        v = best_prof.expect("checked").vertex;
        let range = d_sigma_range(&bounds, v, gamma_f).ok_or_else(|| {
            FitError::Optimiser(format!("vertex {v}: no d_sigma range in the bounds"))
        })?;
        (d_c, surrogate) = coarse_stage(&cl, spec, v, range, &mut cpoints, &mut |p| {
            best_seen(p, &coarse_name, progress)
        })?;
    }
    let coarse_sims = coarse.cache.misses() - misses0;
    let coarse_best = cpoints
        .iter()
        .filter(|p| p.vertex == v)
        .min_by(|a, b| a.cost_kg.total_cmp(&b.cost_kg))
        .cloned()
        .expect("the coarse level has points");
    let shape = Shape {
        vertex: v,
        fitted: shape_fitted,
        profile,
        curve_change_kg: curve_change,
        threshold_kg2: threshold,
        verdict: shape_verdict,
    };
    let coarse_level = Level {
        name: coarse_name.clone(),
        dx_m: coarse.base.dx_m,
        simulations_run: coarse_sims,
        points: cpoints.clone(),
        d_sigma_pa: d_c,
        cost_kg: coarse_best.cost_kg,
    };

    // 3. the fine level
    let fine_name = format!(
        "{} {:.1} mm",
        if one_level { "refine" } else { "fine" },
        1e3 * fine.base.dx_m
    );
    let fl = Lvl { obj: fine, gamma_f };
    let range = d_sigma_range(&bounds, v, gamma_f).expect("checked above");
    let mut shift = 0.0;
    let mut fpoints: Vec<LevelPoint> = Vec::new();
    let fmisses0 = fine.cache.misses();
    let fine_step = |pts: &[LevelPoint], progress: &mut dyn FnMut(&Step<'_>)| {
        if let Some(p) = pts.iter().min_by(|a, b| a.cost_kg.total_cmp(&b.cost_kg)) {
            progress(&Step {
                level: &fine_name,
                simulations: coarse_sims + fine.cache.misses() - fmisses0,
                best_d_sigma_pa: p.d_sigma_pa,
                best_cost_kg: p.cost_kg,
                best_pa: to_pa(p.d_sigma_pa, p.vertex, gamma_f),
            });
        }
    };
    let mut levels = vec![coarse_level];
    let mut se_override: Option<Real> = None;
    let mut jitter_pa: Option<Real> = None;
    // one level: the same search on the coarse objective itself (the surrogate's minimum is
    // then refined on simulations, as at a fine level)
    let (result, slope, slope_from) = {
        let mut next = d_c;
        let slope_from: String;
        let slope: Vec<Real>;
        for _ in 0..spec.max_fine_simulations.max(1) {
            let p = fl.points(&[(next, v)])?.remove(0);
            if p.masses.is_none() {
                return Err(FitError::Diverged(format!(
                    "the fine simulation at d_sigma = {next:.1} Pa (vertex {v}) diverged"
                )));
            }
            fpoints.push(p);
            fine_step(&fpoints, progress);
            let (cand, se) = match fpoints.len() {
                // one level: the fine point is a surrogate point, so a map would return it;
                // a Gauss-Newton step along the surrogate's slope instead
                1 if one_level => {
                    let last = fpoints.last().expect("pushed");
                    let j = surrogate.slope(last.d_sigma_pa);
                    let jj: Real = j.iter().map(|x| x * x).sum();
                    let m = last.masses.as_ref().expect("finished");
                    let jr: Real = j
                        .iter()
                        .zip(m)
                        .zip(data)
                        .map(|((j, m), y)| j * (m - y))
                        .sum();
                    (
                        if jj > 0.0 {
                            last.d_sigma_pa - jr / jj
                        } else {
                            last.d_sigma_pa
                        },
                        white_se(&j, last.cost_kg, n_data),
                    )
                }
                1 => {
                    // space mapping: the coarse d that reproduces the fine curve, a shift, plus
                    // the remaining output difference
                    let map = map_fit(&surrogate, &fpoints, data, range)?;
                    shift = map.alpha;
                    (map.minimum, map.se_pa)
                }
                // then: the root of the residual's projection on one direction (a scalar
                // function of d_sigma), bracketed and shrunk
                _ => {
                    let j0 = direction(&fpoints, &surrogate, shift);
                    root_step(&fpoints, data, &j0, n_data)
                }
            };
            let cand = cand.clamp(range.0, range.1);
            let tol = spec.tolerance_pa.max(0.25 * se);
            if fpoints.iter().any(|q| (q.d_sigma_pa - cand).abs() <= tol) {
                break;
            }
            next = cand;
        }
        // the answer: the fine simulation with the lowest misfit (its curve is the one drawn)
        let best = fpoints
            .iter()
            .filter(|p| p.masses.is_some())
            .min_by(|a, b| a.cost_kg.total_cmp(&b.cost_kg))
            .cloned()
            .expect("a fine point finished");
        // the slope at the answer: the secant through it and its partner; the jitter: from
        // pairs of fine points closer than MIN_SECANT_FRACTION (their difference beyond the
        // slope is jitter twice), else the other points' scatter about that secant within
        // the partner window (an upper estimate: it holds the curvature too)
        let partner = secant_partner(&fpoints, &best);
        match partner.and_then(|q| local_line(&[q.clone(), best.clone()], data, 2).map(|l| (q, l)))
        {
            Some((q, l)) => {
                slope = l.slope.clone();
                let jj: Real = slope.iter().map(|x| x * x).sum();
                let fin: Vec<&LevelPoint> = fpoints.iter().filter(|p| p.masses.is_some()).collect();
                let proj = |a: &Vec<Real>, b: &Vec<Real>| -> Real {
                    slope
                        .iter()
                        .zip(a)
                        .zip(b)
                        .map(|((j, a), b)| j * (a - b))
                        .sum::<Real>()
                        / jj
                };
                let mut pair_z2 = Vec::new();
                for (i, p) in fin.iter().enumerate() {
                    for r in &fin[i + 1..] {
                        let dd = p.d_sigma_pa - r.d_sigma_pa;
                        if dd.abs() < MIN_SECANT_FRACTION * best.d_sigma_pa.abs() {
                            let z =
                                proj(p.masses.as_ref().unwrap(), r.masses.as_ref().unwrap()) - dd;
                            pair_z2.push(0.5 * z * z);
                        }
                    }
                }
                let (jit, how) = if !pair_z2.is_empty() {
                    (
                        Some((pair_z2.iter().sum::<Real>() / pair_z2.len() as Real).sqrt()),
                        format!(
                            "{} pairs of fine points closer than {:.0} % of d_sigma",
                            pair_z2.len(),
                            100.0 * MIN_SECANT_FRACTION
                        ),
                    )
                } else {
                    let (lo, hi) = (
                        q.d_sigma_pa.min(best.d_sigma_pa),
                        q.d_sigma_pa.max(best.d_sigma_pa),
                    );
                    let w = MAX_SECANT_FRACTION * best.d_sigma_pa.abs();
                    let z2: Vec<Real> = fin
                        .iter()
                        .filter(|p| p.d_sigma_pa != q.d_sigma_pa && p.d_sigma_pa != best.d_sigma_pa)
                        .filter(|p| p.d_sigma_pa >= lo - w && p.d_sigma_pa <= hi + w)
                        .map(|p| {
                            let t =
                                (p.d_sigma_pa - best.d_sigma_pa) / (q.d_sigma_pa - best.d_sigma_pa);
                            let line: Vec<Real> = best
                                .masses
                                .as_ref()
                                .unwrap()
                                .iter()
                                .zip(q.masses.as_ref().unwrap())
                                .map(|(b, q)| b + t * (q - b))
                                .collect();
                            proj(p.masses.as_ref().unwrap(), &line).powi(2)
                        })
                        .collect();
                    if z2.is_empty() {
                        (None, String::new())
                    } else {
                        (
                            Some((z2.iter().sum::<Real>() / z2.len() as Real).sqrt()),
                            format!("{} fine points' scatter about the secant (an upper estimate: it holds the curvature)", z2.len()),
                        )
                    }
                };
                jitter_pa = jit;
                let j = jit.unwrap_or(0.0);
                let white = white_se(&slope, best.cost_kg, n_data);
                se_override = Some((white * white + 1.5 * j * j).sqrt());
                slope_from = format!(
                    "the secant through the fine points at d_sigma = {:.1} and {:.1} Pa{}",
                    best.d_sigma_pa,
                    q.d_sigma_pa,
                    match jit {
                        Some(j) => format!(
                            "; the standard error counts the simulations' jitter, {j:.1} Pa in \
                             d_sigma (from {how}), once for the data and half for the secant"
                        ),
                        None => "; white residuals assumed (no estimate of the jitter)".into(),
                    }
                );
            }
            None => {
                slope = surrogate.slope(best.d_sigma_pa + shift);
                slope_from = format!(
                    "the coarse surrogate's slope at d_sigma + {shift:.1} Pa (space mapping): \
                     no fine point lies {:.0} to {:.0} % of d_sigma from the answer; white \
                     residuals assumed",
                    100.0 * MIN_SECANT_FRACTION,
                    100.0 * MAX_SECANT_FRACTION
                );
            }
        }
        levels.push(Level {
            name: fine_name.clone(),
            dx_m: fine.base.dx_m,
            simulations_run: fine.cache.misses() - fmisses0,
            points: fpoints.clone(),
            d_sigma_pa: best.d_sigma_pa,
            cost_kg: best.cost_kg,
        });
        (best, slope, slope_from)
    };
    let s2 = ssr(result.cost_kg) / (n_data.max(2) - 1) as Real;
    let se = se_override.unwrap_or_else(|| white_se(&slope, result.cost_kg, n_data));
    let resolution = if one_level {
        0.0
    } else {
        result.d_sigma_pa - d_c
    };
    let p = to_pa(result.d_sigma_pa, v, gamma_f);
    let verdict = if one_level {
        format!(
            "d_sigma = gamma_f b - gamma_f^2 a = {:.1} +- {:.1} Pa (gamma_f = {gamma_f}, one \
             level at {:.1} mm; no resolution error bar); {}",
            result.d_sigma_pa,
            se,
            1e3 * coarse.base.dx_m,
            shape.verdict
        )
    } else {
        format!(
            "d_sigma = gamma_f b - gamma_f^2 a = {:.1} +- {:.1} Pa (statistical) {:+.1} Pa \
             (resolution: the {:.1} mm answer minus the {:.1} mm one) (gamma_f = {gamma_f}); {}",
            result.d_sigma_pa,
            se,
            resolution,
            1e3 * fine.base.dx_m,
            1e3 * coarse.base.dx_m,
            shape.verdict
        )
    };
    Ok((
        MultilevelReport {
            strain_limit: gamma_f,
            d_sigma_pa: result.d_sigma_pa,
            d_sigma_se_pa: se,
            slope_from,
            jitter_pa,
            d_sigma_resolution_pa: resolution,
            mapping_shift_pa: shift,
            shape,
            levels,
            residual_sd_kg: s2.sqrt(),
            verdict,
        },
        p,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coordinates_round_trip_and_paper_values_sit_near_vertex_one() {
        // Table 2 of [Li2019], series 2: a = 1100, b = 1200 Pa, gamma_f = 0.55
        let (d, v) = coords_of([1100.0, 1200.0], 0.55);
        assert!((d - (0.55 * 1200.0 - 0.3025 * 1100.0)).abs() < 1e-9);
        assert!((v - 1200.0 / (2.0 * 1100.0 * 0.55)).abs() < 1e-12);
        let p = to_pa(d, v, 0.55);
        assert!((p[0] - 1100.0).abs() < 1e-9 && (p[1] - 1200.0).abs() < 1e-9);
        // v = 1: b = 2 a gamma_f, the slope of Eq. 12 vanishes at gamma_f
        let [a, b] = to_pa(300.0, 1.0, 0.5);
        assert!((b - 2.0 * a * 0.5).abs() < 1e-9);
        assert!((b * 0.5 - a * 0.25 - 300.0).abs() < 1e-9);
    }

    #[test]
    fn d_sigma_range_maps_the_box() {
        let b = Bounds::default(); // 0..3000 each
        let (lo, hi) = d_sigma_range(&b, 1.0, 0.55).unwrap();
        // v = 1: a = d / 0.3025, b = 2 d / 0.55: b binds at d = 825
        assert_eq!(lo, 0.0);
        assert!((hi - 825.0).abs() < 1e-9, "{hi}");
        let p = to_pa(hi, 1.0, 0.55);
        assert!(b.contains([p[0], p[1] - 1e-9]));
        // a lower bound of a above 0 lifts the d range's floor
        let b2 = Bounds {
            a_pa: (500.0, 3000.0),
            b_pa: (0.0, 3000.0),
        };
        let (lo2, _) = d_sigma_range(&b2, 1.0, 0.55).unwrap();
        assert!((to_pa(lo2, 1.0, 0.55)[0] - 500.0).abs() < 1e-9);
    }

    #[test]
    fn pchip_interpolates_exactly_and_stays_monotone() {
        let x = [0.0, 1.0, 2.0, 4.0];
        let y = [0.0, 1.0, 1.0, 5.0];
        for (xi, yi) in x.iter().zip(&y) {
            assert!((pchip(&x, &y, *xi) - yi).abs() < 1e-12);
        }
        // flat between the 2nd and 3rd point: no overshoot
        for k in 0..=20 {
            let t = 1.0 + k as Real / 20.0;
            let f = pchip(&x, &y, t);
            assert!((f - 1.0).abs() < 1e-12, "{t}: {f}");
        }
        // monotone data stay monotone
        let mut prev = -1.0;
        for k in 0..=80 {
            let f = pchip(&x, &y, 4.0 * k as Real / 80.0);
            assert!(f >= prev - 1e-12);
            prev = f;
        }
        // a line is reproduced
        let yl = [1.0, 3.0, 5.0, 9.0];
        assert!((pchip(&x, &yl, 3.0) - 7.0).abs() < 1e-12);
    }

    /// A fine model that is the coarse one at a linearly mapped d plus an offset: the mapping
    /// recovers the map and the fine optimum, and finds no jitter where there is none.
    #[test]
    fn map_fit_recovers_a_linear_input_map() {
        // coarse curves, convex in d: m_i(d) = g_i (d + d^2 / 1000)
        let g = [0.0, 0.01, 0.02, 0.03];
        let coarse =
            |d: Real| -> Vec<Real> { g.iter().map(|g| g * (d + d * d / 1000.0)).collect() };
        let grid: Vec<LevelPoint> = (0..=8)
            .map(|k| {
                let d = 100.0 * k as Real;
                LevelPoint {
                    d_sigma_pa: d,
                    vertex: 1.0,
                    cost_kg: 0.0,
                    masses: Some(coarse(d)),
                }
            })
            .collect();
        let s = Surrogate::new(&grid);
        // the fine model: coarse(0.8 d + 50) + 0.01; data at d = 300
        let fine =
            |d: Real| -> Vec<Real> { coarse(0.8 * d + 50.0).iter().map(|m| m + 0.01).collect() };
        let y = fine(300.0);
        let pts: Vec<LevelPoint> = [450.0, 380.0, 320.0]
            .iter()
            .map(|&d| LevelPoint {
                d_sigma_pa: d,
                vertex: 1.0,
                cost_kg: 0.0,
                masses: Some(fine(d)),
            })
            .collect();
        let m = map_fit(&s, &pts, &y, (0.0, 800.0)).unwrap();
        // the surrogate is a cubic interpolant of the coarse curves: close, not exact
        assert!((m.beta - 0.8).abs() < 0.02, "beta {}", m.beta);
        assert!((m.minimum - 300.0).abs() < 3.0, "minimum {}", m.minimum);
        assert!(m.jitter_pa.unwrap() < 1.0, "jitter {:?}", m.jitter_pa);
        // one point: a shift only (beta = 1), no jitter estimate
        let one = map_fit(&s, &pts[..1], &y, (0.0, 800.0)).unwrap();
        assert_eq!(one.beta, 1.0);
        assert!(one.jitter_pa.is_none());
    }

    #[test]
    fn minimise_finds_a_parabola_vertex() {
        let f = |d: Real| (d - 327.0).powi(2) + 1.0;
        let x = minimise(&f, 0.0, 825.0).unwrap();
        assert!((x - 327.0).abs() < 1e-2, "{x}");
    }
}
