//! A coarse-grid correction for the conjugate gradient of the implicit viscosity solve: the
//! additive two-level preconditioner M^-1 = D^-1 + P (P^T A P)^-1 P^T [Toselli2005, Sec. 2.3;
//! Tang2009 "AD"], with D the block-Jacobi part the system already has.
//!
//! # Why
//! The viscous system m I + dt K is stiff where dt mu / (rho h^2) is large (the VGM's regions
//! near its viscosity cap): block Jacobi then needs many iterations (about 30 a step in the
//! V-funnel at 10 mm, up to 80), because the smooth velocity modes of a stiff region are the
//! slow ones. [Weiler2018]'s operator penalises only v_ij . x_ij, so its near-null space is
//! the rigid motions: a translation and a rotation of a group of particles cost nothing
//! inside the group. A Galerkin coarse space of those motions per aggregate removes the slow
//! modes; what is left are modes shorter than an aggregate, for which Jacobi is good.
//!
//! # What
//! - Aggregates: the particles in the cells of a cubic grid of side about 5 particle spacings,
//!   coarsened until there are at most [`MAX_AGGREGATES`]; ids in the order of their linear
//!   grid index, members in particle order (deterministic, no hashing).
//! - P_i = [I, -[d_i]x] (translation, rotation about the aggregate's centroid; d_i the lever
//!   arm over the aggregate side, so both blocks are of one scale). P^T A P is assembled row by
//!   row from the system's own pair coefficients and factored by a dense Cholesky (6 unknowns
//!   an aggregate, at most 288; small enough that no sparse factorisation or crate is needed).
//! - Applied per CG iteration: P^T r per aggregate, two triangular solves, P y added to every
//!   member's block-Jacobi term.
//!
//! It changes the iterates (a different preconditioner), not the system or its tolerance, and
//! is an option (`[solver] viscosity_preconditioner = "two_level"`): measured on the
//! V-funnel at 10 mm it saves 10 % of the wall time for series 2 and none for series 1.
//!
//! # References
//! - [Toselli2005] A. Toselli, O. Widlund, Domain Decomposition Methods - Algorithms and
//!   Theory, Springer (2005).
//! - [Tang2009] J. M. Tang, R. Nabben, C. Vuik, Y. A. Erlangga, Comparison of two-level
//!   preconditioners derived from deflation, domain decomposition and multigrid methods,
//!   J. Sci. Comput. 39 (2009) 340-370.
//! - [Weiler2018] see `viscosity::weiler2018`.

use super::{Real, Sym3, Vec3};
use rayon::prelude::*;

/// At most this many aggregates (6 unknowns each; the dense factorisation costs about
/// (6 n)^3 / 3 flops).
pub const MAX_AGGREGATES: usize = 48;
/// The correction is built on a step only when some particle's dt K_ii exceeds this many
/// times its mass (below, block Jacobi converges in a few iterations and the coarse set-up
/// would cost more than it saves).
pub const MIN_STIFFNESS: Real = 1.0;
/// The first aggregate side tried, in particle spacings.
pub const SIDE_SPACINGS: Real = 5.0;
/// Unknowns per aggregate: a translation and a rotation.
const DOF: usize = 6;

/// Aggregates, the factored coarse matrix and scratch; reused across steps.
#[derive(Default)]
pub struct Coarse {
    /// Aggregate of each particle.
    pub agg: Vec<u32>,
    /// members[start[g]..start[g+1]] are the particles of aggregate g, in particle order.
    start: Vec<u32>,
    members: Vec<u32>,
    n: usize,
    /// (x_i - c_g) / side per particle: the lever arm of the rotation mode.
    arm: Vec<Vec3>,
    /// 6n x 6n, assembled row-major, then its Cholesky factor L (lower) and L^T.
    mat: Vec<Real>,
    mat_t: Vec<Real>,
    /// P^T r, then the coarse solution y, per aggregate and unknown.
    y: Vec<Real>,
    keys: Vec<u64>,
}

/// rows[a][6h + b] += k qa_a qb_b for the 6 rows (each `nd` long) of one aggregate.
#[inline(always)]
fn add_outer(rows: &mut [Real], nd: usize, h: usize, qa: &[Real; DOF], qb: &[Real; DOF], k: Real) {
    for a in 0..DOF {
        let f = k * qa[a];
        let row = &mut rows[a * nd + DOF * h..a * nd + DOF * h + DOF];
        for b in 0..DOF {
            row[b] += f * qb[b];
        }
    }
}

/// q = P_i^T r for a 3-vector r at lever arm d: [r; d x r].
#[inline(always)]
fn lift(d: Vec3, r: Vec3) -> [Real; DOF] {
    let c = d.cross(r);
    [r[0], r[1], r[2], c[0], c[1], c[2]]
}

impl Coarse {
    /// Number of aggregates of the last [`Coarse::aggregate`].
    pub fn len(&self) -> usize {
        self.n
    }
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Groups the particles at `x` into the cells of a cubic grid, side `SIDE_SPACINGS`
    /// spacings, widened by 1.25 until at most [`MAX_AGGREGATES`] are occupied; sets the
    /// lever arms from each aggregate's centroid.
    pub fn aggregate(&mut self, x: &[Vec3], spacing: Real) {
        let n = x.len();
        let mut lo = Vec3::new(Real::INFINITY, Real::INFINITY, Real::INFINITY);
        for p in x {
            for a in 0..3 {
                lo.0[a] = lo.0[a].min(p[a]);
            }
        }
        let mut side = SIDE_SPACINGS * spacing;
        loop {
            let inv = 1.0 / side;
            self.keys.clear();
            self.keys.par_extend(x.par_iter().map(|p| {
                let c = |a: usize| ((p[a] - lo[a]) * inv).floor().max(0.0) as u64;
                (c(2) << 42) | (c(1) << 21) | c(0)
            }));
            let mut uniq = self.keys.clone();
            uniq.par_sort_unstable();
            uniq.dedup();
            if uniq.len() <= MAX_AGGREGATES || n == 0 {
                self.n = uniq.len();
                self.agg.clear();
                self.agg.par_extend(
                    self.keys
                        .par_iter()
                        .map(|k| uniq.binary_search(k).expect("key of a particle") as u32),
                );
                break;
            }
            side *= 1.25;
        }
        // members by a stable counting sort
        self.start.clear();
        self.start.resize(self.n + 1, 0);
        for &g in &self.agg {
            self.start[g as usize + 1] += 1;
        }
        for g in 0..self.n {
            self.start[g + 1] += self.start[g];
        }
        let mut next: Vec<u32> = self.start[..self.n].to_vec();
        self.members.clear();
        self.members.resize(n, 0);
        for (i, &g) in self.agg.iter().enumerate() {
            self.members[next[g as usize] as usize] = i as u32;
            next[g as usize] += 1;
        }
        // centroids and lever arms
        let (start, members) = (&self.start, &self.members);
        let centroid: Vec<Vec3> = (0..self.n)
            .into_par_iter()
            .map(|g| {
                let m = &members[start[g] as usize..start[g + 1] as usize];
                let mut c = Vec3::ZERO;
                for &i in m {
                    c += x[i as usize];
                }
                c * (1.0 / m.len() as Real)
            })
            .collect();
        let inv = 1.0 / side;
        let agg = &self.agg;
        self.arm.clear();
        self.arm.par_extend(
            x.par_iter()
                .zip(agg.par_iter())
                .map(|(&p, &g)| (p - centroid[g as usize]) * inv),
        );
    }

    /// Assembles and factors the Galerkin coarse matrix P^T A P of a system
    /// (A x)_i = D_i x_i + sum_j k_ij r_ij (r_ij . (x_i - x_j)) (a spring network plus a
    /// per-particle block: the [Weiler2018] Laplacian's form), with P_i = [I, -[d_i]x] (the
    /// rigid motions of each aggregate, its near-null space). `diag(i)` is D_i, `pairs(i,
    /// emit)` emits i's pairs (j, r_ij, k_ij). Pairs within one aggregate add nothing to a
    /// rigid motion and are skipped. Returns false (the correction must not be used) when the
    /// coarse matrix is not positive definite.
    pub fn assemble(
        &mut self,
        diag: impl Fn(usize) -> Sym3 + Sync,
        pairs: impl Fn(usize, &mut dyn FnMut(usize, Vec3, Real)) + Sync,
    ) -> bool {
        let n = self.n;
        if n == 0 {
            return false;
        }
        let nd = DOF * n;
        self.mat.clear();
        self.mat.resize(nd * nd, 0.0);
        let (start, members, agg, arm) = (&self.start, &self.members, &self.agg, &self.arm);
        self.mat
            .par_chunks_mut(DOF * nd)
            .enumerate()
            .for_each(|(g, rows)| {
                // rows: the 6 rows of aggregate g, each nd long
                for &i in &members[start[g] as usize..start[g + 1] as usize] {
                    let i = i as usize;
                    let d = arm[i];
                    // P_i^T D_i P_i, column by column of P_i
                    let dm = diag(i);
                    let cols = [
                        Vec3::new(1.0, 0.0, 0.0),
                        Vec3::new(0.0, 1.0, 0.0),
                        Vec3::new(0.0, 0.0, 1.0),
                    ];
                    let mut pcols = [Vec3::ZERO; DOF];
                    for (b, e) in cols.iter().enumerate() {
                        pcols[b] = *e;
                        // -[d]x e = e x d
                        pcols[3 + b] = e.cross(d);
                    }
                    for b in 0..DOF {
                        let q = lift(d, dm.mul_vec(pcols[b]));
                        for a in 0..DOF {
                            rows[a * nd + DOF * g + b] += q[a];
                        }
                    }
                    pairs(i, &mut |j, r, k| {
                        let h = agg[j] as usize;
                        if h != g {
                            let qi = lift(d, r);
                            let qj = lift(arm[j], r);
                            add_outer(rows, nd, g, &qi, &qi, k);
                            add_outer(rows, nd, h, &qi, &qj, -k);
                        }
                    });
                }
            });
        let ok = cholesky(&mut self.mat, nd);
        transpose_lower(&self.mat, nd, &mut self.mat_t);
        ok
    }

    /// Solves (P^T A P) y = P^T r (the coarse part of the preconditioner); then
    /// [`Coarse::term`] gives P_i y per particle.
    pub fn correct(&mut self, r: &[Vec3]) {
        let n = self.n;
        let (start, members, arm) = (&self.start, &self.members, &self.arm);
        let rc: Vec<[Real; DOF]> = (0..n)
            .into_par_iter()
            .map(|g| {
                let mut s = [0.0; DOF];
                for &i in &members[start[g] as usize..start[g + 1] as usize] {
                    let q = lift(arm[i as usize], r[i as usize]);
                    for a in 0..DOF {
                        s[a] += q[a];
                    }
                }
                s
            })
            .collect();
        self.y.clear();
        self.y.extend(rc.iter().flatten());
        cholesky_solve(&self.mat, &self.mat_t, DOF * n, &mut self.y);
    }

    /// The coarse correction of particle i from the last [`Coarse::correct`]:
    /// P_i y = t + w x d_i.
    #[inline(always)]
    pub fn term(&self, i: usize) -> Vec3 {
        let g = self.agg[i] as usize;
        let y = &self.y[DOF * g..DOF * g + DOF];
        Vec3::new(y[0], y[1], y[2]) + Vec3::new(y[3], y[4], y[5]).cross(self.arm[i])
    }
}

/// a . b with four partial sums (a fixed order, so the same bits on any thread count).
#[inline]
fn dot4(a: &[Real], b: &[Real]) -> Real {
    let n = a.len().min(b.len());
    let (mut s0, mut s1, mut s2, mut s3) = (0.0, 0.0, 0.0, 0.0);
    let mut k = 0;
    while k + 4 <= n {
        s0 += a[k] * b[k];
        s1 += a[k + 1] * b[k + 1];
        s2 += a[k + 2] * b[k + 2];
        s3 += a[k + 3] * b[k + 3];
        k += 4;
    }
    while k < n {
        s0 += a[k] * b[k];
        k += 1;
    }
    (s0 + s1) + (s2 + s3)
}

/// In-place Cholesky A = L L^T of a row-major n x n SPD matrix (lower triangle used and
/// overwritten by L). False when a pivot is not positive.
fn cholesky(a: &mut [Real], n: usize) -> bool {
    for j in 0..n {
        let (done, rest) = a.split_at_mut(j * n);
        let rowj = &mut rest[..n];
        // L_jk for k < j
        for k in 0..j {
            let rowk = &done[k * n..k * n + n];
            rowj[k] = (rowj[k] - dot4(&rowj[..k], &rowk[..k])) / rowk[k];
        }
        let d = rowj[j] - dot4(&rowj[..j], &rowj[..j]);
        if !(d > 0.0) {
            return false;
        }
        rowj[j] = d.sqrt();
    }
    true
}

/// Solves L L^T y = b in place: `l` from [`cholesky`], `lt` its transpose (row-major, so
/// both sweeps read rows).
fn cholesky_solve(l: &[Real], lt: &[Real], n: usize, y: &mut [Real]) {
    for i in 0..n {
        y[i] = (y[i] - dot4(&l[i * n..i * n + i], &y[..i])) / l[i * n + i];
    }
    for i in (0..n).rev() {
        y[i] = (y[i] - dot4(&lt[i * n + i + 1..i * n + n], &y[i + 1..n])) / lt[i * n + i];
    }
}

/// The transpose of a row-major n x n matrix's lower triangle (upper left zero).
fn transpose_lower(l: &[Real], n: usize, out: &mut Vec<Real>) {
    out.clear();
    out.resize(n * n, 0.0);
    for i in 0..n {
        for k in 0..=i {
            out[k * n + i] = l[i * n + k];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_an_spd_system() {
        // A = B B^T + n I for a fixed B
        let n = 7;
        let b: Vec<Real> = (0..n * n).map(|k| ((k * 37 % 11) as Real) - 5.0).collect();
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                let mut s = if i == j { n as Real } else { 0.0 };
                for k in 0..n {
                    s += b[i * n + k] * b[j * n + k];
                }
                a[i * n + j] = s;
            }
        }
        let x: Vec<Real> = (0..n).map(|i| (i as Real).sin()).collect();
        let mut rhs: Vec<Real> = (0..n)
            .map(|i| (0..n).map(|j| a[i * n + j] * x[j]).sum())
            .collect();
        let mut l = a.clone();
        assert!(cholesky(&mut l, n));
        let mut lt = Vec::new();
        transpose_lower(&l, n, &mut lt);
        cholesky_solve(&l, &lt, n, &mut rhs);
        for i in 0..n {
            assert!((rhs[i] - x[i]).abs() < 1e-10, "{i}: {} vs {}", rhs[i], x[i]);
        }
        let mut not_pd = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky(&mut not_pd, 2));
    }

    #[test]
    fn aggregates_are_grid_cells_in_index_order() {
        // a 10 x 10 x 10 lattice of spacing 1: side 5 gives 8 aggregates of 125
        let x: Vec<Vec3> = (0..1000)
            .map(|k| Vec3::new((k % 10) as Real, ((k / 10) % 10) as Real, (k / 100) as Real))
            .collect();
        let mut c = Coarse::default();
        c.aggregate(&x, 1.0);
        assert_eq!(c.len(), 8);
        assert_eq!(c.agg[0], 0);
        assert_eq!(c.agg[9], 1);
        assert_eq!(c.agg[999], 7);
        for g in 0..8 {
            assert_eq!(c.start[g + 1] - c.start[g], 125);
        }
        // a diagonal system D = 2 I, no pairs: a uniform residual r is corrected by
        // P (P^T D P)^-1 P^T r = r / 2 (the translation mode alone carries it)
        assert!(c.assemble(|_| Sym3([2.0, 2.0, 2.0, 0.0, 0.0, 0.0]), |_, _| {}));
        let r = vec![Vec3::new(1.0, 2.0, 3.0); 1000];
        c.correct(&r);
        for (i, ri) in r.iter().enumerate() {
            let o = c.term(i);
            assert!((o - *ri * 0.5).norm2() < 1e-20, "{i}: {o:?}");
        }
    }
}
