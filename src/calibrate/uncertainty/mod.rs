//! How well the data determine (a, b) at the optimum: a local model of the residuals fitted by
//! least squares over a stencil of simulations round the optimum (its slopes are the Jacobian),
//! the Gauss-Newton covariance s^2 (J^T J)^-1, standard errors, their correlation, and cost
//! slices along each parameter; then, where the local model finds a combination determined,
//! a trace of the cost's valley along the other direction, which fixes the direction of the
//! identifiable combination and decides whether a and b are determined separately.
//!
//! Why not just a central difference at the optimum: an SPH V-funnel run is a deterministic
//! but chaotic function of (a, b). A change of a or b moves individual particles through the
//! outlet earlier or later, so the simulated curve carries a jitter of up to a particle or so
//! at each sample on top of its smooth dependence on (a, b); the curve is also piecewise
//! constant, since it counts whole particles. Measured at dx = 20 mm (series 2 mix, 1.5 s,
//! data generated at a = 1500, b = 900 Pa; `cargo run --release --example landscape`): along
//! the best-determined direction the cost jumps from 0 to 0.75-1.35 particle masses RMS one
//! 20 Pa step away and then grows about linearly (3.5-3.9 particle masses 400 Pa away); along
//! the other direction one 40 Pa step gives 0 or 0.35, and 400 Pa 1.25-1.5. A two-point
//! difference takes that jitter for slope, and the residual at the optimum, the best of the
//! many jittered evaluations the optimiser tried, understates it: the stencil's lack of fit
//! to the local model measures it instead. Even so, the local model's weak direction is
//! jitter: its best-determined combination was 2-7 degrees off the valley, and it called a
//! and b separately identifiable (standard errors 94-164 Pa) where the data are matched
//! exactly 680 Pa along the valley. The valley trace, over 1,500 Pa, fixes both
//! (`cargo run --release --example recovery_coverage`: nine recoveries; the closing note of
//! issue 4 has the figures).
//!
//! Assumptions of calib (none of the SPH codes nor [Li2019] gives an uncertainty):
//! - stencil: the optimum and, for each parameter, offsets -2, -1, +1, +2 steps of 5 % of its
//!   bound width (clamped into the bounds);
//! - local model, for each data point separately: r = c + g_a x_a + g_b x_b + q_a x_a^2 + q_b
//!   x_b^2 (x in steps; the quadratic terms are dropped where clamping leaves too few distinct
//!   offsets); J = (g_a, g_b) / step;
//! - the simulation's jitter variance is the local model's residual sum of squares over all
//!   data points divided by n (points - terms);
//! - residual variance s^2 = the largest of SSR / (n - 2) at the optimum, the jitter variance,
//!   and the square of one particle's mass (the simulated curve moves in steps of one
//!   particle, so a misfit below that is not information);
//! - local verdict: if the best-determined combination has a standard error of a quarter of the
//!   (mean) bound width or more, nothing is identifiable (no valley is traced);
//! - valley trace: stations at the optimum and 25 % of the mean bound width either side along
//!   the local weak direction (shortened by factors of 0.8 until the scan across lies inside
//!   the bounds; near a corner of the bounds, where no station of at least 2 steps allows
//!   that, the farthest with at least 3 of its 5 points inside); across each, offsets of -2..2 steps (the optimum itself left out of its own
//!   station); a least-squares parabola of the sum of squared residuals across, minimised;
//!   the identifiable combination is the direction of the restraint stress at the strain limit,
//!   gamma_f b - gamma_f^2 a (Eq. 12 for a particle whose restraint strain has reached its cap:
//!   where most of the flow's restraint is saturated, the curve depends on a and b only
//!   through it), unless the chord through the outer stations' minima is measurably off it
//!   (its normal more than 1.96 standard errors away, the standard error from the two minima's
//!   positions across, by the delta method on their parabolas); then the chord's normal is;
//!   either way its standard error is s / |J w|;
//! - "separately identifiable" means: the smoothed minimum at both outer stations exceeds the
//!   optimum station's by more than chi^2_1(95 %) s^2 plus twice the combined standard error
//!   of the two (the parabolas' scatter, at their mean leverage), and then, with the standard
//!   error along the valley from the curvature of the parabola through the three stations,
//!   |correlation| < 0.95 and the standard errors of a, b and along the valley below a quarter
//!   of the bound width; otherwise only the combination is (the covariance, standard errors and
//!   correlation reported are then the local model's);
//! - the profiles are slices (the other parameter held at its optimum), not re-optimised.

use super::objective::{Bounds, Evaluation, Objective};
use super::FitError;
use crate::sph::Real;
use serde::{Deserialize, Serialize};

mod local_model;
mod valley;

use local_model::*;
pub use local_model::{local_model, LocalModel};
use valley::*;

/// Finite-difference step, fraction of the bound width.
pub const STEP_FRACTION: Real = 0.05;
/// |correlation| at or above which a and b are not separately identifiable.
pub const MAX_CORRELATION: Real = 0.95;
/// A standard error below this fraction of the bound width counts as determined.
pub const MAX_SE_FRACTION: Real = 0.25;

/// Valley tracing: distance of the two valley stations from the optimum, fraction of the mean
/// bound width.
pub const VALLEY_REACH: Real = 0.25;
/// Valley tracing: offsets across the valley at each station, in steps of STEP_FRACTION of the
/// mean bound width.
const VALLEY_ACROSS: [Real; 5] = [-2.0, -1.0, 0.0, 1.0, 2.0];

/// The two-sided 95 % point of the standard normal.
const Z_95: Real = 1.96;
/// The 95 % point of chi-squared with one degree of freedom.
const CHI2_1_95: Real = 3.841;

/// What the data determine.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Identifiability {
    /// a and b separately.
    Both,
    /// Only the combination `combination` (a direction in (a, b)).
    Combination,
    /// Neither a nor any combination of them (the curve hardly depends on them).
    Neither,
}

/// A linear combination c = coef_a a + coef_b b (unit vector, coef_b >= 0).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Combination {
    pub coef_a: Real,
    pub coef_b: Real,
    /// Its value at the optimum, Pa.
    pub value_pa: Real,
    /// Its standard error, Pa.
    pub standard_error_pa: Real,
}

/// The cost along one parameter, the other held at its optimum.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Profile {
    pub parameter: String,
    pub values_pa: Vec<Real>,
    pub cost_kg: Vec<Real>,
}

/// The valley of the cost along the poorly determined direction of the local model, traced
/// where the local model finds a combination of a and b determined (see [`trace_valley`]).
/// The identifiable combination is taken normal to the chord through the stations' minima;
/// a and b count as separately identifiable only where the cost rises significantly at both
/// outer stations.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Valley {
    /// The stations' minima across the valley, Pa, in order along it.
    pub points_pa: Vec<[Real; 2]>,
    /// Their signed distance from the optimum along the local worst direction, Pa.
    pub along_pa: Vec<Real>,
    /// The smoothed minimum sum of squared residuals across the valley at each, kg^2.
    pub ssr_kg2: Vec<Real>,
    /// Its standard error from the parabola's scatter, kg^2 (None: no degree of freedom).
    pub ssr_se_kg2: Vec<Option<Real>>,
    /// The lowest cost simulated at each station, kg.
    pub lowest_cost_kg: Vec<Real>,
    /// Unit vector along the valley (the chord through the outer stations).
    pub direction: [Real; 2],
    /// The direction the local model alone gave (its best-determined combination).
    pub local_combination: [Real; 2],
    /// Angle between the local and the traced combination, degrees.
    pub local_error_deg: Real,
    /// Distance of the optimum station's minimum from the chord, Pa (the valley's bend).
    pub bend_pa: Option<Real>,
    /// Whether the cost rises significantly at both outer stations (a and b then separately
    /// determined, the standard error along the valley from its curvature).
    pub rises: bool,
    /// Standard error along the valley, Pa (only where it rises).
    pub standard_error_along_pa: Option<Real>,
    /// The direction of the restraint stress at the strain limit, gamma_f b - gamma_f^2 a
    /// (Eq. 12 for a particle whose restraint strain has reached its cap gamma_f), normalised.
    pub strain_limit_combination: [Real; 2],
    /// Angle from the chord's normal to it, degrees, and the standard error of the chord's
    /// angle (from the stations' minima), degrees (None: not measurable).
    pub strain_limit_angle_deg: Real,
    pub chord_angle_se_deg: Option<Real>,
    /// Whether the identifiable combination reported is the strain-limit one (the valley does
    /// not reject it at 95 %) rather than the chord's normal.
    pub uses_strain_limit: bool,
    /// Every point simulated across the valley, Pa, and its cost, kg.
    pub scan_pa: Vec<[Real; 2]>,
    pub scan_cost_kg: Vec<Real>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Uncertainty {
    /// d residual_i / d (a, b), kg/Pa, one row per data point.
    pub jacobian_kg_per_pa: Vec<[Real; 2]>,
    pub step_pa: [Real; 2],
    /// s, the residual standard deviation used, kg.
    pub residual_sd_kg: Real,
    /// What set s: "residuals at the optimum", "simulation jitter" or "one particle's mass".
    #[serde(default)]
    pub residual_sd_from: String,
    /// The simulation's jitter about the local model, kg (None: no degrees of freedom left).
    #[serde(default)]
    pub jitter_sd_kg: Option<Real>,
    /// Gauss-Newton covariance of (a, b), Pa^2 (None: J^T J singular).
    pub covariance_pa2: Option<[[Real; 2]; 2]>,
    pub standard_error_a_pa: Option<Real>,
    pub standard_error_b_pa: Option<Real>,
    pub correlation: Option<Real>,
    /// Eigenvalues of J^T J, kg^2/Pa^2, largest first.
    pub eigenvalues: [Real; 2],
    /// The best-determined combination (leading eigenvector of J^T J).
    pub best_combination: Combination,
    /// The worst-determined one (the other eigenvector); its SE is None when J^T J is singular.
    pub worst_direction: [Real; 2],
    pub identifiable: Identifiability,
    /// The traced valley (only where just a combination is identifiable).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub valley: Option<Valley>,
    /// One sentence saying what the data determine.
    pub verdict: String,
    pub profiles: Vec<Profile>,
}

/// Points (physical a, b) needed for the Jacobian and profiles around `p`, in a fixed order:
/// for each parameter, offsets -2, -1, +1, +2 steps (clamped into the bounds).
fn stencil(p: [Real; 2], b: &Bounds) -> ([Real; 2], Vec<[Real; 2]>) {
    let width = [b.a_pa.1 - b.a_pa.0, b.b_pa.1 - b.b_pa.0];
    let lo = [b.a_pa.0, b.b_pa.0];
    let hi = [b.a_pa.1, b.b_pa.1];
    let step = [STEP_FRACTION * width[0], STEP_FRACTION * width[1]];
    let mut pts = Vec::new();
    for j in 0..2 {
        for k in [-2.0, -1.0, 1.0, 2.0] {
            let mut q = p;
            q[j] = (p[j] + k * step[j]).clamp(lo[j], hi[j]);
            pts.push(q);
        }
    }
    (step, pts)
}

/// The uncertainty of the optimum `p` (physical a, b) of `obj`.
pub fn analyse(obj: &Objective<'_>, p: [Real; 2]) -> Result<Uncertainty, FitError> {
    let (step, pts) = stencil(p, &obj.bounds);
    let mut all = vec![p];
    all.extend_from_slice(&pts);
    let evals = obj.simulate_batch(&all)?;
    let res = stencil_residuals(obj, &evals)?;
    let costs: Vec<Real> = res.iter().map(|r| Objective::rms(r)).collect();
    // the local model, in steps
    let offsets: Vec<[Real; 2]> = all
        .iter()
        .map(|q| [(q[0] - p[0]) / step[0], (q[1] - p[1]) / step[1]])
        .collect();
    let local = local_model(&offsets, &res)?;
    let jac: Vec<[Real; 2]> = local
        .slope_per_step
        .iter()
        .map(|g| [g[0] / step[0], g[1] / step[1]])
        .collect();
    let jtj = normal_matrix(&jac);
    let (s2, s2_from) = residual_variance(&res[0], &evals[0], local.jitter_var);
    let (p_, q_, r_) = (jtj[0][0], jtj[0][1], jtj[1][1]);
    let ((l1, l2), v1) = eigen((p_, q_, r_));
    let v2 = [-v1[1], v1[0]];
    let b = &obj.bounds;
    let width = [b.a_pa.1 - b.a_pa.0, b.b_pa.1 - b.b_pa.0];
    let (mut est, se_c) = local_estimate((p_, q_, r_), s2, l1, width);
    // where a combination is determined, the valley decides its direction and whether the
    // other is determined too
    let stations = match est.identifiable {
        Identifiability::Neither => None,
        _ => trace_valley(obj, p, v1)?,
    };
    let valley = stations.map(|st| summarise(obj, st, v1, s2));
    let comb = combination(
        valley.as_ref(),
        (p_, q_, r_),
        s2,
        p,
        (v1, se_c),
        width,
        &mut est,
    );
    let Estimate {
        cov,
        se_a,
        se_b,
        corr,
        identifiable,
    } = est;
    let valley = valley.map(|(_, v)| v);
    let g = obj.base.mix.mix.restraint.strain_limit;
    let verdict = verdict(
        identifiable,
        p,
        (se_a, se_b, corr),
        &comb,
        valley.as_ref(),
        v1,
        se_c,
        g,
    );
    Ok(Uncertainty {
        jacobian_kg_per_pa: jac,
        step_pa: step,
        residual_sd_kg: s2.sqrt(),
        residual_sd_from: s2_from.to_string(),
        jitter_sd_kg: local.jitter_var.map(Real::sqrt),
        covariance_pa2: cov,
        standard_error_a_pa: se_a,
        standard_error_b_pa: se_b,
        correlation: corr,
        eigenvalues: [l1, l2],
        best_combination: comb,
        worst_direction: v2,
        identifiable,
        valley,
        verdict,
        profiles: profiles(&all, &costs),
    })
}

/// The residuals at each stencil point; a diverged one is an error.
fn stencil_residuals(
    obj: &Objective<'_>,
    evals: &[Evaluation],
) -> Result<Vec<Vec<Real>>, FitError> {
    let mut res = Vec::with_capacity(evals.len());
    for e in evals {
        match &e.outcome {
            Some(o) => res.push(obj.residuals(o)),
            None => {
                return Err(FitError::Uncertainty(format!(
                    "the simulation at a = {} Pa, b = {} Pa diverged",
                    e.a_pa, e.b_pa
                )))
            }
        }
    }
    Ok(res)
}

/// J^T J, fixed-order sums.
fn normal_matrix(jac: &[[Real; 2]]) -> [[Real; 2]; 2] {
    let mut jtj = [[0.0; 2]; 2];
    for row in jac {
        for (a, ra) in row.iter().enumerate() {
            for (b, rb) in row.iter().enumerate() {
                jtj[a][b] += ra * rb;
            }
        }
    }
    jtj
}

/// The residual variance, kg^2, and where it comes from: the largest of the residuals at the
/// optimum (`r0`, `e0`), the simulation jitter and one particle's mass.
fn residual_variance(
    r0: &[Real],
    e0: &Evaluation,
    jitter_var: Option<Real>,
) -> (Real, &'static str) {
    let n = r0.len();
    let ssr: Real = r0.iter().map(|x| x * x).sum();
    let particle_mass = e0
        .outcome
        .as_ref()
        .map(|o| o.fill_mass_kg / o.fluid_particles.max(1) as Real)
        .unwrap_or(0.0);
    let dof = (n as Real - 2.0).max(1.0);
    let candidates = [
        (ssr / dof, "residuals at the optimum"),
        (jitter_var.unwrap_or(0.0), "simulation jitter"),
        (particle_mass * particle_mass, "one particle's mass"),
    ];
    candidates.iter().copied().fold(
        (0.0, candidates[2].1),
        |acc, c| if c.0 > acc.0 { c } else { acc },
    )
}

/// Eigen-decomposition of the symmetric 2x2 J^T J = (p_, q_; q_, r_): the eigenvalues (largest
/// first) and the canonical unit eigenvector of the largest.
fn eigen((p_, q_, r_): (Real, Real, Real)) -> ((Real, Real), [Real; 2]) {
    let mean = 0.5 * (p_ + r_);
    let disc = (0.25 * (p_ - r_).powi(2) + q_ * q_).sqrt();
    let (l1, l2) = (mean + disc, (mean - disc).max(0.0));
    let v1 = if q_.abs() > 1e-300 {
        normalise([l1 - r_, q_])
    } else if p_ >= r_ {
        [1.0, 0.0]
    } else {
        [0.0, 1.0]
    };
    ((l1, l2), canonical(v1))
}

/// The local model's estimate: covariance s2 (J^T J)^-1 (None where singular), standard
/// errors, correlation and what they determine; with the standard error along the eigenvector
/// of the largest eigenvalue `l1`.
fn local_estimate(
    (p_, q_, r_): (Real, Real, Real),
    s2: Real,
    l1: Real,
    width: [Real; 2],
) -> (Estimate, Real) {
    let det = p_ * r_ - q_ * q_;
    let singular = !(det > 1e-12 * (p_ * r_).max(1e-300));
    let cov = (!singular).then(|| {
        [
            [s2 * r_ / det, -s2 * q_ / det],
            [-s2 * q_ / det, s2 * p_ / det],
        ]
    });
    let se_a = cov.map(|c| c[0][0].sqrt());
    let se_b = cov.map(|c| c[1][1].sqrt());
    let corr = cov.map(|c| c[0][1] / (c[0][0] * c[1][1]).sqrt());
    let se_c = if l1 > 0.0 {
        (s2 / l1).sqrt()
    } else {
        Real::INFINITY
    };
    let both = matches!((se_a, se_b, corr), (Some(sa), Some(sb), Some(c))
        if c.abs() < MAX_CORRELATION
            && sa < MAX_SE_FRACTION * width[0]
            && sb < MAX_SE_FRACTION * width[1]);
    let identifiable = if both {
        Identifiability::Both
    } else if se_c < MAX_SE_FRACTION * 0.5 * (width[0] + width[1]) {
        Identifiability::Combination
    } else {
        Identifiability::Neither
    };
    let est = Estimate {
        cov,
        se_a,
        se_b,
        corr,
        identifiable,
    };
    (est, se_c)
}

/// The cost along each parameter through the optimum: the stencil's -2, -1, 0, +1, +2 steps.
fn profiles(all: &[[Real; 2]], costs: &[Real]) -> Vec<Profile> {
    let mut profiles = Vec::new();
    for (j, name) in ["a", "b"].iter().enumerate() {
        let idx = [1 + 4 * j, 1 + 4 * j + 1, 0, 1 + 4 * j + 2, 1 + 4 * j + 3];
        profiles.push(Profile {
            parameter: name.to_string(),
            values_pa: idx.iter().map(|&k| all[k][j]).collect(),
            cost_kg: idx.iter().map(|&k| costs[k]).collect(),
        });
    }
    profiles
}

/// The verdict: which of a, b and their combinations the data determine, in words.
#[allow(clippy::too_many_arguments)]
fn verdict(
    identifiable: Identifiability,
    p: [Real; 2],
    (se_a, se_b, corr): (Option<Real>, Option<Real>, Option<Real>),
    comb: &Combination,
    valley: Option<&Valley>,
    v1: [Real; 2],
    se_c: Real,
    g: Real,
) -> String {
    match identifiable {
        Identifiability::Both => format!(
            "a and b are separately identifiable: a = {:.0} +- {:.0} Pa, b = {:.0} +- {:.0} Pa \
         (correlation {:.2})",
            p[0],
            se_a.unwrap_or(0.0),
            p[1],
            se_b.unwrap_or(0.0),
            corr.unwrap_or(0.0)
        ),
        Identifiability::Combination => {
            format!(
        "a and b are not separately identifiable{}; only the combination {:.3} a + {:.3} b = \
         {:.0} +- {:.0} Pa is",
        match corr {
            Some(c) => format!(" (correlation {c:.2})"),
            None => " (J^T J singular)".into(),
        },
        comb.coef_a,
        comb.coef_b,
        comb.value_pa,
        comb.standard_error_pa
    ) + &valley.map_or_else(String::new, |v| {
                let (f, l) = (v.points_pa[0], v.points_pa[v.points_pa.len() - 1]);
                format!(
            " (normal to the cost's valley, traced over {:.0} Pa, along which the lowest cost \
             simulated stays within {:.4}-{:.4} kg)",
            ((l[0] - f[0]).powi(2) + (l[1] - f[1]).powi(2)).sqrt(),
            v.lowest_cost_kg.iter().copied().fold(Real::INFINITY, Real::min),
            v.lowest_cost_kg.iter().copied().fold(0.0, Real::max)
        ) + &if v.uses_strain_limit {
                    format!(
                "; it is the restraint stress at the strain limit, {g:.3} b - {:.4} a = {:.0} \
                 +- {:.0} Pa, whose direction the valley does not reject ({:.1} deg off its \
                 chord, SE {})",
                g * g,
                comb.value_pa / (g * g * g * g + g * g).sqrt().recip(),
                comb.standard_error_pa * (g * g * g * g + g * g).sqrt(),
                v.strain_limit_angle_deg.abs(),
                v.chord_angle_se_deg
                    .map_or_else(|| "not measurable".into(), |e| format!("{e:.1} deg"))
            )
                } else {
                    format!(
                        "; the valley rejects the direction of the restraint stress at the strain \
                 limit ({:.1} deg off its chord, SE {:.1} deg)",
                        v.strain_limit_angle_deg.abs(),
                        v.chord_angle_se_deg.unwrap_or(0.0)
                    )
                }
            })
        }
        Identifiability::Neither => format!(
            "neither a nor b nor any combination of them is determined by the data (the best \
         combination {:.3} a + {:.3} b has a standard error of {:.0} Pa)",
            v1[0], v1[1], se_c
        ),
    }
}

/// The standard errors and what the data determine, as the local model gives them and the
/// valley revises them.
struct Estimate {
    cov: Option<[[Real; 2]; 2]>,
    se_a: Option<Real>,
    se_b: Option<Real>,
    corr: Option<Real>,
    identifiable: Identifiability,
}

/// The determined combination: normal to the valley (whose frame's covariance replaces the
/// local one in `est` where the valley gives a standard error along it), else the local weak
/// direction `v1` (standard error `se_c`); `jtj` = (J^T J)_aa, _ab, _bb.
fn combination(
    valley: Option<&([Real; 2], Valley)>,
    (p_, q_, r_): (Real, Real, Real),
    s2: Real,
    p: [Real; 2],
    (v1, se_c): ([Real; 2], Real),
    width: [Real; 2],
    est: &mut Estimate,
) -> Combination {
    match valley {
        Some((w, v)) => {
            let jw2 = w[0] * w[0] * p_ + 2.0 * w[0] * w[1] * q_ + w[1] * w[1] * r_;
            let se_w = if jw2 > 0.0 {
                (s2 / jw2).sqrt()
            } else {
                Real::INFINITY
            };
            // the covariance of the valley frame
            match v.standard_error_along_pa {
                Some(se_u) if se_w.is_finite() => {
                    let u = [-w[1], w[0]];
                    let c = [
                        [
                            se_w * se_w * w[0] * w[0] + se_u * se_u * u[0] * u[0],
                            se_w * se_w * w[0] * w[1] + se_u * se_u * u[0] * u[1],
                        ],
                        [
                            se_w * se_w * w[0] * w[1] + se_u * se_u * u[0] * u[1],
                            se_w * se_w * w[1] * w[1] + se_u * se_u * u[1] * u[1],
                        ],
                    ];
                    est.cov = Some(c);
                    est.se_a = Some(c[0][0].sqrt());
                    est.se_b = Some(c[1][1].sqrt());
                    est.corr = Some(c[0][1] / (c[0][0] * c[1][1]).sqrt());
                }
                _ => {}
            }
            let both = matches!((v.standard_error_along_pa, est.se_a, est.se_b, est.corr),
            (Some(su), Some(sa), Some(sb), Some(c))
            if su < MAX_SE_FRACTION * 0.5 * (width[0] + width[1])
                && c.abs() < MAX_CORRELATION
                && sa < MAX_SE_FRACTION * width[0]
                && sb < MAX_SE_FRACTION * width[1]);
            est.identifiable = if both {
                Identifiability::Both
            } else {
                Identifiability::Combination
            };
            Combination {
                coef_a: w[0],
                coef_b: w[1],
                value_pa: w[0] * p[0] + w[1] * p[1],
                standard_error_pa: se_w,
            }
        }
        None => Combination {
            coef_a: v1[0],
            coef_b: v1[1],
            value_pa: v1[0] * p[0] + v1[1] * p[1],
            standard_error_pa: se_c,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stencil_stays_in_bounds() {
        let b = Bounds::default();
        let (step, pts) = stencil([0.0, 1500.0], &b);
        assert_eq!(step, [150.0, 150.0]);
        assert!(pts.iter().all(|&q| b.contains(q)));
        assert_eq!(pts[0], [0.0, 1500.0]);
        assert_eq!(pts[3], [300.0, 1500.0]);
    }
}
