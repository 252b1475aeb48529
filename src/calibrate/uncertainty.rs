//! How well the data determine (a, b) at the optimum: a central finite-difference Jacobian of
//! the residuals, the Gauss-Newton covariance s^2 (J^T J)^-1, standard errors, their
//! correlation, the best-determined combination (the leading eigenvector of J^T J), and cost
//! slices along each parameter.
//!
//! Assumptions of calib (none of the SPH codes nor [Li2019] gives an uncertainty):
//! - residual variance s^2 = SSR / (n - 2), floored at the square of one particle's mass (the
//!   simulated curve moves in steps of one particle, so a misfit below that is not
//!   information);
//! - the finite-difference step is 5 % of each parameter's bound width (one-sided at a bound);
//! - "separately identifiable" means |correlation| < 0.95 and both standard errors below a
//!   quarter of the bound width; otherwise, if the best-determined combination has a standard
//!   error below a quarter of the (mean) bound width, only that combination is identifiable;
//!   otherwise neither.
//! - the profiles are slices (the other parameter held at its optimum), not re-optimised.

use super::objective::{Bounds, Objective};
use super::FitError;
use crate::sph::Real;
use serde::{Deserialize, Serialize};

/// Finite-difference step, fraction of the bound width.
pub const STEP_FRACTION: Real = 0.05;
/// |correlation| at or above which a and b are not separately identifiable.
pub const MAX_CORRELATION: Real = 0.95;
/// A standard error below this fraction of the bound width counts as determined.
pub const MAX_SE_FRACTION: Real = 0.25;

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

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Uncertainty {
    /// d residual_i / d (a, b), kg/Pa, one row per data point.
    pub jacobian_kg_per_pa: Vec<[Real; 2]>,
    pub step_pa: [Real; 2],
    /// s, the residual standard deviation used, kg.
    pub residual_sd_kg: Real,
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
    let mut res = Vec::with_capacity(evals.len());
    for e in &evals {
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
    let costs: Vec<Real> = res.iter().map(|r| Objective::rms(r)).collect();
    let r0 = &res[0];
    let n = r0.len();
    // Jacobian: central differences over the +-1 step points (one-sided where clamped)
    let mut jac = vec![[0.0; 2]; n];
    for j in 0..2 {
        let (im, ip) = (1 + 4 * j + 1, 1 + 4 * j + 2);
        let (qm, qp) = (all[im][j], all[ip][j]);
        let (rm, rp, hm) = if qp > qm {
            (&res[im], &res[ip], qp - qm)
        } else {
            (r0, r0, 1.0)
        };
        for i in 0..n {
            jac[i][j] = (rp[i] - rm[i]) / hm;
        }
    }
    // J^T J, fixed-order sums
    let mut jtj = [[0.0; 2]; 2];
    for row in &jac {
        for (a, ra) in row.iter().enumerate() {
            for (b, rb) in row.iter().enumerate() {
                jtj[a][b] += ra * rb;
            }
        }
    }
    let ssr: Real = r0.iter().map(|x| x * x).sum();
    let particle_mass = evals[0]
        .outcome
        .as_ref()
        .map(|o| o.fill_mass_kg / o.fluid_particles.max(1) as Real)
        .unwrap_or(0.0);
    let dof = (n as Real - 2.0).max(1.0);
    let s2 = (ssr / dof).max(particle_mass * particle_mass);
    // eigen-decomposition of the symmetric 2x2 J^T J
    let (p_, q_, r_) = (jtj[0][0], jtj[0][1], jtj[1][1]);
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
    let v1 = if v1[1] < 0.0 || (v1[1] == 0.0 && v1[0] < 0.0) {
        [-v1[0], -v1[1]]
    } else {
        v1
    };
    let v2 = [-v1[1], v1[0]];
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
    let b = &obj.bounds;
    let width = [b.a_pa.1 - b.a_pa.0, b.b_pa.1 - b.b_pa.0];
    let comb = Combination {
        coef_a: v1[0],
        coef_b: v1[1],
        value_pa: v1[0] * p[0] + v1[1] * p[1],
        standard_error_pa: se_c,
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
    let verdict = match identifiable {
        Identifiability::Both => format!(
            "a and b are separately identifiable: a = {:.0} +- {:.0} Pa, b = {:.0} +- {:.0} Pa \
             (correlation {:.2})",
            p[0],
            se_a.unwrap_or(0.0),
            p[1],
            se_b.unwrap_or(0.0),
            corr.unwrap_or(0.0)
        ),
        Identifiability::Combination => format!(
            "a and b are not separately identifiable{}; only the combination {:.3} a + {:.3} b = \
             {:.0} +- {:.0} Pa is",
            match corr {
                Some(c) => format!(" (correlation {c:.2})"),
                None => " (J^T J singular)".into(),
            },
            v1[0],
            v1[1],
            comb.value_pa,
            se_c
        ),
        Identifiability::Neither => format!(
            "neither a nor b nor any combination of them is determined by the data (the best \
             combination {:.3} a + {:.3} b has a standard error of {:.0} Pa)",
            v1[0], v1[1], se_c
        ),
    };
    let mut profiles = Vec::new();
    for (j, name) in ["a", "b"].iter().enumerate() {
        let idx = [1 + 4 * j, 1 + 4 * j + 1, 0, 1 + 4 * j + 2, 1 + 4 * j + 3];
        profiles.push(Profile {
            parameter: name.to_string(),
            values_pa: idx.iter().map(|&k| all[k][j]).collect(),
            cost_kg: idx.iter().map(|&k| costs[k]).collect(),
        });
    }
    Ok(Uncertainty {
        jacobian_kg_per_pa: jac,
        step_pa: step,
        residual_sd_kg: s2.sqrt(),
        covariance_pa2: cov,
        standard_error_a_pa: se_a,
        standard_error_b_pa: se_b,
        correlation: corr,
        eigenvalues: [l1, l2],
        best_combination: comb,
        worst_direction: v2,
        identifiable,
        verdict,
        profiles,
    })
}

fn normalise(v: [Real; 2]) -> [Real; 2] {
    let n = (v[0] * v[0] + v[1] * v[1]).sqrt();
    [v[0] / n, v[1] / n]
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
