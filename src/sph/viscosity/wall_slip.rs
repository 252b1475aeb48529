//! Visco-plastic wall slip ([`WallLaw::YieldSlip`]): the implicit tangential drag blocks that
//! replace the no-slip viscous wall term for the fluid particles touching a wall.
//!
//! # References
//! - [Murata1993] J. Murata, K. Suzuki, visco-plastic slip at walls (as used by [Li2019]).
//! - [Li2019] spec section 4: tau_w = tau_sy + eta_s v_slip; no slip below tau_sy.
//!
//! Each particle i with wall neighbours gets
//!   omega_i = sum_b V_b W_ib                 (its wall kernel weight, dimensionless)
//!   n_i     = normalised sum_b V_b |gf_ib| x_ib   (wall normal into the fluid)
//!   a_i     = omega_i V_i / ell              (its share of the wall area, m^2)
//! where ell = sum over a column of fluid layers of omega(z_k) dx (a length, computed once on the
//! lattice by [`wall_weight_length`]), so that the shares of a column over a plane wall add up
//! to the column's cross-section dx^2 and the total drag on a rigid block is exactly the slip
//! law times the contact area. The drag enters the viscous system m v - dt F = m v* as the block
//! dt a_i c_i (I - n_i n_i^T), c_i = eta_s + tau_sy / max(|v_t|, v_c) (a Picard linearisation:
//! |v_t| is the tangential speed of the predicted velocity v*).

use crate::sph::kernel::CubicSpline;
use crate::sph::neighbors::PairList;
use crate::sph::setup::WallLaw;
use crate::sph::{Real, Sym3, Vec3};
use rayon::prelude::*;

/// ell = sum_{k >= 0} omega((k + 1/2) dx) dx for a fluid lattice of spacing `dx` over a plane
/// wall of dummy particles of spacing `spacing` (layers at -(m + 1/2) spacing, as the scene
/// samples them), averaged over the in-plane offset of the two lattices.
pub fn wall_weight_length(kernel: &CubicSpline, dx: Real, spacing: Real) -> Real {
    const OFFSETS: usize = 4;
    let rs = kernel.support_radius();
    let n = (rs / spacing).ceil() as i64 + 1;
    let vol = spacing.powi(3);
    let mut ell = 0.0;
    let mut k = 0;
    loop {
        let z = (k as Real + 0.5) * dx;
        if z >= rs + spacing {
            break;
        }
        let mut om = 0.0;
        for o in 0..OFFSETS * OFFSETS {
            let (ox, oy) = (
                (o % OFFSETS) as Real / OFFSETS as Real * spacing,
                (o / OFFSETS) as Real / OFFSETS as Real * spacing,
            );
            for m in 0..n {
                let zb = -(m as Real + 0.5) * spacing;
                for i in -n..=n {
                    for j in -n..=n {
                        let d =
                            Vec3::new(i as Real * spacing + ox, j as Real * spacing + oy, zb - z);
                        om += vol * kernel.w(d.norm());
                    }
                }
            }
        }
        ell += om / (OFFSETS * OFFSETS) as Real * dx;
        k += 1;
    }
    ell
}

/// Everything the drag blocks need.
pub struct SlipInputs<'a> {
    pub boundary: &'a PairList,
    pub boundary_volume: &'a [Real],
    pub kernel: &'a CubicSpline,
    pub mass: Real,
    pub density: &'a [Real],
    /// Predicted velocity v*, m/s.
    pub velocity: &'a [Vec3],
    /// The velocity the drag coefficient is linearised at (v*, or the step's start velocity:
    /// `SolverParams::slip_drag_from_start_velocity`), m/s.
    pub slip_velocity: &'a [Vec3],
    pub dt: Real,
    /// [`wall_weight_length`], m.
    pub ell: Real,
    /// Positions, m, and the scene's exact distance field with the time (for exact normals;
    /// without one the normal is the kernel-weighted direction away from the wall particles).
    pub position: &'a [Vec3],
    pub distance: Option<&'a dyn crate::sph::DistanceField>,
    /// The distance of each particle to the nearest wall this step, m (the world's, computed
    /// for the rheology from the same field at the same positions and time).
    pub wall_distance: &'a [Real],
    pub time: Real,
    /// Particle spacing, m (the finite-difference step of the normal is 1e-3 of it).
    pub spacing: Real,
}

/// A particle's wall normal (zero without wall neighbours) and tangential drag dt a_i c_i, kg.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SlipBlock {
    pub normal: Vec3,
    pub drag: Real,
    /// Whether the particle is closer to the wall than half a spacing and its predicted
    /// velocity points into it (v* . n < 0): then the no-slip term's normal-normal part
    /// resists it.
    pub approaching: bool,
}

impl SlipBlock {
    /// The viscous system's wall block of the particle: the no-slip wall term's normal-normal
    /// stiffness k_nn on n n^T (into the wall only: `normal_stiffness(n)`, asked for only when
    /// the particle approaches) plus the slip drag in the tangent plane, k_nn n n^T + drag
    /// (I - n n^T); None without a wall normal.
    pub fn system_block(&self, normal_stiffness: impl FnOnce(Vec3) -> Real) -> Option<Sym3> {
        let nv = self.normal;
        if !(nv.norm2() > 0.0) {
            return None;
        }
        let knn = if self.approaching {
            normal_stiffness(nv)
        } else {
            0.0
        };
        let mut q = Sym3::default();
        q.add_outer(nv, knn - self.drag);
        q.add_identity(self.drag);
        Some(q)
    }
}

/// Fills `out[i]` with the particle's wall normal and drag (zero for particles without wall
/// neighbours). Leaves `out` empty for [`WallLaw::NoSlip`].
pub fn drag_blocks(inp: &SlipInputs<'_>, law: &WallLaw, out: &mut Vec<SlipBlock>) {
    let WallLaw::YieldSlip {
        yield_stress_pa: tau_sy,
        viscosity_pa_s_per_m: eta_s,
        creep_speed_m_s: v_c,
        ..
    } = *law
    else {
        out.clear();
        return;
    };
    let n = inp.velocity.len();
    out.resize(n, SlipBlock::default());
    out.par_chunks_mut(crate::sph::reduce::CHUNK)
        .zip(inp.boundary.chunks.par_iter())
        .enumerate()
        .for_each(|(c, (o, bc))| {
            let base = c * crate::sph::reduce::CHUNK;
            for (l, slot) in o.iter_mut().enumerate() {
                let i = base + l;
                let nb = bc.nbrs(l);
                if nb.is_empty() {
                    *slot = SlipBlock::default();
                    continue;
                }
                let mut omega = 0.0;
                let mut nrm = Vec3::ZERO;
                for k in 0..nb.len() {
                    let vb = inp.boundary_volume[nb.j[k] as usize];
                    let x = nb.x[k];
                    omega += vb * inp.kernel.w(x.norm());
                    nrm += x * (-nb.gf[k] * vb);
                }
                // exact normal: the gradient of the distance field (central differences);
                // "near": closer to the wall than half a spacing, where the lattice never puts
                // a particle (without a distance field: always)
                let mut near = true;
                if let Some(df) = inp.distance {
                    near = inp.wall_distance[i] < 0.5 * inp.spacing;
                    let (x, e, t) = (inp.position[i], 1e-3 * inp.spacing, inp.time);
                    let g = Vec3::new(
                        df.distance(x + Vec3::new(e, 0.0, 0.0), t)
                            - df.distance(x - Vec3::new(e, 0.0, 0.0), t),
                        df.distance(x + Vec3::new(0.0, e, 0.0), t)
                            - df.distance(x - Vec3::new(0.0, e, 0.0), t),
                        df.distance(x + Vec3::new(0.0, 0.0, e), t)
                            - df.distance(x - Vec3::new(0.0, 0.0, e), t),
                    );
                    if g.norm2() > 0.0 && g.is_finite() {
                        nrm = g;
                    }
                }
                let len = nrm.norm();
                if !(len > 0.0) || !(omega > 0.0) {
                    *slot = SlipBlock::default();
                    continue;
                }
                let nv = nrm * (1.0 / len);
                let v = inp.velocity[i];
                let vs = inp.slip_velocity[i];
                let vt = vs - nv * vs.dot(nv);
                let area = omega * inp.mass / inp.density[i] / inp.ell;
                *slot = SlipBlock {
                    normal: nv,
                    drag: inp.dt * area * (eta_s + tau_sy / vt.norm().max(v_c)),
                    approaching: v.dot(nv) < 0.0 && near,
                };
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wall_weight_length_is_about_half_the_support() {
        // omega(z) is about 0.5 on the wall surface and falls to 0 at 2h; on the lattice the
        // first layer (z = dx/2) carries most of it: ell is a fraction of dx
        let dx = 0.01;
        let k = CubicSpline::new(1.3 * dx);
        let ell = wall_weight_length(&k, dx, dx);
        assert!(ell > 0.1 * dx && ell < 0.5 * dx, "{ell}");
        // scales with dx
        let k2 = CubicSpline::new(1.3 * 0.02);
        let ell2 = wall_weight_length(&k2, 0.02, 0.02);
        assert!((ell2 / ell - 2.0).abs() < 1e-9, "{ell2} {ell}");
    }
}
