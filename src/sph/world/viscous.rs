//! The viscous stages: the rheology (strain rate -> apparent viscosity) and the implicit
//! viscosity solve ([Weiler2018] Laplacian or the stress divergence, with wall slip).

use super::*;
use crate::sph::fluid::VectorWarm;
use crate::sph::rheology::RheologyInput;
use crate::sph::strain_rate;
use crate::sph::viscosity::deferred_stress::{self, DeferredInputs};
use crate::sph::viscosity::stress_divergence::{StressDivergence, StressSystem};
use crate::sph::viscosity::wall_slip::{self, SlipBlock};
use crate::sph::viscosity::weiler2018::{self, Weiler2018};
use crate::sph::viscosity::VelocitySolver;

/// The strain-rate inputs of a world, borrowing its fields one by one.
macro_rules! strain_inputs {
    ($w:expr) => {
        $crate::sph::strain_rate::StrainInputs {
            hood: hood!($w),
            boundary_depth: &$w.boundary_depth,
            density: &$w.fluid.rho,
            wall_distance: &$w.fluid.wall_distance,
            mass: $w.mass,
            spacing: $w.spacing,
            wall_law: &$w.params.viscosity.wall_law,
        }
    };
}
pub(super) use strain_inputs;

/// The viscous system of a world's step of `dt` with the wall-slip blocks `drag`, borrowing
/// its fields one by one (so the solvers and the velocities can be borrowed mutably beside it).
macro_rules! viscous_system {
    ($w:expr, $dt:expr, $drag:expr) => {
        $crate::sph::viscosity::ViscousSystem {
            hood: hood!($w),
            mass: $w.mass,
            density: &$w.fluid.rho,
            viscosity: &$w.fluid.mu,
            smoothing_length: $w.kernel.smoothing_length(),
            dt: $dt,
            correction: $w.viscosity.lattice_correction,
            wall_drag: $drag,
            positions: &$w.fluid.x,
            spacing: $w.spacing,
        }
    };
}
pub(super) use viscous_system;

/// The implicit viscosity method: both operators' assembly, the velocity solve they share, the
/// warm start (last step's correction, registered in the fluid) and scratch.
pub(super) struct ImplicitViscosity {
    pub(super) laplacian: Weiler2018,
    pub(super) stress_divergence: StressDivergence,
    pub(super) solver: VelocitySolver,
    /// Last viscosity correction (warm start), m/s.
    pub(super) warm: VectorWarm,
    /// Multiplier of the Laplacian ([`weiler2018::lattice_correction`]).
    pub(super) lattice_correction: Real,
    /// [`wall_slip::wall_weight_length`] (0 when walls are no-slip).
    pub(super) wall_ell: Real,
    pub(super) drag: Vec<SlipBlock>,
    /// C_i and E_i of the strain-rate operator (stress-divergence viscosity only).
    pub(super) strain_op: Vec<(Sym3, Vec3)>,
    /// The deferred correction of this step, m/s^2 (deferred stress divergence only).
    pub(super) deferred: Vec<Vec3>,
    /// Corrected velocity gradients of this step, 1/s (deferred stress divergence only).
    pub(super) gradient: Vec<[[Real; 3]; 3]>,
    /// Scratch of the deferred correction: tau_i / rho_0^2 per particle.
    pub(super) stress: Vec<Sym3>,
}

impl ImplicitViscosity {
    pub(super) fn new(
        kernel: &CubicSpline,
        spacing: Real,
        boundary_volume_m3: Real,
        wall_law: &WallLaw,
        fluid: &mut Fluid,
    ) -> ImplicitViscosity {
        let wall_ell = match wall_law {
            WallLaw::NoSlip => 0.0,
            WallLaw::YieldSlip { .. } => {
                wall_slip::wall_weight_length(kernel, spacing, boundary_volume_m3.cbrt())
            }
        };
        ImplicitViscosity {
            laplacian: Weiler2018::default(),
            stress_divergence: StressDivergence::default(),
            solver: VelocitySolver::default(),
            warm: fluid.register_vector(),
            lattice_correction: weiler2018::lattice_correction(kernel, spacing),
            wall_ell,
            drag: Vec::new(),
            strain_op: Vec::new(),
            deferred: Vec::new(),
            gradient: Vec::new(),
            stress: Vec::new(),
        }
    }
}

impl World {
    /// Each particle's distance to the nearest wall surface, from the scene's distance field
    /// (left as it is without one).
    pub(super) fn update_wall_distance(&mut self) {
        if let Some(df) = &self.distance {
            let t = self.time;
            let x = &self.fluid.x;
            self.fluid
                .wall_distance
                .par_iter_mut()
                .zip(x.par_iter())
                .for_each(|(d, &x)| *d = df.distance(x, t));
        }
    }

    /// Strain rate, wall distance and apparent viscosity per particle (the rheology plug-in).
    /// With `viscous`, the strain rate from the last step's velocity before its pressure
    /// correction ([`SolverParams::rheology_from_viscous_velocity`]).
    pub(super) fn update_rheology(&mut self, dt: Real, viscous: bool) {
        self.update_wall_distance();
        let mut d_tensor = std::mem::take(&mut self.scratch_strain);
        let deferred = match self.params.viscosity.operator {
            ViscosityOperator::StressDivergenceDeferred { stabilisation } => Some(stabilisation),
            _ => None,
        };
        let v = match self.viscous_velocity {
            Some(h) if viscous => self.fluid.warm.vector(h),
            _ => &self.fluid.v,
        };
        if deferred.is_some() {
            // the full gradients (the correction needs them), D_i their symmetric parts
            let lg = &mut self.viscosity.gradient;
            strain_rate::velocity_gradients(&strain_inputs!(self), v, lg);
            d_tensor.clear();
            d_tensor.par_extend(lg.par_iter().map(Sym3::sym_of));
        } else {
            strain_rate::strain_rates(&strain_inputs!(self), v, &mut d_tensor);
        }
        let rh = self.rheology.as_ref();
        let (time, rho0) = (self.time, self.rest_density);
        let mut smoothed = std::mem::take(&mut self.scratch_pressure);
        if self.params.rheology_pressure_smoothing {
            let raw: &[Real] = match self.pressure_mean {
                Some(h) => self.fluid.warm.scalar(h),
                None => &self.fluid.p,
            };
            let k = &self.kernel;
            let w0 = k.w(0.0);
            smoothed.resize(raw.len(), 0.0);
            PairList::gather2(
                &mut smoothed,
                &self.fluid_pairs,
                &self.boundary_pairs,
                |i, nf, _| {
                    let (mut s, mut w) = (w0 * raw[i], w0);
                    for q in 0..nf.len() {
                        let wq = k.w(nf.x[q].norm());
                        s += wq * raw[nf.j[q] as usize];
                        w += wq;
                    }
                    s / w
                },
            );
        }
        let f = &mut self.fluid;
        let pressure: &[Real] = if self.params.rheology_pressure_smoothing {
            &smoothed
        } else {
            match self.pressure_mean {
                Some(h) => f.warm.scalar(h),
                None => &f.p,
            }
        };
        f.mu.par_iter_mut()
            .zip(f.shear_rate.par_iter_mut())
            .zip(f.state.par_iter_mut())
            .enumerate()
            .for_each(|(i, ((mu, gd), st))| {
                let d = d_tensor[i];
                *gd = (2.0 * d.ddot_self()).sqrt();
                let inp = RheologyInput {
                    position: f.x[i],
                    velocity: f.v[i],
                    strain_rate: d,
                    shear_rate: *gd,
                    pressure: pressure[i],
                    wall_distance: f.wall_distance[i],
                    path_length: f.path[i],
                    dt,
                    time,
                    rest_density: rho0,
                };
                *mu = rh.apparent_viscosity(&inp, st);
            });
        self.scratch_strain = d_tensor;
        self.scratch_pressure = smoothed;
        if let Some(stabilisation) = deferred {
            self.deferred_correction(stabilisation);
        }
    }

    /// The deferred stress-divergence correction at this step's start velocity, from the
    /// strain rates and viscosities the rheology just computed ([`deferred_stress`]).
    fn deferred_correction(&mut self, stabilisation: Real) {
        let inputs = DeferredInputs {
            hood: hood!(self),
            mass: self.mass,
            rest_density: self.rest_density,
            density: &self.fluid.rho,
            viscosity: &self.fluid.mu,
            velocity_gradient: &self.viscosity.gradient,
            velocity: &self.fluid.v,
            smoothing_length: self.kernel.smoothing_length(),
            laplacian_correction: self.viscosity.lattice_correction,
            boundary_factor: self.params.viscosity.boundary_factor,
            no_slip_walls: matches!(self.params.viscosity.wall_law, WallLaw::NoSlip),
            stabilisation,
        };
        let (stress, out) = (&mut self.viscosity.stress, &mut self.viscosity.deferred);
        deferred_stress::correction(&inputs, stress, out);
    }

    /// The implicit viscosity solve, [`SolverParams::slip_drag_passes`] times where a
    /// wall-slip law acts, each pass after the first from the same velocity with the drag
    /// linearised at the last pass's solution. Returns CG iterations.
    pub(super) fn viscosity_solve(&mut self, dt: Real) -> usize {
        let passes = self.params.slip_drag_passes.max(1);
        if passes == 1 {
            return self.viscosity_solve_once(dt, false);
        }
        let mut start = std::mem::take(&mut self.scratch_slip_start);
        start.clear();
        start.extend_from_slice(&self.fluid.v);
        let mut it = self.viscosity_solve_once(dt, false);
        for _ in 1..passes {
            if self.viscosity.drag.is_empty() {
                break;
            }
            // the last pass's solution becomes the drag's velocity; restart from `start`
            std::mem::swap(&mut self.scratch_slip_v, &mut self.fluid.v);
            self.fluid.v.clear();
            self.fluid.v.extend_from_slice(&start);
            it += self.viscosity_solve_once(dt, true);
        }
        self.scratch_slip_start = start;
        it
    }

    /// One implicit viscosity solve; with `at_last_pass` the wall-slip drag is linearised at
    /// `scratch_slip_v` (the last pass's solution).
    fn viscosity_solve_once(&mut self, dt: Real, at_last_pass: bool) -> usize {
        let mut drag = std::mem::take(&mut self.viscosity.drag);
        wall_slip::drag_blocks(
            &wall_slip::SlipInputs {
                boundary: &self.boundary_pairs,
                boundary_volume: &self.boundary.volume,
                kernel: &self.kernel,
                mass: self.mass,
                density: &self.fluid.rho,
                velocity: &self.fluid.v,
                slip_velocity: if at_last_pass {
                    &self.scratch_slip_v
                } else if self.params.slip_drag_from_start_velocity {
                    &self.scratch_vn
                } else {
                    &self.fluid.v
                },
                dt,
                ell: self.viscosity.wall_ell,
                position: &self.fluid.x,
                distance: self.distance.as_deref(),
                wall_distance: &self.fluid.wall_distance,
                time: self.time,
                spacing: self.spacing,
            },
            &self.params.viscosity.wall_law,
            &mut drag,
        );
        let it = if self.fluid.mu.iter().all(|&m| m == 0.0) && drag.is_empty() {
            0
        } else {
            let operator = self.params.viscosity.operator;
            match operator {
                ViscosityOperator::StressDivergenceDeferred { .. } => {
                    // v* += dt (1 - f)(a^SD - a^L)(v^n), then the Laplacian solve
                    self.fluid
                        .v
                        .par_iter_mut()
                        .zip(self.viscosity.deferred.par_iter())
                        .for_each(|(v, &a)| *v += a * dt);
                }
                ViscosityOperator::StressDivergence { .. } => {
                    let op = &mut self.viscosity.strain_op;
                    strain_rate::strain_operator(&strain_inputs!(self), op);
                }
                ViscosityOperator::Laplacian => {}
            }
            let sys = viscous_system!(self, dt, &drag);
            let params = &self.params.viscosity;
            let vs = &mut self.viscosity;
            let (v, dv) = (&mut self.fluid.v, self.fluid.warm.vector_mut(vs.warm));
            match operator {
                ViscosityOperator::Laplacian
                | ViscosityOperator::StressDivergenceDeferred { .. } => {
                    let mut op = vs.laplacian.system(&sys, params);
                    vs.solver.solve(&mut op, self.mass, params, v, dv).0
                }
                ViscosityOperator::StressDivergence { stabilisation } => {
                    let sys = StressSystem {
                        viscous: sys,
                        strain: &vs.strain_op,
                        stabilisation,
                    };
                    let mut op = vs.stress_divergence.system(&sys, params);
                    vs.solver.solve(&mut op, self.mass, params, v, dv).0
                }
            }
        };
        self.viscosity.drag = drag;
        it
    }
}
