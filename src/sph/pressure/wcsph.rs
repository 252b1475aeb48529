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

use super::{Hood, PressureMethod, SolveStats, Stage};
use crate::sph::fluid::Fluid;
use crate::sph::neighbors::PairList;
use crate::sph::reduce;
use crate::sph::setup::WcsphParams;
use crate::sph::{Real, Vec3};
use rayon::prelude::*;

/// The WCSPH pressure method: its parameters and the rates of the last step.
pub struct Wcsph {
    params: WcsphParams,
    pub drho: Vec<Real>,
    pub accel: Vec<Vec3>,
}

impl Wcsph {
    pub fn new(params: WcsphParams) -> Wcsph {
        Wcsph {
            params,
            drho: Vec::new(),
            accel: Vec::new(),
        }
    }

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

impl PressureMethod for Wcsph {
    fn sums_density(&self) -> bool {
        false
    }

    /// The acoustic limit dt <= cfl_acoustic h / (c0 + v_max).
    fn max_dt(&self, smoothing_length: Real, max_speed: Real) -> Option<Real> {
        let p = &self.params;
        Some(p.cfl_acoustic * smoothing_length / (p.sound_speed_m_s + max_speed))
    }

    /// Pressure from the EOS, v += dt a_p, rho += dt drho/dt.
    fn pressure_stage(&mut self, stage: &Stage<'_>, fluid: &mut Fluid, dt: Real) -> SolveStats {
        let rho0 = stage.rest_density;
        let params = self.params.clone();
        fluid
            .p
            .par_iter_mut()
            .zip(fluid.rho.par_iter())
            .for_each(|(pr, &r)| *pr = Wcsph::pressure(&params, r, rho0));
        self.rates(
            &stage.hood,
            &params,
            &fluid.rho,
            &fluid.p,
            &fluid.v,
            stage.mass,
            rho0,
            stage.smoothing_length,
        );
        let (a, d) = (&self.accel, &self.drho);
        fluid
            .v
            .par_iter_mut()
            .zip(a.par_iter())
            .for_each(|(v, &a)| *v += a * dt);
        fluid
            .rho
            .par_iter_mut()
            .zip(d.par_iter())
            .for_each(|(r, &d)| *r += d * dt);
        let n = fluid.len();
        let rho = &fluid.rho;
        let error = reduce::sum(n, |i| (rho[i] / rho0 - 1.0).abs()) / n.max(1) as Real;
        SolveStats {
            iterations: 0,
            error,
            skipped: false,
        }
    }

    fn wall_kappa(&self, fluid: &Fluid, i: usize, rest_density: Real) -> (Real, Real) {
        let (p, rho) = (fluid.p[i], fluid.rho[i]);
        (1.0, rest_density * p / (rho * rho))
    }
}
