//! Static boundary particles: dummy particles filling the solid within one support radius of
//! its surface [Adami2012], each standing for the volume it was sampled with, sorted by cell.

use super::neighbors::{CellIndex, Grid};
use super::{Real, Vec3};

#[derive(Clone, Debug, Default)]
pub struct Boundary {
    /// Positions, m, sorted by cell.
    pub x: Vec<Vec3>,
    /// Solid index of each particle.
    pub solid: Vec<u32>,
    /// Volume V_b, m^3.
    pub volume: Vec<Real>,
    /// rho0 V_b: the mass a boundary particle stands for in density sums, kg.
    pub mass: Vec<Real>,
    pub cells: CellIndex,
}

impl Boundary {
    /// Builds from positions, keeping only the particles whose solid is `present`.
    pub fn new(
        grid: &Grid,
        volume_m3: Real,
        rho0: Real,
        x: &[Vec3],
        solid: &[u32],
        present: &[bool],
    ) -> Boundary {
        let (xs, ss): (Vec<Vec3>, Vec<u32>) = x
            .iter()
            .zip(solid)
            .filter(|(_, &s)| present[s as usize])
            .map(|(&p, &s)| (p, s))
            .unzip();
        let mut cells = CellIndex::default();
        let (mut keys, mut perm) = (Vec::new(), Vec::new());
        cells.sort(grid, &xs, &mut keys, &mut perm);
        let x: Vec<Vec3> = perm.iter().map(|&p| xs[p as usize]).collect();
        let solid: Vec<u32> = perm.iter().map(|&p| ss[p as usize]).collect();
        let volume = vec![volume_m3; x.len()];
        let mass = volume.iter().map(|v| v * rho0).collect();
        Boundary {
            x,
            solid,
            volume,
            mass,
            cells,
        }
    }
}

/// `g` along the unit wall normal `n` (stop 21's per-particle rule); all of `g` where no normal
/// is known (`n` zero).
#[inline]
pub fn along_normal(n: Vec3, g: Vec3) -> Vec3 {
    if n == Vec3::ZERO {
        g
    } else {
        n * g.dot(n)
    }
}

/// Distinct wall normals closer than this (length of the part of a normal outside the span of
/// those already taken) count as one direction.
const SPAN_TOLERANCE: Real = 1e-3;

/// The span of the wall normals a fluid particle's boundary neighbours stand behind, for the
/// wall-normal projection of the pressure systems ([`crate::sph::DfsphParams`]
/// `wall_normal_projection`): a particle's wall sum sum_b V_b gradW_ib keeps its part in this
/// span and loses the rest, the directions along which every wall it sees is a plane it may
/// slide on. Beside one plane that is the plane's normal (the corrugation of the dummy
/// particles' lattice, which would take the sliding velocity out at every solve, goes); beside
/// an edge where two walls meet (a box's floor and side wall, a funnel's sloping and upright
/// walls) it is the plane of the two normals, so only the component along the edge goes and
/// each wall's share of the other's direction stays, as unprojected. Projecting each boundary
/// particle's term on its own wall's normal instead (stop 21's rule) breaks that sharing next to
/// an edge: a resting column's bottom-corner particles then carried 22-49 % less than
/// rho g (H - z) (5 mm, issue 12, stop 27). Three independent normals (a corner of three walls) or
/// none known: the sum is kept whole.
#[derive(Clone, Copy, Debug, Default)]
pub struct NormalSpan {
    basis: [Vec3; 3],
    len: usize,
}

impl NormalSpan {
    /// Takes one boundary neighbour's wall normal (zero: none known, ignored).
    #[inline]
    pub fn add(&mut self, n: Vec3) {
        if self.len == 3 || n == Vec3::ZERO {
            return;
        }
        let mut r = n;
        for e in &self.basis[..self.len] {
            r -= *e * r.dot(*e);
        }
        let l = r.norm();
        if l > SPAN_TOLERANCE {
            self.basis[self.len] = r * (1.0 / l);
            self.len += 1;
        }
    }

    /// `g`'s part in the span (all of `g` when the span is empty or the whole space).
    #[inline]
    pub fn project(&self, g: Vec3) -> Vec3 {
        match self.len {
            0 | 3 => g,
            _ => {
                let mut p = Vec3::ZERO;
                for e in &self.basis[..self.len] {
                    p += *e * g.dot(*e);
                }
                p
            }
        }
    }
}

#[cfg(test)]
mod span_tests {
    use super::*;

    #[test]
    fn planes_edges_and_corners() {
        let g = Vec3::new(0.3, -0.2, 0.7);
        let mut s = NormalSpan::default();
        assert_eq!(s.project(g), g, "no normal: whole");
        s.add(Vec3::new(0.0, 0.0, 1.0));
        s.add(Vec3::new(0.0, 0.0, 1.0));
        assert_eq!(
            s.project(g),
            Vec3::new(0.0, 0.0, 0.7),
            "one plane: its normal"
        );
        s.add(Vec3::new(1.0, 0.0, 0.0));
        let p = s.project(g);
        assert!(
            (p - Vec3::new(0.3, 0.0, 0.7)).norm() < 1e-15,
            "an edge: {p:?}"
        );
        s.add(Vec3::new(0.0, 1.0, 0.0));
        assert_eq!(s.project(g), g, "a corner of three walls: whole");
        // a diagonal normal (a point behind the edge) adds nothing to the edge's plane
        let mut e = NormalSpan::default();
        e.add(Vec3::new(0.0, 0.0, 1.0));
        let d = Vec3::new(1.0, 0.0, 1.0).normalized();
        e.add(d);
        e.add(Vec3::new(1.0, 0.0, 0.0));
        let p = e.project(g);
        assert!((p - Vec3::new(0.3, 0.0, 0.7)).norm() < 1e-15, "{p:?}");
    }
}
