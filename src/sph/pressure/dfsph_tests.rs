//! Tests of [`super`] (DFSPH).
use super::*;
use crate::sph::kernel::CubicSpline;
use crate::sph::neighbors::{CellIndex, Grid};

fn lcg(s: &mut u64) -> Real {
    *s = s
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*s >> 11) as Real) / ((1u64 << 53) as Real) - 0.5
}

/// B^T is the adjoint of B: <B u, k> = <u, B^T k> (the CG needs a symmetric system).
#[test]
fn gradient_is_adjoint_of_divergence() {
    let dx = 0.01;
    let k = CubicSpline::new(1.3 * dx);
    let mut s = 3u64;
    let mut x = Vec::new();
    for i in 0..10 {
        for j in 0..8 {
            for l in 0..9 {
                x.push(Vec3::new(
                    (i as Real + 0.5 + 0.2 * lcg(&mut s)) * dx,
                    (j as Real + 0.5) * dx,
                    (l as Real + 0.5) * dx,
                ));
            }
        }
    }
    for periodic in [[false; 3], [true, true, true]] {
        let grid = Grid::new(
            Vec3::ZERO,
            Vec3::new(0.1, 0.08, 0.09),
            k.support_radius(),
            periodic,
        )
        .unwrap();
        let mut cells = CellIndex::default();
        let (mut keys, mut perm) = (vec![], vec![]);
        cells.sort(&grid, &x, &mut keys, &mut perm);
        let xs: Vec<Vec3> = perm.iter().map(|&p| x[p as usize]).collect();
        let mut fl = PairList::default();
        let mut d = vec![0.0; xs.len()];
        fl.build(
            &grid,
            &k,
            &xs,
            &xs,
            &cells,
            true,
            &vec![1.0; xs.len()],
            &mut d,
        );
        let mut bl = PairList::default();
        let mut d2 = vec![0.0; xs.len()];
        bl.build(
            &grid,
            &k,
            &xs,
            &[],
            &CellIndex {
                cell_start: vec![0; grid.num_cells() + 1],
            },
            false,
            &[],
            &mut d2,
        );
        let hood = Hood {
            fluid: &fl,
            boundary: &bl,
            boundary_volume: &[],
            boundary_normal: &[],
        };
        let u: Vec<Vec3> = (0..xs.len())
            .map(|_| Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)))
            .collect();
        let kk: Vec<Real> = (0..xs.len()).map(|_| lcg(&mut s)).collect();
        let mut bu = vec![0.0; xs.len()];
        let mut btk = vec![Vec3::ZERO; xs.len()];
        let v = dx * dx * dx;
        Dfsph::div(&hood, None, &u, v, &mut bu);
        Dfsph::grad(&hood, &vec![Vec3::ZERO; xs.len()], &kk, v, &mut btk);
        let a: Real = bu.iter().zip(&kk).map(|(a, b)| a * b).sum();
        let b: Real = u.iter().zip(&btk).map(|(a, b)| a.dot(*b)).sum();
        assert!(
            (a - b).abs() < 1e-9 * a.abs().max(b.abs()),
            "{a} vs {b} ({periodic:?})"
        );
    }
}
