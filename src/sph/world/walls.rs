//! Walls: gates (solids removed at their time), boundary depths, and the backstop that keeps
//! fluid particle centres out of the solids.

use super::*;

impl World {
    /// [`SolverParams::wall_pressure`]: the acceleration g'_i each particle's extrapolated wall
    /// pressure uses this step (g, or g minus the particle's acceleration over the last step,
    /// from the step's start velocities), after the neighbour search's permutation.
    pub(super) fn wall_pressure_gravity(&mut self, last_dt: Real) {
        let g = self.gravity;
        let n = self.fluid.len();
        self.wall_gravity.clear();
        match self.params.wall_pressure {
            WallPressure::Mirror => {}
            WallPressure::Hydrostatic => self.wall_gravity.resize(n, g),
            WallPressure::Pressure => {
                // grad p / rho0 = -a_p (the last step's); g before the first step
                let h = self.pressure_accel.expect("registered with Pressure");
                let a = self.fluid.warm.vector(h);
                if last_dt > 0.0 {
                    self.wall_gravity
                        .par_extend(a.par_iter().map(|&a| a * -1.0));
                } else {
                    self.wall_gravity.resize(n, g);
                }
                self.scratch_pacc.clear();
                self.scratch_pacc.resize(n, Vec3::ZERO);
            }
            WallPressure::Relative => {
                let h = self.start_velocity.expect("registered with Relative");
                let inv = if last_dt > 0.0 { 1.0 / last_dt } else { 0.0 };
                let f = &mut self.fluid;
                let (v, prev) = (&f.v, f.warm.vector(h));
                self.wall_gravity
                    .par_extend(v.par_iter().zip(prev.par_iter()).map(|(&v, &p)| {
                        if inv > 0.0 {
                            g - (v - p) * inv
                        } else {
                            g
                        }
                    }));
                f.warm.vector_mut(h).copy_from_slice(&f.v);
            }
        }
    }

    /// The extrapolated wall pressure's acceleration, a_i = sum_b V_b (g'_i . x_ib) gradW_ib
    /// (= -sum_b V_b (g'_i . (x_b - x_i)) gradW_ib; the full kernel gradient, not projected on
    /// the wall normal: along a side wall this term is the support), into `scratch_wall_accel`.
    pub(super) fn wall_pressure_acceleration(&mut self) {
        let n = self.fluid.len();
        self.scratch_wall_accel.resize(n, Vec3::ZERO);
        let (gv, bv) = (&self.wall_gravity, &self.boundary.volume);
        PairList::gather2(
            &mut self.scratch_wall_accel,
            &self.fluid_pairs,
            &self.boundary_pairs,
            |i, _, nb| {
                let gi = gv[i];
                let mut a = Vec3::ZERO;
                for q in 0..nb.len() {
                    let x = nb.x[q];
                    a += x * (bv[nb.j[q] as usize] * nb.gf[q] * gi.dot(x));
                }
                a
            },
        );
    }

    /// Gates: remove solids whose time has come, and rebuild the boundary.
    pub(super) fn update_solids(&mut self) {
        let mut changed = false;
        for (k, s) in self.solids.iter().enumerate() {
            if self.solid_present[k] && s.remove_at_s.is_some_and(|t| self.time >= t - 1e-12) {
                self.solid_present[k] = false;
                changed = true;
            }
        }
        if changed {
            self.boundary = Boundary::new(
                &self.grid,
                self.boundary_volume_m3,
                self.rest_density,
                &self.all_boundary_x,
                &self.all_boundary_solid,
                &self.solid_present,
            );
            self.update_boundary_depth();
        }
    }

    /// Depth of the boundary particles behind the surface of the solids present now.
    /// With them, each boundary particle's wall normal: the direction that brings it back onto
    /// the surface it stands behind (zero where it stands behind none).
    pub(super) fn update_boundary_depth(&mut self) {
        self.boundary_depth.clear();
        self.boundary_normal.clear();
        if let Some(df) = &self.distance {
            let t = self.time;
            self.boundary_depth
                .par_extend(self.boundary.x.par_iter().map(|&x| df.distance(x, t)));
            self.boundary_normal
                .par_extend(
                    self.boundary
                        .x
                        .par_iter()
                        .map(|&x| match df.push_out(x, t) {
                            Some(c) if c.norm() > 0.0 && c.is_finite() => c * (1.0 / c.norm()),
                            _ => Vec3::ZERO,
                        }),
                );
        }
    }

    /// Puts every particle centre that crossed a wall surface this step back onto it (a
    /// thousandth of a spacing on the fluid side) and removes the part of its velocity pointing
    /// into the wall. The boundary particles' pressure keeps almost all material off the walls;
    /// this is the backstop for the few that a step carries through (fast splashes, sharp
    /// corners, thin bars), so that no fluid ever sits inside a solid, where it would be seen by
    /// neighbours on the far side of a wall. Counted in [`Sample::wall_corrections`].
    /// Off with [`SolverParams::wall_projection`] = false (then only measured).
    pub(super) fn keep_out_of_walls(&mut self) {
        let Some(df) = self.distance.as_deref() else {
            return;
        };
        if !self.params.wall_projection {
            return;
        }
        let (t, margin, grid) = (self.time, 1e-3 * self.spacing, &self.grid);
        let f = &mut self.fluid;
        let mut depth = std::mem::take(&mut self.scratch_depth);
        depth.clear();
        depth.resize(f.len(), 0.0);
        f.x.par_iter_mut()
            .zip(f.v.par_iter_mut())
            .zip(depth.par_iter_mut())
            .for_each(|((x, v), d)| {
                if let Some(c) = df.push_out(*x, t) {
                    let len = c.norm();
                    if len > 0.0 {
                        let n = c / len;
                        *x = grid.wrap(*x + n * (len + margin));
                        let vn = v.dot(n);
                        if vn < 0.0 {
                            *v -= n * vn;
                        }
                        *d = len;
                    }
                }
            });
        let count = reduce::sum(depth.len(), |i| if depth[i] > 0.0 { 1.0 } else { 0.0 });
        let (deepest, _) = reduce::max_with_index(depth.len(), |i| depth[i]);
        self.wall_corrections += count as u64;
        self.wall_correction_max_m = self.wall_correction_max_m.max(deepest.max(0.0));
        self.scratch_depth = depth;
    }

    /// The deepest fluid particle centre behind a wall surface, m (0 when none is).
    pub fn wall_penetration(&self) -> Real {
        let Some(df) = self.distance.as_deref() else {
            return 0.0;
        };
        let (x, t) = (&self.fluid.x, self.time);
        let (d, _) =
            reduce::max_with_index(x.len(), |i| df.push_out(x[i], t).map_or(0.0, |c| c.norm()));
        d.max(0.0)
    }
}
