//! Uniform-grid neighbour search into chunked CSR lists.
//!
//! Fluid particles are reordered by cell every step (memory locality), so the particles of one
//! cell are contiguous. Each [`CHUNK`] of consecutive particles owns its own CSR block (offsets,
//! neighbour index, x_ij, (dW/dr)/r), so building and every later gather loop run in parallel
//! over chunks with no copy, no atomics and a result independent of the thread count. The
//! neighbours of one particle are visited in a fixed cell order. A naive O(N^2) search stays
//! as the test oracle.

use super::kernel::CubicSpline;
use super::reduce::CHUNK;
use super::{Real, Vec3};
use rayon::prelude::*;
use std::ops::Range;

/// A uniform grid over the domain with cells no smaller than the support radius.
#[derive(Clone, Debug)]
pub struct Grid {
    pub origin: Vec3,
    pub inv_cell: [Real; 3],
    pub dims: [usize; 3],
    pub periodic: [bool; 3],
    /// Domain length along each axis, m (the period along periodic axes).
    pub length: Vec3,
}

impl Grid {
    /// Grid over [min, max] with cells >= `support_radius`. Periodic axes need at least 3 cells.
    pub fn new(
        min: Vec3,
        max: Vec3,
        support_radius: Real,
        periodic: [bool; 3],
    ) -> Result<Grid, String> {
        let mut dims = [1usize; 3];
        let mut inv_cell = [0.0; 3];
        let length = max - min;
        for d in 0..3 {
            let l = length[d];
            if !(l > 0.0) {
                return Err(format!("domain has zero or negative extent along axis {d}"));
            }
            if periodic[d] {
                let n = (l / support_radius).floor() as usize;
                if n < 3 {
                    return Err(format!(
                        "periodic length {l} m along axis {d} is shorter than 3 support radii ({} m)",
                        3.0 * support_radius
                    ));
                }
                dims[d] = n;
                inv_cell[d] = n as Real / l;
            } else {
                dims[d] = ((l / support_radius).ceil() as usize).max(1);
                inv_cell[d] = 1.0 / support_radius;
            }
        }
        Ok(Grid {
            origin: min,
            inv_cell,
            dims,
            periodic,
            length,
        })
    }

    pub fn num_cells(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    /// Integer cell coordinates of a point, clamped into the grid.
    #[inline]
    pub fn cell_coords(&self, x: Vec3) -> [usize; 3] {
        let mut c = [0usize; 3];
        for d in 0..3 {
            let f = ((x[d] - self.origin[d]) * self.inv_cell[d]).floor();
            c[d] = if f <= 0.0 {
                0
            } else {
                (f as usize).min(self.dims[d] - 1)
            };
        }
        c
    }

    #[inline]
    pub fn linear(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    #[inline]
    pub fn cell_of(&self, x: Vec3) -> usize {
        self.linear(self.cell_coords(x))
    }

    /// x_i - x_j with the minimum-image convention along periodic axes.
    #[inline(always)]
    pub fn delta(&self, xi: Vec3, xj: Vec3) -> Vec3 {
        let mut d = xi - xj;
        for a in 0..3 {
            if self.periodic[a] {
                let l = self.length[a];
                if d[a] > 0.5 * l {
                    d[a] -= l;
                } else if d[a] < -0.5 * l {
                    d[a] += l;
                }
            }
        }
        d
    }

    /// Wraps a position into the domain along periodic axes.
    #[inline]
    pub fn wrap(&self, mut x: Vec3) -> Vec3 {
        for a in 0..3 {
            if self.periodic[a] {
                let l = self.length[a];
                let o = self.origin[a];
                x[a] = o + (x[a] - o).rem_euclid(l);
                if x[a] >= o + l {
                    x[a] = o;
                }
            }
        }
        x
    }

    /// The cells around cell `c` as up to 27 inclusive ranges of linear cell indices, runs of
    /// cells consecutive along x merged into one range (particles sorted by cell are then one
    /// contiguous slice per range). Fixed order; wrapped along periodic axes.
    #[inline]
    pub fn stencil_rows(&self, c: [usize; 3], out: &mut [(usize, usize); 27]) -> usize {
        let mut n = 0;
        let axis = |d: usize, out: &mut [usize; 3]| -> usize {
            let mut cnt = 0;
            for off in [-1i64, 0, 1] {
                let v = c[d] as i64 + off;
                let dim = self.dims[d] as i64;
                if self.periodic[d] {
                    out[cnt] = v.rem_euclid(dim) as usize;
                    cnt += 1;
                } else if v >= 0 && v < dim {
                    out[cnt] = v as usize;
                    cnt += 1;
                }
            }
            cnt
        };
        let (mut ys, mut zs) = ([0usize; 3], [0usize; 3]);
        let (ny, nz) = (axis(1, &mut ys), axis(2, &mut zs));
        let cx = c[0] as i64;
        let dimx = self.dims[0] as i64;
        for &z in &zs[..nz] {
            for &y in &ys[..ny] {
                let row = (z * self.dims[1] + y) * self.dims[0];
                if !self.periodic[0] || (cx >= 1 && cx + 1 < dimx) {
                    let lo = (cx - 1).max(0) as usize;
                    let hi = (cx + 1).min(dimx - 1) as usize;
                    out[n] = (row + lo, row + hi);
                    n += 1;
                } else {
                    for off in [-1i64, 0, 1] {
                        let x = (cx + off).rem_euclid(dimx) as usize;
                        out[n] = (row + x, row + x);
                        n += 1;
                    }
                }
            }
        }
        n
    }

    /// A lower bound of the squared distance from `x` (in cell `c`) to any point sorted into the
    /// row of cells that starts at linear index `row_start` (a range of [`Grid::stencil_rows`]):
    /// the distances along y and z to the faces of `x`'s cell that the row lies beyond. Only
    /// for grids without periodic axes (where a row is never wrapped). A point in a cell below
    /// lies below the cell's lower face, one above at or above its upper face (clamped points
    /// only ever fall into the first and the last cell, outside the faces in between).
    #[inline]
    pub fn row_distance2(&self, x: Vec3, c: [usize; 3], row_start: usize) -> Real {
        let y = (row_start / self.dims[0]) % self.dims[1];
        let z = row_start / (self.dims[0] * self.dims[1]);
        let mut d2 = 0.0;
        for (axis, cell) in [(1, y), (2, z)] {
            let own = c[axis];
            let face = if cell < own {
                own
            } else if cell > own {
                own + 1
            } else {
                continue;
            };
            let d = (self.origin[axis] + face as Real / self.inv_cell[axis]) - x[axis];
            d2 += d * d;
        }
        d2
    }

    /// The up-to-27 cells around cell `c` (fixed order; wrapped along periodic axes).
    #[inline]
    pub fn stencil(&self, c: [usize; 3], out: &mut [usize; 27]) -> usize {
        let mut n = 0;
        let mut idx = [[0usize; 3]; 3];
        let mut cnt = [0usize; 3];
        for d in 0..3 {
            for off in [-1i64, 0, 1] {
                let v = c[d] as i64 + off;
                let dim = self.dims[d] as i64;
                let w = if self.periodic[d] {
                    Some(v.rem_euclid(dim))
                } else if v >= 0 && v < dim {
                    Some(v)
                } else {
                    None
                };
                if let Some(w) = w {
                    idx[d][cnt[d]] = w as usize;
                    cnt[d] += 1;
                }
            }
        }
        for &z in &idx[2][..cnt[2]] {
            for &y in &idx[1][..cnt[1]] {
                for &x in &idx[0][..cnt[0]] {
                    out[n] = self.linear([x, y, z]);
                    n += 1;
                }
            }
        }
        n
    }
}

/// Points sorted by cell: `cell_start[c]..cell_start[c+1]` are the (sorted) indices in cell c.
#[derive(Clone, Debug, Default)]
pub struct CellIndex {
    pub cell_start: Vec<u32>,
}

impl CellIndex {
    /// Stable counting sort of `points` by cell; returns the permutation (new -> old).
    pub fn sort(&mut self, grid: &Grid, points: &[Vec3], keys: &mut Vec<u32>, perm: &mut Vec<u32>) {
        let nc = grid.num_cells();
        keys.clear();
        keys.par_extend(points.par_iter().map(|&x| grid.cell_of(x) as u32));
        self.cell_start.clear();
        self.cell_start.resize(nc + 1, 0);
        for &k in keys.iter() {
            self.cell_start[k as usize + 1] += 1;
        }
        for c in 0..nc {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        perm.clear();
        perm.resize(points.len(), 0);
        let mut next: Vec<u32> = self.cell_start[..nc].to_vec();
        for (i, &k) in keys.iter().enumerate() {
            let slot = &mut next[k as usize];
            perm[*slot as usize] = i as u32;
            *slot += 1;
        }
    }

    #[inline]
    pub fn range(&self, cell: usize) -> std::ops::Range<usize> {
        self.cell_start[cell] as usize..self.cell_start[cell + 1] as usize
    }
}

/// The CSR neighbour block of one chunk of consecutive particles.
#[derive(Clone, Debug, Default)]
pub struct PairChunk {
    /// offsets[l]..offsets[l+1] are the pairs of particle (chunk start + l).
    pub offsets: Vec<u32>,
    pub j: Vec<u32>,
    /// x_i - x_j (minimum image), m.
    pub x: Vec<Vec3>,
    /// (dW/dr)/r at |x_ij|, 1/m^5: grad W_ij = gf * x_ij.
    pub gf: Vec<Real>,
}

/// Neighbours of one particle, as slices into its chunk.
#[derive(Clone, Copy)]
pub struct Nbrs<'a> {
    pub j: &'a [u32],
    pub x: &'a [Vec3],
    pub gf: &'a [Real],
}

impl<'a> Nbrs<'a> {
    #[inline(always)]
    pub fn len(&self) -> usize {
        self.j.len()
    }
    #[inline(always)]
    pub fn is_empty(&self) -> bool {
        self.j.is_empty()
    }
}

/// Neighbour lists of all particles of one kind against one set of points (fluid or boundary).
#[derive(Clone, Debug, Default)]
pub struct PairList {
    pub chunks: Vec<PairChunk>,
}

/// Neighbourhood of the fluid: fluid-fluid and fluid-boundary pairs, boundary volumes.
#[derive(Clone, Copy)]
pub struct Hood<'a> {
    pub fluid: &'a PairList,
    pub boundary: &'a PairList,
    /// Boundary particle volumes V_b, m^3 [Akinci2012].
    pub boundary_volume: &'a [Real],
    /// Unit normal of the wall surface each boundary particle stands behind, into the fluid
    /// (zero where unknown); empty without the scene's distance field.
    pub boundary_normal: &'a [Vec3],
}

impl PairChunk {
    #[inline(always)]
    pub fn nbrs(&self, local: usize) -> Nbrs<'_> {
        let r = self.range(local);
        Nbrs {
            j: &self.j[r.clone()],
            x: &self.x[r.clone()],
            gf: &self.gf[r],
        }
    }

    /// The positions of the pairs of particle (chunk start + `local`) in the chunk's arrays.
    #[inline(always)]
    pub fn range(&self, local: usize) -> Range<usize> {
        self.offsets[local] as usize..self.offsets[local + 1] as usize
    }
}

/// The pairs of one particle as positions in its chunk: `pairs.j[q]`, `pairs.x[q]`, ... for q
/// in `range`, so that per-pair data kept by chunk (`data[chunk][q]`) is read beside them.
pub struct ChunkPairs<'a> {
    pub chunk: usize,
    pub pairs: &'a PairChunk,
    pub range: Range<usize>,
}

impl PairList {
    pub fn num_pairs(&self) -> usize {
        self.chunks.iter().map(|c| c.j.len()).sum()
    }

    /// Finds, for each of `queries`, the `points` within the support radius (excluding itself
    /// when `same` is true), and sums `weight[j] * W_ij` into `density_out[i]` on the way.
    #[allow(clippy::too_many_arguments)]
    pub fn build(
        &mut self,
        grid: &Grid,
        kernel: &CubicSpline,
        queries: &[Vec3],
        points: &[Vec3],
        cells: &CellIndex,
        same: bool,
        weight: &[Real],
        density_out: &mut [Real],
    ) {
        let n = queries.len();
        let nchunks = n.div_ceil(CHUNK);
        self.chunks.resize_with(nchunks, PairChunk::default);
        self.chunks.truncate(nchunks);
        let r2max = kernel.support_radius2();
        // Without periodic axes, x_i - x_j is the plain difference (grid.delta's, the same
        // bits), and a row of cells farther than the support along y and z is skipped: its
        // candidates would all fail the test below (a margin of 1e-6 of r^2 covers the
        // rounding of the faces), so the pairs and their order are those of the full stencil.
        let plain = grid.periodic == [false; 3];
        let r2skip = r2max * (1.0 + 1e-6);
        self.chunks
            .par_iter_mut()
            .zip(density_out.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, (ch, dens))| {
                ch.offsets.clear();
                ch.j.clear();
                ch.x.clear();
                ch.gf.clear();
                ch.offsets.push(0);
                let base = c * CHUNK;
                let mut rows = [(0usize, 0usize); 27];
                for (l, d) in dens.iter_mut().enumerate() {
                    let i = base + l;
                    let xi = queries[i];
                    let ci = grid.cell_coords(xi);
                    let ns = grid.stencil_rows(ci, &mut rows);
                    let mut rho = 0.0;
                    for &(lo, hi) in &rows[..ns] {
                        if plain && grid.row_distance2(xi, ci, lo) > r2skip {
                            continue;
                        }
                        let range =
                            cells.cell_start[lo] as usize..cells.cell_start[hi + 1] as usize;
                        for j in range {
                            if same && j == i {
                                continue;
                            }
                            let xij = if plain {
                                xi - points[j]
                            } else {
                                grid.delta(xi, points[j])
                            };
                            let r2 = xij.norm2();
                            if r2 < r2max {
                                let r = r2.sqrt();
                                let (w, gf) = kernel.w_and_grad_factor(r);
                                rho += weight[j] * w;
                                ch.j.push(j as u32);
                                ch.x.push(xij);
                                ch.gf.push(gf);
                            }
                        }
                    }
                    *d = rho;
                    ch.offsets.push(ch.j.len() as u32);
                }
            });
    }

    /// Parallel gather over the chunks: `out[i] = f(i, the pairs of i)`, the pairs as positions
    /// in their chunk.
    pub fn gather_in_chunks<T: Send>(
        &self,
        out: &mut [T],
        f: impl Fn(usize, ChunkPairs<'_>) -> T + Sync,
    ) {
        out.par_chunks_mut(CHUNK)
            .zip(self.chunks.par_iter())
            .enumerate()
            .for_each(|(c, (o, pairs))| {
                let base = c * CHUNK;
                for (l, slot) in o.iter_mut().enumerate() {
                    let range = pairs.range(l);
                    *slot = f(
                        base + l,
                        ChunkPairs {
                            chunk: c,
                            pairs,
                            range,
                        },
                    );
                }
            });
    }

    /// Parallel gather: `out[i] = f(i, fluid neighbours of i, boundary neighbours of i)`.
    #[inline]
    pub fn gather2<T: Send>(
        out: &mut [T],
        fluid: &PairList,
        boundary: &PairList,
        f: impl Fn(usize, Nbrs<'_>, Nbrs<'_>) -> T + Sync,
    ) {
        out.par_chunks_mut(CHUNK)
            .zip(fluid.chunks.par_iter().zip(boundary.chunks.par_iter()))
            .enumerate()
            .for_each(|(c, (o, (fc, bc)))| {
                let base = c * CHUNK;
                for (l, slot) in o.iter_mut().enumerate() {
                    *slot = f(base + l, fc.nbrs(l), bc.nbrs(l));
                }
            });
    }
}

/// O(N^2) reference search: sorted neighbour index lists (the test oracle).
pub fn naive_neighbors(
    grid: &Grid,
    kernel: &CubicSpline,
    queries: &[Vec3],
    points: &[Vec3],
    same: bool,
) -> Vec<Vec<u32>> {
    queries
        .iter()
        .enumerate()
        .map(|(i, &xi)| {
            let mut v: Vec<u32> = points
                .iter()
                .enumerate()
                .filter(|&(j, &xj)| {
                    !(same && i == j) && grid.delta(xi, xj).norm2() < kernel.support_radius2()
                })
                .map(|(j, _)| j as u32)
                .collect();
            v.sort_unstable();
            v
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> Real {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as Real) / ((1u64 << 53) as Real)
    }

    /// Random points in the grid's box widened by `spill` on every side (points outside the
    /// grid are clamped into its first and last cells); the pair lists against the O(N^2)
    /// search.
    fn check(periodic: [bool; 3], spill: Real) {
        let k = CubicSpline::new(0.013);
        let min = Vec3::new(0.0, 0.0, 0.0);
        let max = Vec3::new(0.2, 0.1, 0.12);
        let grid = Grid::new(min, max, k.support_radius(), periodic).unwrap();
        let mut s = 7u64;
        let mut coord = |l: Real| -spill + (l + 2.0 * spill) * lcg(&mut s);
        let pts: Vec<Vec3> = (0..1500)
            .map(|_| Vec3::new(coord(0.2), coord(0.1), coord(0.12)))
            .collect();
        let mut cells = CellIndex::default();
        let (mut keys, mut perm) = (Vec::new(), Vec::new());
        cells.sort(&grid, &pts, &mut keys, &mut perm);
        let sorted: Vec<Vec3> = perm.iter().map(|&p| pts[p as usize]).collect();
        let mut list = PairList::default();
        let w = vec![1.0; sorted.len()];
        let mut dens = vec![0.0; sorted.len()];
        list.build(&grid, &k, &sorted, &sorted, &cells, true, &w, &mut dens);
        let oracle = naive_neighbors(&grid, &k, &sorted, &sorted, true);
        for (i, exp) in oracle.iter().enumerate() {
            let ch = &list.chunks[i / CHUNK];
            let mut got: Vec<u32> = ch.nbrs(i % CHUNK).j.to_vec();
            got.sort_unstable();
            assert_eq!(&got, exp, "particle {i}");
        }
    }

    #[test]
    fn grid_matches_naive_open() {
        check([false; 3], 0.0);
    }

    /// The skipped rows of [`Grid::row_distance2`] with clamped points in the edge cells.
    #[test]
    fn grid_matches_naive_with_points_outside_the_grid() {
        check([false; 3], 0.03);
    }

    #[test]
    fn grid_matches_naive_periodic() {
        check([true, false, true], 0.0);
    }
}
