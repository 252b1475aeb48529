//! Implicit generalised-Newtonian viscosity [Weiler2018], matrix-free preconditioned CG.
//!
//! # References
//! - [Weiler2018] M. Weiler, D. Koschier, M. Brand, J. Bender, A physically consistent implicit
//!   viscosity solver for SPH fluids, Computer Graphics Forum 37(2) (2018) 145-155.
//!
//! Eq. 7 [Weiler2018], written with a per-pair viscosity mu_ij = (mu_i + mu_j)/2 and multiplied
//! by m_i so the system is symmetric positive definite:
//!   m_i v_i - dt 2(d+2) sum_j mu_ij m_i m_j/(rho_i rho_j) (v_ij . x_ij)/(|x_ij|^2 + 0.01 h^2) grad W_ij
//!     = m_i v*_i
//! With grad W_ij = gf_ij x_ij (gf < 0) each pair contributes k_ij x_ij (x_ij . v_ij),
//! k_ij = -dt 10 mu_ij m_i m_j gf_ij / (rho_i rho_j (|x_ij|^2 + 0.01 h^2)) >= 0, so the matrix
//! is m I plus a sum of positive semi-definite pair blocks. Walls (static boundary particles,
//! [Akinci2012] volumes) add 2 k_ib x_ib (x_ib . v_i), mu_b = boundary_factor * mu_i (mirror velocity, below).
//! The initial guess is warm-started with last step's correction v - v* [Weiler2018, Sec. 4.3].

use super::lanes::Blocks;
use super::{apply_rows, block_inverse, LaplacianCoefficients, ViscousSystem};
use crate::sph::coarse::Coarse;
use crate::sph::linsolve::LinearSystem;
use crate::sph::reduce::CHUNK;
use crate::sph::setup::ViscosityParams;
use crate::sph::setup::ViscosityPreconditioner;
use crate::sph::{Real, Sym3, Vec3};
use rayon::prelude::*;

/// Scratch of the system's assembly; reused across steps.
#[derive(Default)]
pub struct Weiler2018 {
    kf: Vec<Vec<Real>>,
    /// The same pairs per chunk in blocks of four, for the product ([`lanes`]).
    blocks: Vec<Blocks>,
    /// Per particle, the wall block of the system (no-slip: sum of the mirrored pair terms,
    /// [`super::WALL_MIRROR`]).
    wall: Vec<Sym3>,
    precond: Vec<Sym3>,
    coarse: Coarse,
    /// Per chunk, max_i (trace of dt K_ii) / (3 m): the stiffness of the step's system.
    stiffness: Vec<Real>,
}

/// Calibration of the discrete Laplacian. On particles of spacing `dx` the sum
/// 2(d+2) sum_j V (v_ij.x_ij)/(|x_ij|^2 + 0.01 h^2) grad W_ij gives, for the shear field
/// v = (z^2, 0, 0) whose Laplacian is (2, 0, 0), about 1.87 at h = 1.3 dx and 1.58 at h = dx
/// (the kernel's second moment on a coarse particle set), so the fluid would be 7-27 % less
/// viscous than asked. The operator is multiplied by 2 / (that sum), computed once per run on
/// the arrangement of a sheared flow: layers of spacing dx, the particle's own layer a square
/// lattice, every other layer averaged over all in-plane offsets (layers slide past each other
/// in shear; on a frozen cubic lattice the sum would be 1.79). Not in [Weiler2018]: an
/// assumption of calib, checked by the Poiseuille tests.
pub fn lattice_correction(kernel: &crate::sph::kernel::CubicSpline, dx: Real) -> Real {
    const OFFSETS: usize = 16;
    let h = kernel.smoothing_length();
    let n = (kernel.support_radius() / dx).ceil() as i64 + 1;
    let term = |xj: Vec3| {
        let r2 = xj.norm2();
        if r2 == 0.0 || r2 >= kernel.support_radius2() {
            return 0.0;
        }
        let xij = -xj;
        let vij = Vec3::new(-xj[2] * xj[2], 0.0, 0.0);
        let gw = xij * kernel.grad_factor(r2.sqrt());
        10.0 * dx.powi(3) * vij.dot(xij) / (r2 + 0.01 * h * h) * gw[0]
    };
    let mut lx = 0.0;
    for k in -n..=n {
        let offs: Vec<(Real, Real)> = if k == 0 {
            vec![(0.0, 0.0)]
        } else {
            (0..OFFSETS * OFFSETS)
                .map(|m| {
                    (
                        (m % OFFSETS) as Real / OFFSETS as Real,
                        (m / OFFSETS) as Real / OFFSETS as Real,
                    )
                })
                .collect()
        };
        let mut layer = 0.0;
        for &(ox, oy) in &offs {
            for i in -n..=n {
                for j in -n..=n {
                    layer += term(Vec3::new(
                        (i as Real + ox) * dx,
                        (j as Real + oy) * dx,
                        k as Real * dx,
                    ));
                }
            }
        }
        lx += layer / offs.len() as Real;
    }
    2.0 / lx
}

impl Weiler2018 {
    /// The system m I + dt K of this step, assembled for [`super::VelocitySolver::solve`]: the
    /// pair coefficients, the wall blocks, the block-Jacobi preconditioner and, where asked for
    /// and stiff enough, the two-level preconditioner's coarse level.
    pub fn system<'s>(
        &'s mut self,
        sys: &'s ViscousSystem<'_>,
        params: &ViscosityParams,
    ) -> impl LinearSystem<Vec3> + 's {
        let n = sys.density.len();
        let m = sys.mass;
        let coef = LaplacianCoefficients::new(sys, params);
        let nchunks = n.div_ceil(CHUNK);
        self.kf.resize_with(nchunks, Vec::new);
        self.blocks.resize_with(nchunks, Blocks::default);
        self.precond.resize(n, Sym3::default());
        self.wall.resize(n, Sym3::default());
        let slip = !sys.wall_drag.is_empty();
        self.stiffness.resize(nchunks, 0.0);
        // Pair coefficients and block-Jacobi preconditioner, chunk by chunk.
        self.kf
            .par_iter_mut()
            .zip(self.blocks.par_iter_mut())
            .zip(self.wall.par_chunks_mut(CHUNK))
            .zip(self.precond.par_chunks_mut(CHUNK))
            .zip(self.stiffness.par_iter_mut())
            .enumerate()
            .for_each(|(ci, ((((kf, blocks), wall), pre), stiff))| {
                *stiff = 0.0;
                let fc = &sys.hood.fluid.chunks[ci];
                let bc = &sys.hood.boundary.chunks[ci];
                kf.clear();
                blocks.clear();
                let base = ci * CHUNK;
                for (l, (pslot, wslot)) in pre.iter_mut().zip(wall.iter_mut()).enumerate() {
                    let i = base + l;
                    let mut d = Sym3([m, m, m, 0.0, 0.0, 0.0]);
                    let nf = fc.nbrs(l);
                    let k0 = kf.len();
                    for k in 0..nf.len() {
                        let x = nf.x[k];
                        let kij = coef.fluid(i, nf.j[k] as usize, x, nf.gf[k]);
                        kf.push(kij);
                        d.add_outer(x, kij);
                    }
                    blocks.push(i as u32, nf.x, nf.j, &kf[k0..]);
                    let nb = bc.nbrs(l);
                    let mut w = Sym3::default();
                    for k in 0..nb.len() {
                        let x = nb.x[k];
                        w.add_outer(x, coef.wall(i, nb.j[k] as usize, x, nb.gf[k]));
                    }
                    if slip {
                        // the normal-normal part of the no-slip block, (n^T W n)
                        w = sys.wall_drag[i]
                            .system_block(|nv| nv.dot(w.mul_vec(nv)))
                            .unwrap_or(w);
                    }
                    for (a, b) in d.0.iter_mut().zip(w.0) {
                        *a += b;
                    }
                    *stiff = stiff.max((d.0[0] + d.0[1] + d.0[2]) / (3.0 * m) - 1.0);
                    *wslot = w;
                    *pslot = block_inverse(d, m);
                }
            });
        let coarse = coarse_level(
            &mut self.coarse,
            &params.preconditioner,
            &self.stiffness,
            &self.kf,
            &self.wall,
            sys,
        );
        Operator {
            sys,
            blocks: &self.blocks,
            wall: &self.wall,
            precond: &self.precond,
            coarse,
        }
    }
}

/// The two-level preconditioner's coarse level for this solve, when it is asked for and some
/// chunk is stiff enough; its Galerkin matrix from the pair coefficients `kf` and the wall
/// blocks.
fn coarse_level<'c>(
    coarse: &'c mut Coarse,
    preconditioner: &ViscosityPreconditioner,
    stiffness: &[Real],
    kf: &[Vec<Real>],
    wall: &[Sym3],
    sys: &ViscousSystem<'_>,
) -> Option<&'c mut Coarse> {
    let m = sys.mass;
    match preconditioner {
        ViscosityPreconditioner::TwoLevel { min_stiffness }
            if stiffness.iter().any(|&s| s > *min_stiffness) =>
        {
            coarse.aggregate(sys.positions, sys.spacing);
            let ok = coarse.assemble(
                |i| {
                    let mut d = wall[i];
                    d.add_identity(m);
                    d
                },
                |i, emit| {
                    let (ci, l) = (i / CHUNK, i % CHUNK);
                    let fc = &sys.hood.fluid.chunks[ci];
                    let r = fc.range(l);
                    for ((&j, &x), &k) in
                        fc.j[r.clone()].iter().zip(&fc.x[r.clone()]).zip(&kf[ci][r])
                    {
                        emit(j as usize, x, k);
                    }
                },
            );
            ok.then_some(coarse)
        }
        _ => None,
    }
}

/// The system matrix m I + dt K of one solve, with its block-Jacobi preconditioner.
struct Operator<'a> {
    sys: &'a ViscousSystem<'a>,
    blocks: &'a [Blocks],
    wall: &'a [Sym3],
    precond: &'a [Sym3],
    coarse: Option<&'a mut Coarse>,
}

impl LinearSystem<Vec3> for Operator<'_> {
    fn apply(&mut self, x: &[Vec3], out: &mut [Vec3]) {
        self.apply_dot(x, out);
    }
    /// out = (m I + dt K) x and x . out, in one gather pass.
    fn apply_dot(&mut self, x: &[Vec3], out: &mut [Vec3]) -> Real {
        let (sys, blocks, wall) = (self.sys, self.blocks, self.wall);
        let m = sys.mass;
        apply_rows(sys.hood.fluid, x, out, |i, p| {
            blocks[p.chunk].add_pairs(i % CHUNK, x[i] * m, x, x[i]) + wall[i].mul_vec(x[i])
        })
    }
    fn precondition(&self, i: usize, r: Vec3) -> Vec3 {
        self.precond[i].mul_vec(r)
    }
    fn has_coarse(&self) -> bool {
        self.coarse.is_some()
    }
    fn coarse(&mut self, r: &[Vec3]) {
        if let Some(c) = self.coarse.as_mut() {
            c.correct(r);
        }
    }
    fn coarse_term(&self, i: usize) -> Vec3 {
        self.coarse.as_ref().map_or(Vec3::ZERO, |c| c.term(i))
    }
    // the convergence measure: the trait's default, |r|_2 (the caller divides by |b|_2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::kernel::CubicSpline;

    /// The cell centres of an n x n x n cubic lattice of spacing `dx` from the origin.
    fn cube_lattice(n: usize, dx: Real) -> Vec<Vec3> {
        let c = |i: usize| (i as Real + 0.5) * dx;
        (0..n)
            .flat_map(|i| {
                (0..n).flat_map(move |j| (0..n).map(move |l| Vec3::new(c(i), c(j), c(l))))
            })
            .collect()
    }

    /// The two-level preconditioner solves the same system as block Jacobi (to the
    /// tolerance) in fewer iterations where the system is stiff: a 14 x 14 x 14 lattice,
    /// mu = 1e4 Pa s, dt = 5 ms (dt K_ii / m about 900, the V-funnel's stiff regime).
    #[test]
    fn two_level_preconditioner_solves_the_same_system_in_fewer_iterations() {
        use crate::sph::neighbors::{CellIndex, Grid, Hood, PairList};
        use crate::sph::setup::ViscosityParams;
        use crate::sph::viscosity::VelocitySolver;
        let (dx, n) = (0.01, 14);
        let k = CubicSpline::new(1.3 * dx);
        let x = cube_lattice(n, dx);
        let len = n as Real * dx;
        let grid = Grid::new(
            Vec3::ZERO,
            Vec3::new(len, len, len),
            k.support_radius(),
            [false; 3],
        )
        .unwrap();
        let mut cells = CellIndex::default();
        let (mut keys, mut perm) = (vec![], vec![]);
        cells.sort(&grid, &x, &mut keys, &mut perm);
        let xs: Vec<Vec3> = perm.iter().map(|&p| x[p as usize]).collect();
        let np = xs.len();
        let mut fl = PairList::default();
        let mut d = vec![0.0; np];
        fl.build(&grid, &k, &xs, &xs, &cells, true, &vec![1.0; np], &mut d);
        let mut bl = PairList::default();
        let empty = CellIndex {
            cell_start: vec![0; grid.num_cells() + 1],
        };
        bl.build(&grid, &k, &xs, &[], &empty, false, &[], &mut vec![0.0; np]);
        let rho0 = 2300.0;
        let (rho, mu) = (vec![rho0; np], vec![1e4; np]);
        let sys = ViscousSystem {
            hood: Hood {
                fluid: &fl,
                boundary: &bl,
                boundary_volume: &[],
                boundary_normal: &[],
            },
            mass: rho0 * dx * dx * dx,
            density: &rho,
            viscosity: &mu,
            smoothing_length: k.smoothing_length(),
            dt: 5e-3,
            correction: 1.0,
            wall_drag: &[],
            positions: &xs,
            spacing: dx,
        };
        // a velocity with smooth and rough parts
        let v0: Vec<Vec3> = xs
            .iter()
            .enumerate()
            .map(|(i, p)| {
                Vec3::new(
                    (20.0 * p[2]).sin() + 0.1 * ((i * 7919 % 13) as Real - 6.0),
                    (30.0 * p[0]).cos(),
                    0.05 * ((i * 104729 % 11) as Real - 5.0),
                )
            })
            .collect();
        let solve = |pre: ViscosityPreconditioner| {
            let params = ViscosityParams {
                tolerance: 1e-9,
                preconditioner: pre,
                ..ViscosityParams::default()
            };
            let (mut v, mut dv) = (v0.clone(), vec![Vec3::ZERO; np]);
            let mut laplacian = Weiler2018::default();
            let (it, res) = VelocitySolver::default().solve(
                &mut laplacian.system(&sys, &params),
                sys.mass,
                &params,
                &mut v,
                &mut dv,
            );
            assert!(res <= 1e-9, "{pre:?}: residual {res} after {it}");
            (it, v)
        };
        let (it_j, v_j) = solve(ViscosityPreconditioner::BlockJacobi);
        let (it_c, v_c) = solve(ViscosityPreconditioner::TwoLevel { min_stiffness: 1.0 });
        let scale = v_j.iter().map(|v| v.norm2()).sum::<Real>().sqrt();
        let diff = v_j
            .iter()
            .zip(&v_c)
            .map(|(a, b)| (*a - *b).norm2())
            .sum::<Real>()
            .sqrt();
        assert!(diff <= 1e-7 * scale, "solutions differ: {diff} vs {scale}");
        assert!(
            (it_c as Real) < 0.7 * it_j as Real,
            "two-level {it_c} iterations against block Jacobi {it_j}"
        );
    }

    #[test]
    fn lattice_correction_values() {
        let dx = 0.01;
        let c13 = lattice_correction(&CubicSpline::new(1.3 * dx), dx);
        let c10 = lattice_correction(&CubicSpline::new(dx), dx);
        // the layered sums (about 1.87 and 1.58, see the doc) bound the correction
        assert!(c13 > 1.0 && c13 < 2.0 / 1.80, "{c13}");
        assert!(c10 > 2.0 / 1.7 && c10 < 2.0 / 1.45, "{c10}");
    }
}
