//! The coordinates of a multilevel fit: d_sigma = gamma_f b - gamma_f^2 a and the vertex
//! v = b / (2 a gamma_f) of Eq. 12's parabola [Li2019], to and from (a, b), and the interval of
//! d_sigma that the box bounds of a and b allow at a vertex.

use crate::calibrate::objective::Bounds;
use crate::sph::Real;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::objective::Bounds;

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
}
