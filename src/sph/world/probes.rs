//! Probes: the per-output [`Sample`] (probe values, energy, outflow) and the pressure force on
//! chosen walls.

use super::*;

/// One output sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub time: Real,
    /// Cumulative mass removed through outlets, kg.
    pub outflow_mass: Real,
    /// Probe values (counts, or front positions in m), in setup order.
    pub probes: Vec<Real>,
    /// Total kinetic energy, J.
    pub kinetic_energy: Real,
    /// Largest particle speed, m/s.
    pub max_speed: Real,
    /// Average relative density error after the last step.
    pub density_error: Real,
    pub fluid_particles: usize,
    /// Deepest fluid particle centre behind a wall surface now, m (0 when none is).
    pub wall_penetration_m: Real,
    /// Particles put back on a wall surface so far (cumulative count; see
    /// [`SolverParams::wall_projection`]), and the deepest of them, m.
    pub wall_corrections: u64,
    pub wall_correction_max_m: Real,
}

impl World {
    /// Pressure force (N) that the fluid exerted on the boundary particles selected by
    /// `select(position, solid index)` in the last step: the reaction of the wall term of the
    /// pressure acceleration (mirror weight 2 of the DFSPH solvers, kappa of both solvers), or
    /// of the WCSPH boundary pressure term; with an extrapolated wall pressure
    /// ([`SolverParams::wall_pressure`]) its extra term too. Divided by the wall area it is the wall pressure.
    pub fn pressure_force_on(&self, select: &dyn Fn(Vec3, u32) -> bool) -> Vec3 {
        let f = &self.fluid;
        let bv = &self.boundary.volume;
        let (bx, bs) = (&self.boundary.x, &self.boundary.solid);
        let m = self.mass;
        let normals = &self.boundary_normal;
        let project = self.pressure.projects_wall_terms() && !normals.is_empty();
        let span_rule = self.pressure.wall_projection_span();
        let mut total = Vec3::ZERO;
        for (ci, ch) in self.boundary_pairs.chunks.iter().enumerate() {
            for l in 0..ch.offsets.len() - 1 {
                let i = ci * reduce::CHUNK + l;
                // kappa such that the wall acceleration is -w kappa sum_b V_b gradW_ib
                let (w, k) = self.pressure.wall_kappa(f, i, self.rest_density);
                let nb = ch.nbrs(l);
                let mut span = NormalSpan::default();
                if project && span_rule {
                    for q in 0..nb.len() {
                        span.add(normals[nb.j[q] as usize]);
                    }
                }
                for q in 0..nb.len() {
                    let b = nb.j[q] as usize;
                    if select(bx[b], bs[b]) {
                        // force on fluid: -m w k V_b gradW_ib; on the wall: the opposite
                        // (projected as the method projects it)
                        let g = nb.x[q] * (m * w * k * bv[b] * nb.gf[q]);
                        total += if project && !span_rule {
                            along_normal(normals[b], g)
                        } else {
                            span.project(g) // all of g when not projecting
                        };
                        if let Some(gi) = self.wall_gravity.get(i) {
                            // the extrapolated wall pressure's part (`wall_pressure`), whole
                            let x = nb.x[q];
                            total -= x * (m * bv[b] * nb.gf[q] * gi.dot(x));
                        }
                    }
                }
            }
        }
        total
    }

    /// The current sample (probes, energy, outflow).
    pub fn sample(&self) -> Sample {
        let f = &self.fluid;
        let n = f.len();
        let m = self.mass;
        let ke = reduce::sum(n, |i| 0.5 * m * f.v[i].norm2());
        let probes = self
            .probes
            .iter()
            .map(|p| match &p.kind {
                ProbeKind::CountPast(hs) => {
                    reduce::sum(n, |i| if hs.contains(f.x[i]) { 1.0 } else { 0.0 })
                }
                ProbeKind::Front {
                    origin,
                    direction,
                    within,
                } => {
                    let d = direction.normalized();
                    let (v, _) = reduce::max_with_index(n, |i| {
                        let x = f.x[i];
                        if within.as_ref().is_some_and(|w| !w.contains(x)) {
                            Real::NEG_INFINITY
                        } else {
                            (x - *origin).dot(d)
                        }
                    });
                    if v.is_finite() {
                        v
                    } else {
                        0.0
                    }
                }
                ProbeKind::CountSlow {
                    min,
                    max,
                    max_speed,
                } => {
                    let s2 = max_speed * max_speed;
                    reduce::sum(n, |i| {
                        let x = f.x[i];
                        let inside = (0..3).all(|a| x[a] >= min[a] && x[a] <= max[a]);
                        if inside && f.v[i].norm2() < s2 {
                            1.0
                        } else {
                            0.0
                        }
                    })
                }
            })
            .collect();
        Sample {
            time: self.time,
            outflow_mass: self.outflow_mass,
            probes,
            kinetic_energy: ke,
            max_speed: self.max_speed().0,
            density_error: self.last.density_error,
            fluid_particles: n,
            wall_penetration_m: self.wall_penetration(),
            wall_corrections: self.wall_corrections,
            wall_correction_max_m: self.wall_correction_max_m,
        }
    }
}
