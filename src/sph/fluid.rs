//! The fluid particles' state: a structure of arrays (one `Vec` per attribute, salva's `Fluid`,
//! SPlisHSPlasH's `FluidModel`) whose one field list, in [`fluid_fields!`], makes the struct,
//! its construction, the permutation of the neighbour sort and the removal at outlets, so no
//! attribute can be left out of either. The methods' warm starts (DFSPH's kappa and kappa_v,
//! the viscosity solve's last correction) register in [`WarmStarts`], which moves with the
//! particles the same way.

use super::rheology::StateSlots;
use super::{Real, Vec3};
use rayon::prelude::*;

/// What a particle starts with; every other attribute starts at a constant.
#[derive(Clone, Copy, Debug)]
pub struct Seed {
    pub x: Vec3,
    pub v: Vec3,
    pub id: u32,
    pub rest_density: Real,
    pub state: StateSlots,
}

fn permute<T: Copy + Send + Sync>(v: &mut Vec<T>, perm: &[u32]) {
    let out: Vec<T> = perm.par_iter().map(|&k| v[k as usize]).collect();
    *v = out;
}

fn retain<T: Copy>(v: &mut Vec<T>, keep: &[bool]) {
    let mut k = keep.iter();
    v.retain(|_| *k.next().unwrap());
}

/// The one field list: `name: type = initial value from the particle's [`Seed`]`.
macro_rules! fluid_fields {
    ($( $(#[$doc:meta])* $name:ident : $ty:ty = $init:expr ),* $(,)?) => {
        /// Structure of arrays of the fluid particles (sorted by cell every step).
        #[derive(Clone, Debug, Default)]
        pub struct Fluid {
            $( $(#[$doc])* pub $name: Vec<$ty>, )*
            /// The methods' warm starts, moved with the particles.
            pub warm: WarmStarts,
        }

        impl Fluid {
            /// One particle per seed, no warm starts registered yet.
            pub fn new(seeds: &[Seed]) -> Fluid {
                Fluid {
                    $( $name: {
                        let init: fn(&Seed) -> $ty = $init;
                        seeds.iter().map(init).collect()
                    }, )*
                    warm: WarmStarts::default(),
                }
            }

            /// Reorders every attribute: particle k becomes particle `perm[k]`'s.
            pub fn permute(&mut self, perm: &[u32]) {
                $( permute(&mut self.$name, perm); )*
                self.warm.permute(perm);
            }

            /// Removes the particles whose `keep` is false from every attribute.
            pub fn retain(&mut self, keep: &[bool]) {
                $( retain(&mut self.$name, keep); )*
                self.warm.retain(keep);
            }
        }
    };
}

fluid_fields! {
    /// Position, m.
    x: Vec3 = |s| s.x,
    /// Velocity, m/s.
    v: Vec3 = |s| s.v,
    /// Stable particle id (index in the initial setup).
    id: u32 = |s| s.id,
    /// Density, kg/m^3.
    rho: Real = |s| s.rest_density,
    /// Pressure, Pa.
    p: Real = |_| 0.0,
    /// Apparent viscosity, Pa s.
    mu: Real = |_| 0.0,
    /// Shear rate, 1/s.
    shear_rate: Real = |_| 0.0,
    /// Distance to the nearest solid surface, m (infinite when not computed).
    wall_distance: Real = |_| Real::INFINITY,
    /// Path length, m.
    path: Real = |_| 0.0,
    /// Rheology state.
    state: StateSlots = |s| s.state,
}

impl Fluid {
    pub fn len(&self) -> usize {
        self.x.len()
    }
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    /// Registers a scalar warm start (zero for every particle).
    pub fn register_scalar(&mut self) -> ScalarWarm {
        self.warm.scalars.push(vec![0.0; self.len()]);
        ScalarWarm(self.warm.scalars.len() - 1)
    }
    /// Registers a vector warm start (zero for every particle).
    pub fn register_vector(&mut self) -> VectorWarm {
        self.warm.vectors.push(vec![Vec3::ZERO; self.len()]);
        VectorWarm(self.warm.vectors.len() - 1)
    }
}

/// Handle of a scalar warm start ([`Fluid::register_scalar`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ScalarWarm(usize);

/// Handle of a vector warm start ([`Fluid::register_vector`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VectorWarm(usize);

/// Per-particle arrays that methods keep from one step to the next, one per registration.
#[derive(Clone, Debug, Default)]
pub struct WarmStarts {
    scalars: Vec<Vec<Real>>,
    vectors: Vec<Vec<Vec3>>,
}

impl WarmStarts {
    pub fn scalar(&self, h: ScalarWarm) -> &[Real] {
        &self.scalars[h.0]
    }
    pub fn scalar_mut(&mut self, h: ScalarWarm) -> &mut [Real] {
        &mut self.scalars[h.0]
    }
    pub fn vector(&self, h: VectorWarm) -> &[Vec3] {
        &self.vectors[h.0]
    }
    pub fn vector_mut(&mut self, h: VectorWarm) -> &mut [Vec3] {
        &mut self.vectors[h.0]
    }
    fn permute(&mut self, perm: &[u32]) {
        self.scalars.iter_mut().for_each(|v| permute(v, perm));
        self.vectors.iter_mut().for_each(|v| permute(v, perm));
    }
    fn retain(&mut self, keep: &[bool]) {
        self.scalars.iter_mut().for_each(|v| retain(v, keep));
        self.vectors.iter_mut().for_each(|v| retain(v, keep));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every attribute and every warm start follows its particle through a permutation and a
    /// removal (an attribute left out of either would be misaligned).
    #[test]
    fn permutation_and_removal_move_every_attribute() {
        let seeds: Vec<Seed> = (0..5)
            .map(|i| Seed {
                x: Vec3::new(i as Real, 0.0, 0.0),
                v: Vec3::new(0.0, i as Real, 0.0),
                id: i,
                rest_density: 1000.0,
                state: StateSlots::default(),
            })
            .collect();
        let mut f = Fluid::new(&seeds);
        let (k, dv) = (f.register_scalar(), f.register_vector());
        for i in 0..5 {
            let r = i as Real;
            f.rho[i] = 1000.0 + r;
            f.p[i] = r;
            f.mu[i] = r;
            f.shear_rate[i] = r;
            f.wall_distance[i] = r;
            f.path[i] = r;
            f.state[i][0] = r;
            f.warm.scalar_mut(k)[i] = r;
            f.warm.vector_mut(dv)[i] = Vec3::new(r, r, r);
        }
        f.permute(&[3, 1, 4, 0, 2]);
        f.retain(&[true, false, true, true, true]);
        assert_eq!(f.id, vec![3, 4, 0, 2]);
        for i in 0..f.len() {
            let r = f.id[i] as Real;
            assert_eq!(f.x[i][0], r);
            assert_eq!(f.v[i][1], r);
            assert_eq!(f.rho[i], 1000.0 + r);
            for a in [&f.p, &f.mu, &f.shear_rate, &f.wall_distance, &f.path] {
                assert_eq!(a[i], r);
            }
            assert_eq!(f.state[i][0], r);
            assert_eq!(f.warm.scalar(k)[i], r);
            assert_eq!(f.warm.vector(dv)[i], Vec3::new(r, r, r));
        }
    }
}
