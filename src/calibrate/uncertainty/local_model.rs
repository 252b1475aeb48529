//! The local model of the residuals round the optimum: slopes (the Jacobian) and curvature from
//! a stencil of simulations, and from its lack of fit the simulation's jitter.

use super::*;

/// The local model of the residuals round the optimum (see the module notes).
#[derive(Clone, Debug)]
pub struct LocalModel {
    /// d r_i / d x (per step of each parameter), one row per data point.
    pub slope_per_step: Vec<[Real; 2]>,
    /// Jitter variance, kg^2 (None: as many terms as distinct stencil points).
    pub jitter_var: Option<Real>,
    /// Terms of the model (3: linear, 5: with the quadratic terms).
    pub terms: usize,
}

/// Fits r_i = c + g . x (+ q . x^2) by least squares over the stencil: `offsets[k]` (in steps)
/// and `residuals[k][i]`, for each data point i. Fixed-order sums; deterministic.
pub fn local_model(offsets: &[[Real; 2]], residuals: &[Vec<Real>]) -> Result<LocalModel, FitError> {
    let n = residuals.first().map_or(0, |r| r.len());
    // a point clamped onto another is the same simulation: count it once
    let mut pts: Vec<([Real; 2], &Vec<Real>)> = Vec::new();
    for (x, r) in offsets.iter().zip(residuals) {
        if !pts.iter().any(|(y, _)| y[0] == x[0] && y[1] == x[1]) {
            pts.push((*x, r));
        }
    }
    let (offsets, residuals): (Vec<[Real; 2]>, Vec<&Vec<Real>>) = pts.into_iter().unzip();
    for terms in [5usize, 3] {
        let row = |x: &[Real; 2]| -> Vec<Real> {
            let mut v = vec![1.0, x[0], x[1]];
            if terms == 5 {
                v.extend([x[0] * x[0], x[1] * x[1]]);
            }
            v
        };
        if offsets.len() < terms {
            continue;
        }
        let rows: Vec<Vec<Real>> = offsets.iter().map(row).collect();
        let mut nm = vec![vec![0.0; terms]; terms];
        for r in &rows {
            for a in 0..terms {
                for b in 0..terms {
                    nm[a][b] += r[a] * r[b];
                }
            }
        }
        let Some(chol) = cholesky(&nm) else { continue };
        let mut slope = Vec::with_capacity(n);
        let mut lof = 0.0;
        for i in 0..n {
            let mut rhs = vec![0.0; terms];
            for (r, res) in rows.iter().zip(&residuals) {
                for a in 0..terms {
                    rhs[a] += r[a] * res[i];
                }
            }
            let beta = cholesky_solve(&chol, &rhs);
            slope.push([beta[1], beta[2]]);
            for (r, res) in rows.iter().zip(&residuals) {
                let fit: Real = r.iter().zip(&beta).map(|(x, b)| x * b).sum();
                lof += (res[i] - fit).powi(2);
            }
        }
        let dof = rows.len().saturating_sub(terms);
        return Ok(LocalModel {
            slope_per_step: slope,
            jitter_var: (dof > 0 && n > 0).then(|| lof / (n * dof) as Real),
            terms,
        });
    }
    Err(FitError::Uncertainty(
        "the stencil round the optimum has too few distinct points for a local model".into(),
    ))
}

/// Cholesky factor L (lower) of a symmetric matrix; None unless clearly positive definite.
pub(super) fn cholesky(m: &[Vec<Real>]) -> Option<Vec<Vec<Real>>> {
    let k = m.len();
    let scale = (0..k).map(|i| m[i][i]).fold(0.0, Real::max);
    let mut l = vec![vec![0.0; k]; k];
    for i in 0..k {
        for j in 0..=i {
            let s = m[i][j] - (0..j).map(|p| l[i][p] * l[j][p]).sum::<Real>();
            if i == j {
                if !(s > 1e-9 * scale) {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    Some(l)
}

pub(super) fn cholesky_solve(l: &[Vec<Real>], b: &[Real]) -> Vec<Real> {
    let k = l.len();
    let mut y = vec![0.0; k];
    for i in 0..k {
        let s = b[i] - (0..i).map(|p| l[i][p] * y[p]).sum::<Real>();
        y[i] = s / l[i][i];
    }
    let mut x = vec![0.0; k];
    for i in (0..k).rev() {
        let s = y[i] - (i + 1..k).map(|p| l[p][i] * x[p]).sum::<Real>();
        x[i] = s / l[i][i];
    }
    x
}

/// The sign of a direction that reports it: coef_b >= 0 (coef_a > 0 where coef_b = 0).
pub(super) fn canonical(v: [Real; 2]) -> [Real; 2] {
    if v[1] < 0.0 || (v[1] == 0.0 && v[0] < 0.0) {
        [-v[0], -v[1]]
    } else {
        v
    }
}

pub(super) fn normalise(v: [Real; 2]) -> [Real; 2] {
    let n = (v[0] * v[0] + v[1] * v[1]).sqrt();
    [v[0] / n, v[1] / n]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic pseudo-random numbers, uniform in [-sqrt(3), sqrt(3)) (unit variance).
    fn jitter(seed: &mut u64) -> Real {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as Real / (1u64 << 53) as Real * 2.0 - 1.0) * 3.0_f64.sqrt()
    }

    fn synthetic(offsets: &[[Real; 2]], n: usize, sigma: Real) -> (Vec<Vec<Real>>, Vec<[Real; 2]>) {
        let slopes: Vec<[Real; 2]> = (0..n)
            .map(|i| [0.01 * i as Real, -0.02 + 0.003 * i as Real])
            .collect();
        let mut seed = 7;
        let res = offsets
            .iter()
            .map(|x| {
                (0..n)
                    .map(|i| {
                        0.1 + slopes[i][0] * x[0]
                            + slopes[i][1] * x[1]
                            + 0.004 * x[0] * x[0]
                            + sigma * jitter(&mut seed)
                    })
                    .collect()
            })
            .collect();
        (res, slopes)
    }

    fn full_stencil() -> Vec<[Real; 2]> {
        let mut v = vec![[0.0, 0.0]];
        for j in 0..2 {
            for k in [-2.0, -1.0, 1.0, 2.0] {
                let mut x = [0.0, 0.0];
                x[j] = k;
                v.push(x);
            }
        }
        v
    }

    #[test]
    fn local_model_is_exact_without_jitter() {
        let off = full_stencil();
        let (res, slopes) = synthetic(&off, 20, 0.0);
        let m = local_model(&off, &res).unwrap();
        assert_eq!(m.terms, 5);
        for (g, s) in m.slope_per_step.iter().zip(&slopes) {
            assert!((g[0] - s[0]).abs() < 1e-12 && (g[1] - s[1]).abs() < 1e-12);
        }
        assert!(m.jitter_var.unwrap() < 1e-24);
    }

    #[test]
    fn local_model_measures_the_jitter() {
        // 400 data points x 4 degrees of freedom: the variance estimate has a relative standard
        // error of sqrt(2 / 1600) = 3.5 %; 15 % is over 4 of them
        let off = full_stencil();
        let sigma = 0.02;
        let (res, slopes) = synthetic(&off, 400, sigma);
        let m = local_model(&off, &res).unwrap();
        let sd = m.jitter_var.unwrap().sqrt();
        assert!(
            (sd / sigma - 1.0).abs() < 0.15,
            "jitter sd {sd}, true {sigma}"
        );
        // slopes: each has a standard error of sigma / sqrt(10) per step; their RMS error too
        let rms = (m
            .slope_per_step
            .iter()
            .zip(&slopes)
            .map(|(g, s)| (g[0] - s[0]).powi(2) + (g[1] - s[1]).powi(2))
            .sum::<Real>()
            / 800.0)
            .sqrt();
        let expected = sigma / 10.0_f64.sqrt();
        assert!(
            (rms / expected - 1.0).abs() < 0.15,
            "slope error {rms}, expected {expected}"
        );
    }

    #[test]
    fn local_model_at_a_bound_counts_clamped_points_once() {
        // at the lower bound of a: the -1 and -2 offsets clamp onto the optimum
        let mut off = full_stencil();
        off[1][0] = 0.0;
        off[2][0] = 0.0;
        let (res, slopes) = synthetic(&off, 20, 0.0);
        let m = local_model(&off, &res).unwrap();
        // 7 distinct points: a has offsets 0, 1, 2 only, the quadratic in a still fits exactly
        assert_eq!(m.terms, 5);
        for (g, s) in m.slope_per_step.iter().zip(&slopes) {
            assert!((g[0] - s[0]).abs() < 1e-10 && (g[1] - s[1]).abs() < 1e-10);
        }
        assert!(m.jitter_var.unwrap() < 1e-20);
        // too few points for any model
        assert!(local_model(&off[..2], &res[..2]).is_err());
    }
}
