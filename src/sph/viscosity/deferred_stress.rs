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
//! - [BonetLok1999], [Morris1997]: the corrected strain rate D with walls extrapolated, see
//!   `sph::strain_rate`.
//!
//! The Laplacian form of [Weiler2018] transmits the stress mu_ij (v_ij . x_ij) x_ij/|x_ij|^2
//! pair by pair: exact for a Newtonian fluid in the bulk, but for a viscosity that varies
//! steeply (a yield-stress fluid near its yield surface, a free surface where the corrected
//! strain rate and the Laplacian's truncated sum disagree) the force is not the divergence of
//! the stress tau = 2 mu D that the rheology computed, and a static deposit can hold more than
//! its yield stress (issue 12). Here the force is that divergence, in the symmetric form
//! (Eq. 2.25 [Monaghan1992] with the stress in place of the pressure; [ShaoLo2003]):
//!   a_i^SD = sum_j m_j (tau_i/rho_i^2 + tau_j/rho_j^2) . grad W_ij
//!          + sum_b rho_0 V_b (tau_i + tau_b)/rho_i^2 . grad W_ib,   tau = 2 mu D,
//! tau_b = boundary_factor * tau_i at no-slip walls (the wall carries the adjacent fluid's
//! stress, the mirror of the wall's velocity; an assumption of calib). Slip walls add no term:
//! the truncated fluid sum leaves the wall traction-free, and the slip drag of
//! [`super::wall_slip`] in the implicit solve supplies the tangential traction instead.
//! D_i is the rheology's (the same tensor mu_i was computed from), at the step's start velocity
//! v^n. Explicit, the term would need dt <= 0.125 h^2 rho/mu (model.md, Sec. 1); as a deferred
//! correction [KhoslaRubin1974] it is integrated as
//!   (M + dt K_L) v^{n+1} = M (v* + dt (1 - f) (a^SD(v^n) - a^L(v^n))),
//! a^L(v) = -K_L v / m the acceleration of the [Weiler2018] operator (lattice-corrected, walls
//! as in its solve) at the same v^n, so a steady state v^{n+1} = v^n balances
//! (1 - f) a^SD + f a^L: the rheology's stress divergence (f = 0, the default) or a blend with
//! the Laplacian (`[solver] viscosity_stabilisation`). The implicit L keeps the step stable for
//! any viscosity; modes where a^SD and a^L differ most (odd-even modes that the corrected
//! gradient does not see) are damped by L only through the lag, an assumption of calib whose
//! cost the tests measure.

use crate::sph::neighbors::PairList;
use crate::sph::{Real, Sym3, Vec3};

/// Default Laplacian share f of the balance: 0, the rheology's stress divergence alone (the
/// Laplacian still carries the implicit solve). Set per scene with
/// `[solver] viscosity_stabilisation`.
pub const DEFAULT_STABILISATION: Real = 0.0;

/// Inputs of the correction; velocities, strain rates and viscosities of the step's start.
pub struct DeferredInputs<'a> {
    pub fluid: &'a PairList,
    pub boundary: &'a PairList,
    /// Boundary particle volumes, m^3.
    pub boundary_volume: &'a [Real],
    /// Fluid particle mass, kg.
    pub mass: Real,
    /// Rest density rho_0, kg/m^3 (the boundary particles' density).
    pub rest_density: Real,
    /// Fluid densities, kg/m^3.
    pub density: &'a [Real],
    /// Apparent viscosities, Pa s.
    pub viscosity: &'a [Real],
    /// The rheology's strain rates D_i, 1/s.
    pub strain_rate: &'a [Sym3],
    /// Velocities the strain rates were computed from, m/s.
    pub velocity: &'a [Vec3],
    pub smoothing_length: Real,
    /// Multiplier of the Laplacian (`weiler2018::lattice_correction`), as in its solve.
    pub laplacian_correction: Real,
    /// Viscosity towards walls over the particle's own (`ViscosityParams::boundary_factor`).
    pub boundary_factor: Real,
    /// Whether walls are no-slip (they then take part in both terms; slip walls in neither).
    pub no_slip_walls: bool,
    /// The Laplacian's share f of the balance (0 = pure stress divergence).
    pub stabilisation: Real,
}

/// (1 - f) (a^SD_i - a^L_i) per fluid particle, m/s^2 (see the module doc).
pub fn correction(s: &DeferredInputs<'_>, out: &mut Vec<Vec3>) {
    let n = s.density.len();
    out.resize(n, Vec3::ZERO);
    let (rho, mu, d, v) = (s.density, s.viscosity, s.strain_rate, s.velocity);
    let (m, rho0, vol_b) = (s.mass, s.rest_density, s.boundary_volume);
    let eps = 0.01 * s.smoothing_length * s.smoothing_length;
    // 2(d+2), lattice-corrected, as in `Weiler2018::solve` (there times dt)
    let c = 10.0 * s.laplacian_correction;
    let bf = s.boundary_factor;
    let share = 1.0 - s.stabilisation;
    // tau_i / rho_i^2 = 2 mu_i D_i / rho_i^2
    let t = |i: usize| {
        let k = 2.0 * mu[i] / (rho[i] * rho[i]);
        Sym3(d[i].0.map(|x| k * x))
    };
    PairList::gather2(out, s.fluid, s.boundary, |i, nf, nb| {
        let ti = t(i);
        let mut a = Vec3::ZERO;
        for k in 0..nf.len() {
            let j = nf.j[k] as usize;
            let x = nf.x[k];
            // grad W_ij = gf_ij x_ij
            let gw = x * nf.gf[k];
            let tj = t(j);
            a += (ti.mul_vec(gw) + tj.mul_vec(gw)) * m;
            // a^L_i: sum_j 10 mu_ij m gf (v_ij . x_ij) x_ij / (rho_i rho_j (|x_ij|^2 + eps))
            let kij =
                c * 0.5 * (mu[i] + mu[j]) * m * nf.gf[k] / (rho[i] * rho[j] * (x.norm2() + eps));
            a -= x * (kij * x.dot(v[i] - v[j]));
        }
        if s.no_slip_walls {
            for k in 0..nb.len() {
                let b = nb.j[k] as usize;
                let x = nb.x[k];
                let gw = x * nb.gf[k];
                // m_b (tau_i + tau_b)/rho_i^2, tau_b = bf tau_i, m_b = rho_0 V_b
                a += ti.mul_vec(gw) * ((1.0 + bf) * rho0 * vol_b[b]);
                // the Laplacian's mirrored wall term (v_i - v_b = 2 v_i, mu_b = bf mu_i)
                let kib = c * 2.0 * bf * mu[i] * vol_b[b] * nb.gf[k] / (rho[i] * (x.norm2() + eps));
                a -= x * (kib * x.dot(v[i]));
            }
        }
        a * share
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
        let d = vec![Sym3([0.0, 0.0, 0.0, 0.0, 0.5, 0.0]); n];
        let inputs = DeferredInputs {
            fluid: &fluid,
            boundary: &boundary,
            boundary_volume: &[],
            mass,
            rest_density: rho0,
            density: &vec![rho0; n],
            viscosity: &vec![3.0; n],
            strain_rate: &d,
            velocity: &v,
            smoothing_length: kernel.smoothing_length(),
            laplacian_correction: 1.0,
            boundary_factor: 1.0,
            no_slip_walls: true,
            stabilisation: 0.0,
        };
        let mut out = Vec::new();
        correction(&inputs, &mut out);
        let centre = Vec3::new(4.0 * dx, 4.0 * dx, 4.0 * dx);
        let i = x
            .iter()
            .position(|p| (*p - centre).norm2() < 1e-12)
            .unwrap();
        assert!(out[i].norm2().sqrt() < 1e-9, "{:?}", out[i]);
    }
}
