//! Divergence checks (a run that blew up is a value, [`SphError::Diverged`]) and the test and
//! diagnostic access to the solver's operators.

use super::viscous::{strain_inputs, viscous_system};
use super::*;
use crate::sph::strain_rate;
use crate::sph::viscosity::stress_divergence::StressSystem;

/// Why a run stopped early with no usable result.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum SphError {
    #[error("simulation diverged at t = {time:.6} s: particle {particle}: {quantity} = {value}")]
    Diverged {
        time: Real,
        particle: u32,
        quantity: String,
        value: Real,
    },
    #[error("invalid solver setup: {0}")]
    Setup(String),
}

impl World {
    pub(super) fn check_state(&self) -> Result<(), SphError> {
        let f = &self.fluid;
        let (lo, hi) = (self.domain_min, self.domain_max);
        let per = self.grid.periodic;
        let bad =
            f.x.par_iter()
                .zip(f.v.par_iter())
                .enumerate()
                .find_first(|(_, (x, v))| {
                    !x.is_finite()
                        || !v.is_finite()
                        || (0..3).any(|a| !per[a] && (x[a] < lo[a] || x[a] > hi[a]))
                });
        if let Some((i, (x, v))) = bad {
            let id = f.id[i];
            return Err(if !v.is_finite() {
                SphError::Diverged {
                    time: self.time,
                    particle: id,
                    quantity: "velocity".into(),
                    value: v.norm(),
                }
            } else if !x.is_finite() {
                SphError::Diverged {
                    time: self.time,
                    particle: id,
                    quantity: "position".into(),
                    value: x.norm(),
                }
            } else {
                let a = (0..3).find(|&a| x[a] < lo[a] || x[a] > hi[a]).unwrap_or(0);
                SphError::Diverged {
                    time: self.time,
                    particle: id,
                    quantity: format!(
                        "position {} (left the domain [{}, {}])",
                        ["x", "y", "z"][a],
                        lo[a],
                        hi[a]
                    ),
                    value: x[a],
                }
            });
        }
        Ok(())
    }

    pub(super) fn diverged(&self, i: usize, quantity: &str, value: Real) -> SphError {
        let particle = self.fluid.id.get(i).copied().unwrap_or(0);
        SphError::Diverged {
            time: self.time,
            particle,
            quantity: quantity.into(),
            value,
        }
    }

    /// Test and diagnostic access: the stress-divergence viscous operator K v (force times -dt,
    /// N s; `viscosity::stress_divergence`) of the velocity field `v(position)`, with the
    /// particle ids, at the current positions (neighbours, wall distances and the apparent
    /// viscosity refreshed with the current velocities; dt = `dt`).
    pub fn stress_divergence_operator(
        &mut self,
        v: &dyn Fn(Vec3) -> Vec3,
        dt: Real,
    ) -> Vec<(u32, Vec3)> {
        self.neighbor_search();
        self.update_rheology(dt, false);
        strain_rate::strain_operator(&strain_inputs!(self), &mut self.viscosity.strain_op);
        let x: Vec<Vec3> = self.fluid.x.iter().map(|&p| v(p)).collect();
        let sys = StressSystem {
            viscous: viscous_system!(self, dt, &[]),
            strain: &self.viscosity.strain_op,
            stabilisation: 0.0,
        };
        let kx = self
            .viscosity
            .stress_divergence
            .operator_times(&sys, &self.params.viscosity, &x);
        self.fluid.id.iter().copied().zip(kx).collect()
    }

    /// Test and diagnostic access: the strain-rate tensor of every fluid particle at the current
    /// positions and velocities (neighbour search and wall distances refreshed), with the
    /// particle ids, in the world's current order.
    pub fn current_strain_rates(&mut self) -> Vec<(u32, Sym3)> {
        self.neighbor_search();
        self.update_wall_distance();
        let mut d = Vec::new();
        strain_rate::strain_rates(&strain_inputs!(self), &self.fluid.v, &mut d);
        self.fluid.id.iter().copied().zip(d).collect()
    }
}
