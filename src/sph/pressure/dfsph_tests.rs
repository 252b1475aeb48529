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

/// The particles `x` sorted by cell of `grid`, their fluid pair list and an empty boundary one.
fn sorted_pairs(grid: &Grid, k: &CubicSpline, x: &[Vec3]) -> (Vec<Vec3>, PairList, PairList) {
    let mut cells = CellIndex::default();
    let (mut keys, mut perm) = (vec![], vec![]);
    cells.sort(grid, x, &mut keys, &mut perm);
    let xs: Vec<Vec3> = perm.iter().map(|&p| x[p as usize]).collect();
    let n = xs.len();
    let mut fl = PairList::default();
    let mut d = vec![0.0; n];
    fl.build(grid, k, &xs, &xs, &cells, true, &vec![1.0; n], &mut d);
    let mut bl = PairList::default();
    let mut d2 = vec![0.0; n];
    let empty = CellIndex {
        cell_start: vec![0; grid.num_cells() + 1],
    };
    bl.build(grid, k, &xs, &[], &empty, false, &[], &mut d2);
    (xs, fl, bl)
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
        let (xs, fl, bl) = sorted_pairs(&grid, &k, &x);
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

/// The clamp (`DfsphParams::density_clamp`, the default): the density solve ends with
/// kappa >= 0 everywhere (no particle pulls), from a warm start that holds negative values
/// and a velocity field that compresses a block on average but expands it here and there;
/// without the clamp (stops 20-24) the same solve leaves particles pulling. Both cut the
/// compression they were given.
#[test]
fn the_clamped_density_solve_never_pulls() {
    let dx = 0.01;
    let kern = CubicSpline::new(1.3 * dx);
    let mut s = 11u64;
    let nside = 10;
    let mut x = Vec::new();
    for i in 0..nside {
        for j in 0..nside {
            for l in 0..nside {
                x.push(Vec3::new(
                    (i as Real + 0.5) * dx,
                    (j as Real + 0.5) * dx,
                    (l as Real + 0.5) * dx,
                ));
            }
        }
    }
    let side = nside as Real * dx;
    let grid = Grid::new(
        Vec3::ZERO,
        Vec3::new(side, side, side),
        kern.support_radius(),
        [false; 3],
    )
    .unwrap();
    let (xs, fl, bl) = sorted_pairs(&grid, &kern, &x);
    let n = xs.len();
    let hood = Hood {
        fluid: &fl,
        boundary: &bl,
        boundary_volume: &[],
        boundary_normal: &[],
    };
    let centre = Vec3::new(side / 2.0, side / 2.0, side / 2.0);
    // a compression of 0.5 % a step at dt = 5 ms, with noise of the same size
    let (dt, rate) = (5e-3, 1.0);
    let v0: Vec<Vec3> = xs
        .iter()
        .map(|&p| {
            let noise = Vec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * (2.0 * rate * dx);
            (centre - p) * (rate / 3.0) + noise
        })
        .collect();
    let warm0: Vec<Real> = (0..n).map(|_| 0.02 * lcg(&mut s)).collect();
    let density = vec![1.0; n];
    let volume = dx * dx * dx;
    let solve = |clamp: bool| {
        let params = DfsphParams {
            density_clamp: clamp,
            ..DfsphParams::default()
        };
        let mut m = Dfsph::new(params.clone(), &mut Fluid::default());
        m.compute_factors(&hood, volume);
        m.residual(Kind::Density, &hood, &v0, &density, dt, volume);
        let before = m.res.iter().map(|r| r.max(0.0)).sum::<Real>() / n as Real;
        let (mut v, mut kappa) = (v0.clone(), warm0.clone());
        let st = m.solve(
            Kind::Density,
            &hood,
            &params,
            &mut v,
            &density,
            &mut kappa,
            dt,
            volume,
            0.0,
            false,
        );
        (kappa, before, st.error)
    };
    let (k_on, before, err_on) = solve(true);
    let (k_off, _, err_off) = solve(false);
    let pulling = |k: &[Real]| k.iter().filter(|&&k| k < 0.0).count();
    assert!(before > 4e-3, "the test's compression: {before}");
    assert_eq!(pulling(&k_on), 0, "clamped kappa < 0");
    assert!(pulling(&k_off) > 0, "the old rule pulled nowhere here");
    for (name, e) in [("clamp", err_on), ("no clamp", err_off)] {
        assert!(e < 0.25 * before, "{name}: error {e} from {before}");
    }
}
