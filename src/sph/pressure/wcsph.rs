//! Weakly compressible SPH, the independent reference integrator.
//!
//! # References
//! - [Monaghan1994] J.J. Monaghan, Simulating free surface flows with SPH, JCP 110 (1994):
//!   symmetric pressure gradient.
//! - [Molteni2009] D. Molteni, A. Colagrossi, CPC 180 (2009): delta-SPH density diffusion
//!   D_i = 2 delta h c0 sum_j V_j (rho_j - rho_i) (x_ji . gradW_ij)/|x_ij|^2.
//! - [Akinci2012] boundary particles: pressure force -m_i sum_b rho0 V_b p_i/rho_i^2 gradW_ib.
//!
//! Continuity (Eq. 4 [Li2019]) integrates the density; p = c0^2 (rho - rho0) (linear EOS).

use super::Hood;
use crate::sph::neighbors::PairList;
use crate::sph::setup::WcsphParams;
use crate::sph::{Real, Vec3};

#[derive(Default)]
pub struct Wcsph {
    pub drho: Vec<Real>,
    pub accel: Vec<Vec3>,
}

impl Wcsph {
    /// Pressure from the equation of state, Pa.
    pub fn pressure(params: &WcsphParams, rho: Real, rho0: Real) -> Real {
        params.sound_speed_m_s * params.sound_speed_m_s * (rho - rho0)
    }

    /// Computes drho/dt (continuity + delta-SPH) and the pressure acceleration.
    #[allow(clippy::too_many_arguments)]
    pub fn rates(
        &mut self,
        hood: &Hood<'_>,
        params: &WcsphParams,
        x_rho: &[Real],
        p: &[Real],
        v: &[Vec3],
        mass: Real,
        rho0: Real,
        h: Real,
    ) {
        let n = v.len();
        self.drho.resize(n, 0.0);
        self.accel.resize(n, Vec3::ZERO);
        let bv = hood.boundary_volume;
        let dcoef = 2.0 * params.delta * h * params.sound_speed_m_s;
        PairList::gather2(&mut self.drho, hood.fluid, hood.boundary, |i, nf, nb| {
            let (vi, ri) = (v[i], x_rho[i]);
            let mut s = 0.0;
            let mut diff = 0.0;
            for k in 0..nf.len() {
                let j = nf.j[k] as usize;
                let g = nf.gf[k];
                s += mass * g * nf.x[k].dot(vi - v[j]);
                // (x_ji . gradW_ij)/|x_ij|^2 = -gf
                diff += (mass / x_rho[j]) * (x_rho[j] - ri) * (-g);
            }
            for k in 0..nb.len() {
                s += rho0 * bv[nb.j[k] as usize] * nb.gf[k] * nb.x[k].dot(vi);
            }
            s + dcoef * diff
        });
        PairList::gather2(&mut self.accel, hood.fluid, hood.boundary, |i, nf, nb| {
            let pi = p[i] / (x_rho[i] * x_rho[i]);
            let mut a = Vec3::ZERO;
            for k in 0..nf.len() {
                let j = nf.j[k] as usize;
                let pj = p[j] / (x_rho[j] * x_rho[j]);
                a -= nf.x[k] * (mass * (pi + pj) * nf.gf[k]);
            }
            for k in 0..nb.len() {
                a -= nb.x[k] * (rho0 * bv[nb.j[k] as usize] * pi * nb.gf[k]);
            }
            a
        });
    }
}
