//! Discretisation uncertainty of one quantity from a ladder of particle spacings: observed
//! order of convergence, Richardson extrapolation and the fine-grid convergence index (GCI),
//! following the five-step procedure of [Celik2008] (after [Roache1998]), with the labels and
//! fallbacks below where the procedure does not apply.
//!
//! # References
//! - [Celik2008] Celik, Ghia, Roache, Freitas, Coleman, Raad: Procedure for estimation and
//!   reporting of uncertainty due to discretization in CFD applications, J. Fluids Eng. 130
//!   (2008) 078001 (ASME V&V 20).
//! - [Roache1998] Roache, Verification and Validation in Computational Science and
//!   Engineering, Hermosa (1998).
//!
//! # The rules (what [`analyse`] does)
//! Spacings h1 < h2 < h3 are the three finest of the ladder (phi1 the finest value),
//! r21 = h2/h1, r32 = h3/h2, eps21 = phi2 - phi1, eps32 = phi3 - phi2 (Eq. 3 [Celik2008]).
//! The noise level is `max(floor, 1e-3 max|phi|)`; the floor is the caller's (one particle's
//! mass or count at the coarsest spacing, say).
//! - **within noise**: the ladder's range (max - min) is at or below the noise level. Estimate
//!   the finest value, uncertainty 1.25 x noise.
//! - **two spacings**: estimate the finest value, uncertainty |phi2 - phi1|, no order.
//! - **converged**: eps32/eps21 > 0 and the observed order p (Eqs. 4 [Celik2008], solved for
//!   a signed p, so that differences growing under refinement give p <= 0) lies in
//!   [0.5, 4]. Estimate phi_ext21 = (r21^p phi1 - phi2)/(r21^p - 1) (Eq. 5), uncertainty
//!   GCI_fine21 = 1.25 |eps21| / (r21^p - 1) (Eq. 7, absolute).
//! - **oscillatory** (eps32/eps21 < 0), **divergent** (p <= 0), **order out of range**
//!   (p outside [0.5, 4]: an extrapolation with p > 4 is overconfident, one with p < 0.5 is far
//!   out), **indeterminate** (one difference exactly zero, the other not): p is reported where
//!   it exists, but no extrapolation is made: estimate the finest value, uncertainty
//!   1.25 x (max - min) over the ladder.
//!
//! The spread (max - min) / (2 |mid|), mid = (max + min)/2, is reported for every quantity:
//! the largest relative distance of a value from the midpoint of the ladder's values.

use crate::sph::Real;
use serde::{Deserialize, Serialize};

/// The factor of safety of the GCI with three or more spacings ([Celik2008], [Roache1998]).
pub const SAFETY_FACTOR: Real = 1.25;
/// Observed orders accepted for an extrapolation.
pub const ORDER_RANGE: (Real, Real) = (0.5, 4.0);
/// Relative noise level: differences below 1e-3 of the largest |value| are noise.
pub const RELATIVE_NOISE: Real = 1e-3;

/// What the ladder says about a quantity.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Monotone, observed order within [`ORDER_RANGE`]: Richardson estimate and GCI.
    Converged,
    /// The values differ by no more than the noise level.
    WithinNoise,
    /// The differences change sign under refinement.
    Oscillatory,
    /// Monotone, but the differences do not shrink under refinement (p <= 0).
    Divergent,
    /// Monotone with an observed order outside [`ORDER_RANGE`].
    OrderOutOfRange,
    /// One difference exactly zero, the other not: no order.
    Indeterminate,
    /// Two spacings: the difference is the uncertainty, no order.
    TwoSpacings,
    /// Fewer than two values.
    TooFew,
}

impl Verdict {
    /// A short label for tables.
    pub fn label(self) -> &'static str {
        match self {
            Verdict::Converged => "converged",
            Verdict::WithinNoise => "within noise",
            Verdict::Oscillatory => "oscillatory",
            Verdict::Divergent => "divergent",
            Verdict::OrderOutOfRange => "order out of range",
            Verdict::Indeterminate => "indeterminate",
            Verdict::TwoSpacings => "two spacings",
            Verdict::TooFew => "too few values",
        }
    }
}

/// The analysis of one quantity over the ladder.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Analysis {
    pub verdict: Verdict,
    /// The verdict and the rule applied, in words.
    pub explanation: String,
    /// Observed order p (three or more spacings, where it exists).
    pub order: Option<Real>,
    /// Refinement ratios h2/h1 and h3/h2 of the three finest spacings.
    pub r21: Option<Real>,
    pub r32: Option<Real>,
    /// Richardson extrapolated value phi_ext21 (converged only).
    pub richardson: Option<Real>,
    /// The estimate at dx -> 0: the Richardson value where converged, else the finest value.
    pub estimate: Option<Real>,
    /// Its uncertainty, in the quantity's unit: GCI_fine21 where converged, else the rule's
    /// fallback (see the module documentation).
    pub uncertainty: Option<Real>,
    /// GCI_fine21 relative to |phi1| (converged only).
    pub gci_fine_rel: Option<Real>,
    /// (max - min) / (2 |mid|) over the ladder's values (None when mid = 0).
    pub spread_rel: Option<Real>,
    /// The noise level used, in the quantity's unit.
    pub noise: Real,
}

/// ln((r21^p - s)/(r32^p - s)) (Eq. 4c [Celik2008]), with its limit at p = 0 for s = 1.
fn q_term(p: Real, r21: Real, r32: Real, s: Real) -> Real {
    if s > 0.0 {
        if p == 0.0 {
            return (r21.ln() / r32.ln()).ln();
        }
        // expm1 keeps the ratio accurate near p = 0 (0/0)
        ((p * r21.ln()).exp_m1() / (p * r32.ln()).exp_m1()).ln()
    } else {
        ((r21.powf(p) + 1.0) / (r32.powf(p) + 1.0)).ln()
    }
}

/// The signed observed order p from eps32/eps21 (Eqs. 4a-c [Celik2008]): solves
/// p ln r21 = ln|eps32/eps21| + q(p) by fixed-point iteration (Celik's, without the outer
/// absolute value, so that p <= 0 tells divergence), and by bisection (the equation's left
/// minus right side increases with p) where the iteration does not settle.
pub fn observed_order(r21: Real, r32: Real, eps21: Real, eps32: Real) -> Option<Real> {
    if !(r21 > 1.0 && r32 > 1.0) || eps21 == 0.0 || eps32 == 0.0 {
        return None;
    }
    let ratio = eps32 / eps21;
    if !ratio.is_finite() {
        return None;
    }
    let s = ratio.signum();
    let l = ratio.abs().ln();
    let lr = r21.ln();
    order_fixed_point(l, lr, r21, r32, s).or_else(|| order_bisection(l, lr, r21, r32, s))
}

fn order_fixed_point(l: Real, lr: Real, r21: Real, r32: Real, s: Real) -> Option<Real> {
    let mut p = l / lr;
    for _ in 0..500 {
        let next = (l + q_term(p, r21, r32, s)) / lr;
        if !next.is_finite() || next.abs() > 50.0 {
            return None;
        }
        if (next - p).abs() <= 1e-14 * next.abs().max(1.0) {
            return Some(next);
        }
        p = next;
    }
    None
}

fn order_bisection(l: Real, lr: Real, r21: Real, r32: Real, s: Real) -> Option<Real> {
    let g = |p: Real| p * lr - q_term(p, r21, r32, s) - l;
    let (mut lo, mut hi) = (-50.0, 50.0);
    if !(g(lo) < 0.0 && g(hi) > 0.0) {
        return None;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// The Richardson extrapolation phi_ext21 = (r21^p phi1 - phi2)/(r21^p - 1) (Eq. 5).
pub fn richardson(phi1: Real, phi2: Real, r21: Real, p: Real) -> Real {
    let rp = r21.powf(p);
    (rp * phi1 - phi2) / (rp - 1.0)
}

/// Analyses the values `points` = (dx, value) of one quantity; non-finite values are left
/// out, the order of `points` does not matter. `noise_floor` is the absolute noise level in
/// the quantity's unit (see the module documentation). The spacings must be distinct.
pub fn analyse(points: &[(Real, Real)], noise_floor: Real) -> Analysis {
    let mut pts: Vec<(Real, Real)> = points
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.0 > 0.0 && p.1.is_finite())
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0)); // finest first
    let max_abs = pts.iter().fold(0.0, |m: Real, p| m.max(p.1.abs()));
    let noise = noise_floor.max(0.0).max(RELATIVE_NOISE * max_abs);
    let mut a = Analysis {
        verdict: Verdict::TooFew,
        explanation: String::new(),
        order: None,
        r21: None,
        r32: None,
        richardson: None,
        estimate: pts.first().map(|p| p.1),
        uncertainty: None,
        gci_fine_rel: None,
        spread_rel: None,
        noise,
    };
    if pts.len() < 2 {
        a.explanation = format!("{} value(s): nothing to compare", pts.len());
        return a;
    }
    let lo = pts.iter().fold(Real::INFINITY, |m, p| m.min(p.1));
    let hi = pts.iter().fold(Real::NEG_INFINITY, |m, p| m.max(p.1));
    let mid = 0.5 * (lo + hi);
    a.spread_rel = (mid != 0.0).then(|| (hi - lo) / (2.0 * mid.abs()));
    let range = hi - lo;
    let phi1 = pts[0].1;
    if range <= noise {
        a.verdict = Verdict::WithinNoise;
        a.uncertainty = Some(SAFETY_FACTOR * noise);
        a.explanation = format!(
            "the values differ by {range:.3e}, not more than the noise level {noise:.3e}: \
             the finest value, +- 1.25 x noise"
        );
        return a;
    }
    if pts.len() == 2 {
        a.verdict = Verdict::TwoSpacings;
        a.uncertainty = Some((pts[1].1 - phi1).abs());
        a.explanation = "two spacings: the finest value, +- their difference, no order".into();
        return a;
    }
    three_spacings(&mut a, &pts, range);
    a
}

/// The three finest of `pts` (finest first; their values spread over `range`): the observed
/// order, and the Richardson estimate with GCI_fine21 where it applies, else the finest value
/// +- 1.25 x range.
fn three_spacings(a: &mut Analysis, pts: &[(Real, Real)], range: Real) {
    let (h1, h2, h3) = (pts[0].0, pts[1].0, pts[2].0);
    let (phi1, phi2, phi3) = (pts[0].1, pts[1].1, pts[2].1);
    let (r21, r32) = (h2 / h1, h3 / h2);
    a.r21 = Some(r21);
    a.r32 = Some(r32);
    let (eps21, eps32) = (phi2 - phi1, phi3 - phi2);
    a.order = observed_order(r21, r32, eps21, eps32);
    let p = match extrapolation_order(eps21, eps32, a.order) {
        Ok(p) => p,
        Err((v, why)) => {
            a.verdict = v;
            a.uncertainty = Some(SAFETY_FACTOR * range);
            a.explanation = format!("{why}: no extrapolation; the finest value, +- 1.25 x range");
            return;
        }
    };
    let rp = r21.powf(p);
    let ext = richardson(phi1, phi2, r21, p);
    let gci = SAFETY_FACTOR * eps21.abs() / (rp - 1.0);
    a.verdict = Verdict::Converged;
    a.richardson = Some(ext);
    a.estimate = Some(ext);
    a.uncertainty = Some(gci);
    a.gci_fine_rel = (phi1 != 0.0).then(|| gci / phi1.abs());
    a.explanation =
        format!("monotone, observed order p = {p:.2}: Richardson estimate +- GCI_fine21");
}

/// The observed order `order` where the differences eps21, eps32 allow an extrapolation with
/// it; else the verdict and why not.
fn extrapolation_order(
    eps21: Real,
    eps32: Real,
    order: Option<Real>,
) -> Result<Real, (Verdict, String)> {
    if eps21 == 0.0 || eps32 == 0.0 {
        return Err((
            Verdict::Indeterminate,
            format!("one difference is zero (eps21 = {eps21:.3e}, eps32 = {eps32:.3e})"),
        ));
    }
    let Some(p) = order else {
        return Err((
            Verdict::Indeterminate,
            "no observed order solves Eq. 4".into(),
        ));
    };
    if eps32 / eps21 < 0.0 {
        return Err((
            Verdict::Oscillatory,
            format!(
                "the differences change sign (eps32/eps21 = {:.3})",
                eps32 / eps21
            ),
        ));
    }
    if p <= 0.0 {
        return Err((
            Verdict::Divergent,
            format!("the differences do not shrink under refinement (p = {p:.2})"),
        ));
    }
    if !(ORDER_RANGE.0..=ORDER_RANGE.1).contains(&p) {
        return Err((
            Verdict::OrderOutOfRange,
            format!(
                "observed order p = {p:.2} outside [{}, {}]",
                ORDER_RANGE.0, ORDER_RANGE.1
            ),
        ));
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ladder(h: &[Real], f: impl Fn(Real) -> Real) -> Vec<(Real, Real)> {
        h.iter().map(|&x| (x, f(x))).collect()
    }

    /// q(h) = q0 + C h^p on ladders with non-constant refinement ratios: p and q0 come back
    /// to round-off, and the GCI is 1.25 |phi_ext - phi1| by construction.
    #[test]
    fn recovers_order_and_limit_of_analytic_sequences() {
        for h in [
            [0.01, 0.015, 0.02_f64],
            [0.01, 0.013, 0.02],
            [0.02, 0.025, 0.03],
            [0.01, 0.02, 0.025],
        ] {
            for p in [0.7, 1.0, 1.6, 2.0, 3.5] {
                // C (dx/h3)^p: differences well above the relative noise level
                for (q0, c) in [(3.0, 5.0), (17.2, -40.0), (-2.0, 1.0)] {
                    let c = c / h[2].powf(p);
                    let pts = ladder(&h, |x| q0 + c * x.powf(p));
                    let a = analyse(&pts, 0.0);
                    assert_eq!(a.verdict, Verdict::Converged, "{h:?} p {p}: {a:?}");
                    let got = a.order.unwrap();
                    assert!((got - p).abs() < 1e-9, "{h:?}: p {got} vs {p}");
                    let ext = a.richardson.unwrap();
                    assert!(
                        (ext - q0).abs() <= 1e-9 * q0.abs().max(c.abs() * h[0].powf(p)),
                        "{h:?} p {p}: q0 {ext} vs {q0}"
                    );
                    let phi1 = q0 + c * h[0].powf(p);
                    let gci = a.uncertainty.unwrap();
                    assert!((gci - 1.25 * (ext - phi1).abs()).abs() <= 1e-9 * gci);
                }
            }
        }
    }

    #[test]
    fn fixed_point_and_bisection_agree() {
        let (r21, r32) = (1.5, 1.0 / 0.75);
        for p in [0.3, 1.0, 2.5, -1.0] {
            let (h1, h2, h3) = (0.01, 0.01 * r21, 0.01 * r21 * r32);
            let f = |x: Real| 1.0 + x.powf(p);
            let (e21, e32) = (f(h2) - f(h1), f(h3) - f(h2));
            let l = (e32 / e21).abs().ln();
            let s = (e32 / e21).signum();
            let a = order_fixed_point(l, r21.ln(), r21, r32, s).unwrap();
            let b = order_bisection(l, r21.ln(), r21, r32, s).unwrap();
            assert!(
                (a - p).abs() < 1e-10 && (b - p).abs() < 1e-10,
                "{p}: {a} {b}"
            );
        }
    }

    #[test]
    fn order_of_more_than_three_spacings_uses_the_finest_three_in_any_order() {
        // a coarse outlier that would spoil the order is left out of p but counts in the spread
        let mut pts = ladder(&[0.015, 0.01, 0.02], |x| 5.0 + 100.0 * x * x);
        pts.push((0.04, 0.0));
        let a = analyse(&pts, 0.0);
        assert_eq!(a.verdict, Verdict::Converged);
        assert!((a.order.unwrap() - 2.0).abs() < 1e-9);
        assert!((a.richardson.unwrap() - 5.0).abs() < 1e-12);
        // values 0 to hi: (hi - 0) / (2 hi/2) = 1
        assert!((a.spread_rel.unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn oscillatory_ladder_is_labelled_and_gets_the_conservative_band() {
        let pts = [(0.02, 1.0), (0.015, 1.1), (0.01, 0.95)];
        let a = analyse(&pts, 0.0);
        assert_eq!(a.verdict, Verdict::Oscillatory, "{a:?}");
        assert_eq!(a.estimate, Some(0.95));
        assert!((a.uncertainty.unwrap() - 1.25 * 0.15).abs() < 1e-12);
        assert!(a.richardson.is_none());
        assert!(a.order.is_some(), "Eq. 4 with s = -1 has a solution");
    }

    #[test]
    fn divergent_ladder_has_a_negative_order() {
        // differences grow under refinement: q = 1 + 1e-3 / h
        let pts = ladder(&[0.01, 0.015, 0.02], |x| 1.0 + 1e-3 / x);
        let a = analyse(&pts, 0.0);
        assert_eq!(a.verdict, Verdict::Divergent, "{a:?}");
        assert!((a.order.unwrap() + 1.0).abs() < 1e-9);
        assert_eq!(a.estimate, Some(1.1));
    }

    #[test]
    fn too_high_an_order_is_not_extrapolated() {
        let pts = ladder(&[0.01, 0.015, 0.02], |x| 2.0 + 1e9 * x.powi(6));
        let a = analyse(&pts, 0.0);
        assert_eq!(a.verdict, Verdict::OrderOutOfRange);
        assert!((a.order.unwrap() - 6.0).abs() < 1e-8);
        assert!(a.richardson.is_none());
        let range = pts[2].1 - pts[0].1;
        assert!((a.uncertainty.unwrap() - 1.25 * range).abs() < 1e-9 * range);
    }

    #[test]
    fn constant_and_noisy_ladders_are_within_noise() {
        let a = analyse(&[(0.02, 4.0), (0.015, 4.0), (0.01, 4.0)], 0.0);
        assert_eq!(a.verdict, Verdict::WithinNoise);
        assert_eq!(a.spread_rel, Some(0.0));
        assert!((a.uncertainty.unwrap() - 1.25 * 4e-3).abs() < 1e-15);
        // differences of about a particle's mass (0.025 kg) under a floor of one particle
        let pts = [(0.02, 10.0), (0.015, 10.015), (0.01, 9.995)];
        let a = analyse(&pts, 0.025);
        assert_eq!(a.verdict, Verdict::WithinNoise, "{a:?}");
        assert_eq!(a.noise, 0.025);
        // the same differences with no floor: 1e-3 x 10.015 is below them, so oscillatory
        let a = analyse(&pts, 0.0);
        assert_eq!(a.verdict, Verdict::Oscillatory);
    }

    #[test]
    fn two_spacings_and_too_few() {
        let a = analyse(&[(0.02, 3.0), (0.01, 2.5)], 0.0);
        assert_eq!(a.verdict, Verdict::TwoSpacings);
        assert_eq!(
            (a.estimate, a.uncertainty, a.order),
            (Some(2.5), Some(0.5), None)
        );
        let a = analyse(&[(0.02, 3.0), (0.01, Real::NAN)], 0.0);
        assert_eq!(a.verdict, Verdict::TooFew);
        assert_eq!(a.estimate, Some(3.0));
        // one exact zero difference
        let a = analyse(&[(0.02, 3.0), (0.015, 2.0), (0.01, 2.0)], 0.0);
        assert_eq!(a.verdict, Verdict::Indeterminate);
    }

    #[test]
    fn spread_is_relative_to_the_midpoint() {
        let a = analyse(&[(0.02, 97.0), (0.015, 100.0), (0.01, 103.0)], 0.0);
        assert!((a.spread_rel.unwrap() - 0.03).abs() < 1e-12);
    }
}
