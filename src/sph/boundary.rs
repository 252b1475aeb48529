//! Static boundary particles: dummy particles filling the solid within one support radius of
//! its surface [Adami2012], each standing for the volume it was sampled with, sorted by cell.

use super::neighbors::{CellIndex, Grid};
use super::{Real, Vec3};

#[derive(Clone, Debug, Default)]
pub struct Boundary {
    /// Positions, m, sorted by cell.
    pub x: Vec<Vec3>,
    /// Solid index of each particle.
    pub solid: Vec<u32>,
    /// Volume V_b, m^3.
    pub volume: Vec<Real>,
    /// rho0 V_b: the mass a boundary particle stands for in density sums, kg.
    pub mass: Vec<Real>,
    pub cells: CellIndex,
}

impl Boundary {
    /// Builds from positions, keeping only the particles whose solid is `present`.
    pub fn new(
        grid: &Grid,
        volume_m3: Real,
        rho0: Real,
        x: &[Vec3],
        solid: &[u32],
        present: &[bool],
    ) -> Boundary {
        let (xs, ss): (Vec<Vec3>, Vec<u32>) = x
            .iter()
            .zip(solid)
            .filter(|(_, &s)| present[s as usize])
            .map(|(&p, &s)| (p, s))
            .unzip();
        let mut cells = CellIndex::default();
        let (mut keys, mut perm) = (Vec::new(), Vec::new());
        cells.sort(grid, &xs, &mut keys, &mut perm);
        let x: Vec<Vec3> = perm.iter().map(|&p| xs[p as usize]).collect();
        let solid: Vec<u32> = perm.iter().map(|&p| ss[p as usize]).collect();
        let volume = vec![volume_m3; x.len()];
        let mass = volume.iter().map(|v| v * rho0).collect();
        Boundary {
            x,
            solid,
            volume,
            mass,
            cells,
        }
    }
}
