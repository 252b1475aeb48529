//! The viscous force as the divergence of the rheology's stress, made implicit by deferred
//! correction on the [Weiler2018] Laplacian solve.
//!
//! # References
//! - [Monaghan1992] J. J. Monaghan, Smoothed particle hydrodynamics, Annu. Rev. Astron.
//!   Astrophys. 30 (1992) 543-574 (the symmetric divergence of a stress, Sec. 2.4).
//! - [ShaoLo2003] S. Shao, E. Y. M. Lo, Incompressible SPH method for simulating Newtonian and
//!   non-Newtonian flows with a free surface, Adv. Water Resour. 26 (2003) 787-800 (the same
//!   form for tau = 2 mu D of a generalised-Newtonian fluid).
//! - [KhoslaRubin1974] P. K. Khosla, S. G. Rubin, A diagonally dominant second-order accurate
//!   implicit scheme, Computers & Fluids 2 (1974) 207-209 (deferred correction: a low-order
//!   implicit operator, the high-order one's difference from it explicit).
//! - [Weiler2018] M. Weiler, D. Koschier, M. Brand, J. Bender, A physically consistent implicit
//!   viscosity solver for SPH fluids, CGF 37(2) (2018) 145-155 (the implicit operator L).
//! - [Ganzenmuller2015] G. C. Ganzenmüller, An hourglass control algorithm for Lagrangian
//!   Smooth Particle Hydrodynamics, CMAME 286 (2015) 87-106 (penalising the pair's deviation
//!   from the field the particle gradients predict; here on velocities).
//! - [BonetLok1999], [Morris1997]: the corrected velocity gradient L with walls extrapolated,
//!   see `sph::strain_rate`.
//!
//! The Laplacian form of [Weiler2018] transmits the stress mu_ij (v_ij . x_ij) x_ij/|x_ij|^2
//! pair by pair: consistent for a Newtonian fluid in the bulk, but where the viscosity varies
//! steeply (a yield-stress fluid near its yield surface, 1e4 against 5 Pa s) and at a free
//! surface its force is not the divergence of the stress tau = 2 mu D that the rheology
//! computed, and a static deposit holds several times its yield stress (issue 12). Here the
//! force is that divergence, in the symmetric form (Eq. 2.25 [Monaghan1992] with the stress in
//! place of the pressure; [ShaoLo2003]):
//!   a_i^SD = sum_j m (tau_i + tau_j)/rho_0^2 . grad W_ij
//!          + sum_b V_b (tau_i + tau_b)/rho_0 . grad W_ib,   tau = 2 mu sym(L),
//! with the rest density rho_0 where [Monaghan1992] has rho_i^2 and rho_j^2 (an assumption of
//! calib: the DFSPH densities are rho_0 within 0.05 % in the bulk, but the summation density
//! of a particle at a free surface or in a splash falls to a half or less and would multiply
//! its viscous force by 4 or more; with rho_i^2 the 20 mm V-funnel (series 2, restraint on)
//! diverged at t = 3.4 s, a surface particle thrown out of the domain),
//! tau_b = boundary_factor * tau_i at no-slip walls (the wall carries the adjacent fluid's
//! stress; an assumption of calib). Slip walls add no term: the truncated fluid sum leaves the
//! wall traction-free and the slip drag of [`super::wall_slip`] in the implicit solve supplies
//! the tangential traction instead. L_i is the gradient the rheology's D_i came from, at the
//! step's start velocity v^n.
//!
//! A gradient of a gradient does not see odd-even (zigzag) velocity modes; alone, a^SD lets a
//! Poiseuille profile carry a layer-to-layer zigzag of 11 % of u_max. The hourglass term
//! [Ganzenmuller2015] is the [Weiler2018] pair term applied to the part of v_ij that the mean
//! corrected gradient does not predict,
//!   a_i^HG = sum_j k_ij x_ij (x_ij . (v_ij - (L_i + L_j)/2 x_ij)),
//!   k_ij = 10 c mu_ij m gf_ij / (rho_i rho_j (|x_ij|^2 + 0.01 h^2))   (c the lattice correction),
//! which vanishes for every quadratic velocity field (the mean of the end gradients is the
//! midpoint gradient) wherever L is exact, so it damps the zigzag without touching a Poiseuille
//! profile's balance; weighted by f (`[solver] viscosity_stabilisation`, default
//! [`DEFAULT_STABILISATION`]).
//!
//! Explicit, a^SD would need dt <= 0.125 h^2 rho/mu (model.md, Sec. 1); as a deferred
//! correction [KhoslaRubin1974] the step is
//!   (M + dt K_L) v^{n+1} = M (v* + dt (a^SD + f a^HG - a^L)(v^n)),
//! a^L = -K_L v / m the acceleration of the [Weiler2018] operator (lattice-corrected, walls as
//! in its solve; fluid pairs k_ij x_ij (x_ij . v_ij)), so a steady state v^{n+1} = v^n balances
//! a^SD + f a^HG: the rheology's own stress divergence. The implicit K_L keeps the step stable
//! for any viscosity; a mode that a^SD does not see is multiplied by about -(1 - f) per step
//! at large dt mu/(rho h^2) (undamped at f = 0).
//!
//! Measured (2 shared cores, release, RAYON_NUM_THREADS=1; commands in the branch's commit
//! messages; the Laplacian's figures on the same build in brackets):
//! - plane Bingham dam break (tests/it/bingham_dam_break.rs, variant): extent -16.7 % of x_f
//!   (-27.4 %), station height +16.6 % (+16.6 %), wall height +5.1 % (+23.7 %), basal stress
//!   max 1.99 / fit 1.70 tau_0 (3.99 / 2.46), at rest at 2.00 s (2.00 s), 20.2 s wall (12.3 s).
//!   With rho_i^2: -16.1 %, +9.8 %, 2.66 / 1.51; with f = 0 (and rho_i^2) -10.3 %, +11.9 %,
//!   1.56 / 1.28, at rest only at 4.0 s, but the Poiseuille profiles fail (11 % zigzag); f =
//!   0.03, 0.1, 0.3: -15.3 %, -16.0 %, -17.1 %. A Laplacian blend (1 - f) a^SD + f a^L
//!   instead of the hourglass term: -18.3 % at f = 0.1. With max_dt_s = 2e-3 in place of
//!   5e-3: -20.2 % (Laplacian -29.5 %); divergence_solver = false: -16.0 %. With
//!   integrator = "wcsph": extent +1.7 %, station height +2.9 %, wall +17.5 %, basal max 1.62 /
//!   fit 0.94 tau_0, at the kinetic-energy threshold only at 5.6 s (still creeping at about
//!   1 cm/s), 1052 s wall: the DFSPH pressure path holds the rest of the extent back.
//! - Newtonian Poiseuille (tests/it/poiseuille.rs): worst layer 2.0 % of u_max (2.7 %).
//! - V-funnel, series 2, restraint on (`calib sim vfunnel --viscosity-operator
//!   stress-divergence-deferred`): emptied at 11.45 s at 20 mm (7.67 s), 11.67 s at 15 mm
//!   (8.60 s), 87 s wall at 15 mm (42 s).
//!
//! The solver's default since stop 17 of issue 12, on these figures (`calib converge vfunnel
//! --restraint on`, on 6580415, load 2-3): series 1 empties at 6.265 / 6.207 / 6.254 s at
//! 20 / 15 / 10 mm (the Laplacian 4.50 / 4.86 / 4.93 s); series 2 at 12.01 / 11.68 / 10.67 /
//! 10.21 s at 20 / 15 / 10 / 7.5 mm, not converged (its 20 mm outflow stands still from 1.0 to
//! 2.5 s). The Bingham deposit converges in dx and dt, but short of the plastic profile: at
//! max_dt_s = 1e-3 extent -20.7 / -17.6 / -17.9 % at dx = 5 / 3.33 / 2.5 mm.

use crate::sph::neighbors::{Hood, PairList};
use crate::sph::{Real, Sym3, Vec3};
use rayon::prelude::*;

type Mat3 = [[Real; 3]; 3];

/// Default weight f of the hourglass term a^HG (see the module doc): 1, the full Laplacian on
/// the velocity differences that the corrected gradient does not predict. Measured: f = 0
/// leaves an 11 % zigzag in a Newtonian Poiseuille profile, f = 0.03 5.2 %, 0.1 2.8 %, 1 1.8 %
/// of u_max. An assumption of calib, set per scene with `[solver] viscosity_stabilisation`.
pub const DEFAULT_STABILISATION: Real = 1.0;

/// Inputs of the correction; velocities, strain rates and viscosities of the step's start.
pub struct DeferredInputs<'a> {
    pub hood: Hood<'a>,
    /// Fluid particle mass, kg.
    pub mass: Real,
    /// Rest density rho_0, kg/m^3 (the boundary particles' density).
    pub rest_density: Real,
    /// Fluid densities, kg/m^3.
    pub density: &'a [Real],
    /// Apparent viscosities, Pa s.
    pub viscosity: &'a [Real],
    /// The corrected velocity gradients L_i whose symmetric parts D_i the rheology read, 1/s
    /// (`sph::strain_rate::velocity_gradients`).
    pub velocity_gradient: &'a [Mat3],
    /// Velocities the strain rates were computed from, m/s.
    pub velocity: &'a [Vec3],
    pub smoothing_length: Real,
    /// Multiplier of the Laplacian (`weiler2018::lattice_correction`), as in its solve.
    pub laplacian_correction: Real,
    /// Viscosity towards walls over the particle's own (`ViscosityParams::boundary_factor`).
    pub boundary_factor: Real,
    /// Whether walls are no-slip (they then take part in both terms; slip walls in neither).
    pub no_slip_walls: bool,
    /// Coefficient f of the hourglass term a^HG (0 = none).
    pub stabilisation: Real,
}

/// a^SD_i + f a^HG_i - a^L_i per fluid particle, m/s^2 (see the module doc). `stress` is
/// scratch: tau_i / rho_0^2 per particle, computed once here rather than once per pair (the
/// same operations, so the same bits).
pub fn correction(s: &DeferredInputs<'_>, stress: &mut Vec<Sym3>, out: &mut Vec<Vec3>) {
    let n = s.density.len();
    out.resize(n, Vec3::ZERO);
    let (rho, mu, lg, v) = (s.density, s.viscosity, s.velocity_gradient, s.velocity);
    let (m, rho0, vol_b) = (s.mass, s.rest_density, s.hood.boundary_volume);
    let eps = 0.01 * s.smoothing_length * s.smoothing_length;
    // 2(d+2), lattice-corrected, as in the Laplacian's coefficients (there times dt)
    let c = 10.0 * s.laplacian_correction;
    let bf = s.boundary_factor;
    let f_hg = s.stabilisation;
    // tau_i / rho_0^2 = 2 mu_i D_i / rho_0^2, D_i = sym(L_i)
    stress.clear();
    stress.par_extend((0..n).into_par_iter().map(|i| {
        let k = 2.0 * mu[i] / (rho0 * rho0);
        Sym3(Sym3::sym_of(&lg[i]).0.map(|x| k * x))
    }));
    let t: &[Sym3] = stress;
    let mat_vec = |l: &Mat3, x: Vec3| {
        Vec3::new(
            l[0][0] * x[0] + l[0][1] * x[1] + l[0][2] * x[2],
            l[1][0] * x[0] + l[1][1] * x[1] + l[1][2] * x[2],
            l[2][0] * x[0] + l[2][1] * x[1] + l[2][2] * x[2],
        )
    };
    PairList::gather2(out, s.hood.fluid, s.hood.boundary, |i, nf, nb| {
        let ti = t[i];
        let mut a = Vec3::ZERO;
        for k in 0..nf.len() {
            let j = nf.j[k] as usize;
            let x = nf.x[k];
            // grad W_ij = gf_ij x_ij
            let gw = x * nf.gf[k];
            let tj = t[j];
            a += (ti.mul_vec(gw) + tj.mul_vec(gw)) * m;
            // a^L_i: sum_j 10 mu_ij m gf (v_ij . x_ij) x_ij / (rho_i rho_j (|x_ij|^2 + eps))
            let kij =
                c * 0.5 * (mu[i] + mu[j]) * m * nf.gf[k] / (rho[i] * rho[j] * (x.norm2() + eps));
            let vij = v[i] - v[j];
            // a^HG_i: the same pair term on v_ij minus its prediction by the mean gradient,
            // (L_i + L_j)/2 x_ij (exact for quadratic fields)
            let resid = vij - (mat_vec(&lg[i], x) + mat_vec(&lg[j], x)) * 0.5;
            a += x * (kij * (f_hg * x.dot(resid) - x.dot(vij)));
        }
        if s.no_slip_walls {
            for k in 0..nb.len() {
                let b = nb.j[k] as usize;
                let x = nb.x[k];
                let gw = x * nb.gf[k];
                // V_b (tau_i + tau_b)/rho_0 = rho_0 V_b (tau_i + tau_b)/rho_0^2, tau_b = bf tau_i
                a += ti.mul_vec(gw) * ((1.0 + bf) * rho0 * vol_b[b]);
                // the Laplacian's mirrored wall term (v_i - v_b = 2 v_i, mu_b = bf mu_i)
                let kib = c * 2.0 * bf * mu[i] * vol_b[b] * nb.gf[k] / (rho[i] * (x.norm2() + eps));
                a -= x * (kib * x.dot(v[i]));
            }
        }
        a
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::kernel::CubicSpline;
    use crate::sph::neighbors::{CellIndex, Grid};

    /// A uniform stress (constant D and mu) has no divergence in the bulk, and a linear shear
    /// field's Laplacian vanishes: the correction is zero at an interior particle of a lattice.
    #[test]
    fn uniform_shear_has_no_correction_in_the_bulk() {
        let dx = 0.01;
        let kernel = CubicSpline::new(1.3 * dx);
        let nside = 9;
        let mut x = Vec::new();
        for a in 0..nside {
            for b in 0..nside {
                for c in 0..nside {
                    x.push(Vec3::new(a as Real * dx, b as Real * dx, c as Real * dx));
                }
            }
        }
        let n = x.len();
        let lo = Vec3::new(-0.05, -0.05, -0.05);
        let hi = Vec3::new(0.15, 0.15, 0.15);
        let grid = Grid::new(lo, hi, kernel.support_radius(), [false; 3]).unwrap();
        let mut cells = CellIndex::default();
        let (mut keys, mut perm) = (Vec::new(), Vec::new());
        cells.sort(&grid, &x, &mut keys, &mut perm);
        let x: Vec<Vec3> = perm.iter().map(|&p| x[p as usize]).collect();
        let rho0 = 1000.0;
        let mass = rho0 * dx.powi(3);
        let mut fluid = PairList::default();
        let mut rho_sum = vec![0.0; n];
        fluid.build(
            &grid,
            &kernel,
            &x,
            &x,
            &cells,
            true,
            &vec![mass; n],
            &mut rho_sum,
        );
        let (mut none, mut boundary) = (CellIndex::default(), PairList::default());
        none.sort(&grid, &[], &mut keys, &mut perm);
        boundary.build(
            &grid,
            &kernel,
            &x,
            &[],
            &none,
            false,
            &[],
            &mut vec![0.0; n],
        );
        // v = (z, 0, 0): D_xz = 1/2
        let v: Vec<Vec3> = x.iter().map(|p| Vec3::new(p[2], 0.0, 0.0)).collect();
        let lg = vec![[[0.0, 0.0, 1.0], [0.0; 3], [0.0; 3]]; n];
        let inputs = DeferredInputs {
            hood: Hood {
                fluid: &fluid,
                boundary: &boundary,
                boundary_volume: &[],
                boundary_normal: &[],
            },
            mass,
            rest_density: rho0,
            density: &vec![rho0; n],
            viscosity: &vec![3.0; n],
            velocity_gradient: &lg,
            velocity: &v,
            smoothing_length: kernel.smoothing_length(),
            laplacian_correction: 1.0,
            boundary_factor: 1.0,
            no_slip_walls: true,
            stabilisation: 1.0,
        };
        let mut out = Vec::new();
        correction(&inputs, &mut Vec::new(), &mut out);
        let centre = Vec3::new(4.0 * dx, 4.0 * dx, 4.0 * dx);
        let i = x
            .iter()
            .position(|p| (*p - centre).norm2() < 1e-12)
            .unwrap();
        assert!(out[i].norm2().sqrt() < 1e-9, "{:?}", out[i]);
    }
}
