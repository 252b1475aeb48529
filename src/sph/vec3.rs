//! A small 3-vector of [`Real`]; the only linear algebra the solver needs besides 3x3 blocks.

use super::Real;
use std::ops::{Add, AddAssign, Div, Index, IndexMut, Mul, Neg, Sub, SubAssign};

/// A 3D vector (position in m, velocity in m/s, ... as the field's doc says).
/// `repr(transparent)`: laid out as `[Real; 3]` (the AVX2 pair sum of `viscosity::lanes`
/// reads a `&[Vec3]` as `3 n` reals).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(transparent)]
pub struct Vec3(pub [Real; 3]);

impl Vec3 {
    pub const ZERO: Vec3 = Vec3([0.0; 3]);
    #[inline(always)]
    pub const fn new(x: Real, y: Real, z: Real) -> Self {
        Vec3([x, y, z])
    }
    #[inline(always)]
    pub fn dot(self, o: Vec3) -> Real {
        self.0[0] * o.0[0] + self.0[1] * o.0[1] + self.0[2] * o.0[2]
    }
    #[inline(always)]
    pub fn norm2(self) -> Real {
        self.dot(self)
    }
    #[inline(always)]
    pub fn norm(self) -> Real {
        self.norm2().sqrt()
    }
    #[inline(always)]
    pub fn cross(self, o: Vec3) -> Vec3 {
        let [a, b, c] = self.0;
        let [x, y, z] = o.0;
        Vec3([b * z - c * y, c * x - a * z, a * y - b * x])
    }
    pub fn is_finite(self) -> bool {
        self.0.iter().all(|v| v.is_finite())
    }
    pub fn min(self, o: Vec3) -> Vec3 {
        Vec3([
            self.0[0].min(o.0[0]),
            self.0[1].min(o.0[1]),
            self.0[2].min(o.0[2]),
        ])
    }
    pub fn max(self, o: Vec3) -> Vec3 {
        Vec3([
            self.0[0].max(o.0[0]),
            self.0[1].max(o.0[1]),
            self.0[2].max(o.0[2]),
        ])
    }
    /// Unit vector in this direction (the zero vector stays zero).
    pub fn normalized(self) -> Vec3 {
        let n = self.norm();
        if n > 0.0 {
            self / n
        } else {
            self
        }
    }
}

impl From<[Real; 3]> for Vec3 {
    fn from(a: [Real; 3]) -> Self {
        Vec3(a)
    }
}

impl Index<usize> for Vec3 {
    type Output = Real;
    #[inline(always)]
    fn index(&self, i: usize) -> &Real {
        &self.0[i]
    }
}
impl IndexMut<usize> for Vec3 {
    #[inline(always)]
    fn index_mut(&mut self, i: usize) -> &mut Real {
        &mut self.0[i]
    }
}

macro_rules! binop {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for Vec3 {
            type Output = Vec3;
            #[inline(always)]
            fn $f(self, o: Vec3) -> Vec3 {
                Vec3([self.0[0] $op o.0[0], self.0[1] $op o.0[1], self.0[2] $op o.0[2]])
            }
        }
    };
}
binop!(Add, add, +);
binop!(Sub, sub, -);

impl Mul<Real> for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn mul(self, s: Real) -> Vec3 {
        Vec3([self.0[0] * s, self.0[1] * s, self.0[2] * s])
    }
}
impl Mul<Vec3> for Real {
    type Output = Vec3;
    #[inline(always)]
    fn mul(self, v: Vec3) -> Vec3 {
        v * self
    }
}
impl Div<Real> for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn div(self, s: Real) -> Vec3 {
        self * (1.0 / s)
    }
}
impl Neg for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn neg(self) -> Vec3 {
        Vec3([-self.0[0], -self.0[1], -self.0[2]])
    }
}
impl AddAssign for Vec3 {
    #[inline(always)]
    fn add_assign(&mut self, o: Vec3) {
        self.0[0] += o.0[0];
        self.0[1] += o.0[1];
        self.0[2] += o.0[2];
    }
}
impl SubAssign for Vec3 {
    #[inline(always)]
    fn sub_assign(&mut self, o: Vec3) {
        self.0[0] -= o.0[0];
        self.0[1] -= o.0[1];
        self.0[2] -= o.0[2];
    }
}

/// A symmetric 3x3 tensor stored as (xx, yy, zz, xy, xz, yz).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sym3(pub [Real; 6]);

impl Sym3 {
    /// Double contraction A:A.
    pub fn ddot_self(&self) -> Real {
        let a = &self.0;
        a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + 2.0 * (a[3] * a[3] + a[4] * a[4] + a[5] * a[5])
    }
    /// The symmetric part of a full 3x3 matrix given row-major.
    pub fn sym_of(m: &[[Real; 3]; 3]) -> Sym3 {
        Sym3([
            m[0][0],
            m[1][1],
            m[2][2],
            0.5 * (m[0][1] + m[1][0]),
            0.5 * (m[0][2] + m[2][0]),
            0.5 * (m[1][2] + m[2][1]),
        ])
    }
    #[inline(always)]
    pub fn mul_vec(&self, v: Vec3) -> Vec3 {
        let a = &self.0;
        Vec3([
            a[0] * v[0] + a[3] * v[1] + a[4] * v[2],
            a[3] * v[0] + a[1] * v[1] + a[5] * v[2],
            a[4] * v[0] + a[5] * v[1] + a[2] * v[2],
        ])
    }
    /// The identity tensor.
    pub const IDENTITY: Sym3 = Sym3([1.0, 1.0, 1.0, 0.0, 0.0, 0.0]);

    /// self += k x x^T.
    #[inline(always)]
    pub fn add_outer(&mut self, x: Vec3, k: Real) {
        let d = &mut self.0;
        d[0] += k * x[0] * x[0];
        d[1] += k * x[1] * x[1];
        d[2] += k * x[2] * x[2];
        d[3] += k * x[0] * x[1];
        d[4] += k * x[0] * x[2];
        d[5] += k * x[1] * x[2];
    }

    /// self += s I.
    #[inline(always)]
    pub fn add_identity(&mut self, s: Real) {
        let d = &mut self.0;
        d[0] += s;
        d[1] += s;
        d[2] += s;
    }

    /// a A + b B.
    #[inline(always)]
    pub fn lerp(&self, a: Real, other: &Sym3, b: Real) -> Sym3 {
        let mut o = [0.0; 6];
        for (k, v) in o.iter_mut().enumerate() {
            *v = a * self.0[k] + b * other.0[k];
        }
        Sym3(o)
    }

    /// The smallest eigenvalue (closed form for symmetric 3x3 matrices, O. K. Smith, "Eigenvalues
    /// of a symmetric 3 x 3 matrix", Comm. ACM 4 (1961) 168).
    pub fn min_eigenvalue(&self) -> Real {
        let [a, d, f, b, c, e] = self.0;
        let p1 = b * b + c * c + e * e;
        let q = (a + d + f) / 3.0;
        let p2 = (a - q).powi(2) + (d - q).powi(2) + (f - q).powi(2) + 2.0 * p1;
        if p2 <= 1e-30 * q * q {
            return q;
        }
        let p = (p2 / 6.0).sqrt();
        let (ba, bd, bf) = ((a - q) / p, (d - q) / p, (f - q) / p);
        let (bb, bc, be) = (b / p, c / p, e / p);
        let det = ba * (bd * bf - be * be) - bb * (bb * bf - be * bc) + bc * (bb * be - bd * bc);
        let phi = (0.5 * det).clamp(-1.0, 1.0).acos() / 3.0;
        q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos()
    }

    /// Inverse of a symmetric positive definite tensor; None when (near) singular.
    pub fn inverse(&self) -> Option<Sym3> {
        let [a, d, f, b, c, e] = self.0; // xx yy zz xy xz yz
                                         // matrix [[a b c][b d e][c e f]]
        let c00 = d * f - e * e;
        let c01 = c * e - b * f;
        let c02 = b * e - c * d;
        let det = a * c00 + b * c01 + c * c02;
        if !(det.abs() > 1e-300) || !det.is_finite() {
            return None;
        }
        let c11 = a * f - c * c;
        let c12 = b * c - a * e;
        let c22 = a * d - b * b;
        let inv = 1.0 / det;
        Some(Sym3([
            c00 * inv,
            c11 * inv,
            c22 * inv,
            c01 * inv,
            c02 * inv,
            c12 * inv,
        ]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn sym_inverse_roundtrip() {
        let m = Sym3([4.0, 3.0, 2.0, 0.5, 0.2, 0.1]);
        let inv = m.inverse().unwrap();
        let v = Vec3::new(1.0, -2.0, 0.5);
        let back = inv.mul_vec(m.mul_vec(v));
        assert!((back - v).norm() < 1e-12);
    }

    #[test]
    fn min_eigenvalue_matches_known_spectra() {
        assert!((Sym3([3.0, 1.0, 2.0, 0.0, 0.0, 0.0]).min_eigenvalue() - 1.0).abs() < 1e-12);
        assert!((Sym3::IDENTITY.min_eigenvalue() - 1.0).abs() < 1e-12);
        // [[2 1 0][1 2 0][0 0 5]]: eigenvalues 1, 3, 5
        assert!((Sym3([2.0, 2.0, 5.0, 1.0, 0.0, 0.0]).min_eigenvalue() - 1.0).abs() < 1e-12);
        // rank one: n n^T has eigenvalues 0, 0, 1
        let n = Vec3::new(1.0, 2.0, 2.0) / 3.0;
        let m = Sym3([
            n[0] * n[0],
            n[1] * n[1],
            n[2] * n[2],
            n[0] * n[1],
            n[0] * n[2],
            n[1] * n[2],
        ]);
        // a double eigenvalue: acos near +-1 loses half the digits (sqrt of round-off)
        assert!(m.min_eigenvalue().abs() < 1e-7);
    }
}
