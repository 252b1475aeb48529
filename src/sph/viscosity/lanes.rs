//! The [Weiler2018] Laplacian's fluid pair sum of one particle, sum_j k_ij x_ij (x_ij .
//! (v_i - v_j)), in four lanes: the kernel of both viscous operators' matrix-vector product
//! (about 90 % of the viscosity solve's time on the V-funnel, `calib bench --scenes 4`).
//!
//! One summation order, two implementations with the same bits:
//! - a particle's pairs are stored in blocks of four ([`Blocks`]: x_ij by component, k_ij and
//!   j), the last block padded with k = 0, x = 0, j = i (terms of +0); pair l of a block goes
//!   to lane l; the result is acc + ((l0 + l1) + (l2 + l3)); each pair's term is
//!   r (k (((r0 d0) + (r1 d1)) + (r2 d2))), d = v_i - v_j, as [`Vec3::dot`] evaluates it;
//! - [`scalar`] evaluates that order one pair at a time, [`avx2`] four lanes at a time with AVX2
//!   (aligned loads of a block, gathers of v_j, no fused multiply-add: each operation rounds as
//!   the scalar one does), chosen at run time where the CPU has AVX2.
//!
//! The four lanes replace the single running sum of before (stop 19): that changed the sum's
//! rounding, so outputs moved at round-off level once, and are again the same at any thread
//! count and on any x86-64 CPU, with or without AVX2 (the unit test compares both paths bit
//! for bit).

use crate::sph::{Real, Vec3};

/// Four pairs: x_ij by component and k_ij, lane by lane, in single precision (one cache
/// line; the product is summed in double precision).
#[derive(Clone, Copy, Default)]
#[repr(C, align(64))]
pub(super) struct Block {
    r: [[f32; 4]; 3],
    k: [f32; 4],
}

/// The pairs of a run of particles in blocks of four (see the module doc).
#[derive(Default)]
pub(super) struct Blocks {
    blocks: Vec<Block>,
    j: Vec<[u32; 4]>,
    /// offsets[l]..offsets[l + 1] are the blocks of the run's particle l.
    offsets: Vec<u32>,
    /// The largest neighbour index of the run (checked once a particle against the velocity
    /// array before the unchecked gathers).
    max_j: u32,
}

impl Blocks {
    pub(super) fn clear(&mut self) {
        self.blocks.clear();
        self.j.clear();
        self.offsets.clear();
        self.offsets.push(0);
        self.max_j = 0;
    }

    /// Appends particle i's pairs (x_ij, j, k_ij), padded to a multiple of four.
    pub(super) fn push(&mut self, i: u32, x: &[Vec3], j: &[u32], k: &[Real]) {
        for q0 in (0..x.len()).step_by(4) {
            let mut b = Block::default();
            let mut bj = [i; 4];
            let end = (q0 + 4).min(x.len());
            for (l, q) in (q0..end).enumerate() {
                for (row, &xc) in b.r.iter_mut().zip(&x[q].0) {
                    row[l] = xc as f32;
                }
                b.k[l] = k[q] as f32;
                bj[l] = j[q];
            }
            self.max_j = self.max_j.max(bj.iter().copied().max().unwrap_or(i));
            self.blocks.push(b);
            self.j.push(bj);
        }
        self.offsets.push(self.blocks.len() as u32);
    }

    /// The blocks of the run's particle l.
    #[inline(always)]
    fn of(&self, l: usize) -> (&[Block], &[[u32; 4]]) {
        let r = self.offsets[l] as usize..self.offsets[l + 1] as usize;
        (&self.blocks[r.clone()], &self.j[r])
    }

    /// acc + the pair terms of the run's particle l at velocities `v`, v_i = `vi`, in the
    /// lane order of the module doc.
    #[inline(always)]
    pub(super) fn add_pairs(&self, l: usize, acc: Vec3, v: &[Vec3], vi: Vec3) -> Vec3 {
        let (blocks, js) = self.of(l);
        #[cfg(target_arch = "x86_64")]
        {
            // the gathers read v[j] unchecked: every j of the run must index v
            if (self.max_j as usize) < v.len() && std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: AVX2 is present and every index is in bounds (checked above).
                return unsafe { avx2(acc, v, vi, blocks, js) };
            }
        }
        scalar(acc, v, vi, blocks, js)
    }
}

/// The lane order, one pair at a time.
pub(super) fn scalar(acc: Vec3, v: &[Vec3], vi: Vec3, blocks: &[Block], js: &[[u32; 4]]) -> Vec3 {
    let mut lane = [Vec3::ZERO; 4];
    for (b, j) in blocks.iter().zip(js) {
        for l in 0..4 {
            let r = Vec3::new(b.r[0][l] as Real, b.r[1][l] as Real, b.r[2][l] as Real);
            lane[l] += r * (b.k[l] as Real * r.dot(vi - v[j[l] as usize]));
        }
    }
    acc + ((lane[0] + lane[1]) + (lane[2] + lane[3]))
}

/// The lane order, four pairs at a time.
///
/// # Safety
/// The CPU must have AVX2, and every index in `js` must be below `v.len()`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn avx2(acc: Vec3, v: &[Vec3], vi: Vec3, blocks: &[Block], js: &[[u32; 4]]) -> Vec3 {
    use std::arch::x86_64::*;
    debug_assert!(blocks.len() == js.len());
    // Vec3 is repr(transparent) over [Real; 3]: component c of element e at 3 e + c
    let vp = v.as_ptr() as *const f64;
    let three = _mm_set1_epi32(3);
    let (vix, viy, viz) = (
        _mm256_set1_pd(vi[0]),
        _mm256_set1_pd(vi[1]),
        _mm256_set1_pd(vi[2]),
    );
    let (mut ax, mut ay, mut az) = (
        _mm256_setzero_pd(),
        _mm256_setzero_pd(),
        _mm256_setzero_pd(),
    );
    for (b, j) in blocks.iter().zip(js) {
        let j3 = _mm_mullo_epi32(_mm_loadu_si128(j.as_ptr() as *const __m128i), three);
        let vjx = _mm256_i32gather_pd::<8>(vp, j3);
        let vjy = _mm256_i32gather_pd::<8>(vp.add(1), j3);
        let vjz = _mm256_i32gather_pd::<8>(vp.add(2), j3);
        // Block is 64-byte aligned, its rows 16-byte aligned; f32 -> f64 is exact
        let rx = _mm256_cvtps_pd(_mm_load_ps(b.r[0].as_ptr()));
        let ry = _mm256_cvtps_pd(_mm_load_ps(b.r[1].as_ptr()));
        let rz = _mm256_cvtps_pd(_mm_load_ps(b.r[2].as_ptr()));
        let k = _mm256_cvtps_pd(_mm_load_ps(b.k.as_ptr()));
        let dx = _mm256_sub_pd(vix, vjx);
        let dy = _mm256_sub_pd(viy, vjy);
        let dz = _mm256_sub_pd(viz, vjz);
        let dot = _mm256_add_pd(
            _mm256_add_pd(_mm256_mul_pd(rx, dx), _mm256_mul_pd(ry, dy)),
            _mm256_mul_pd(rz, dz),
        );
        let s = _mm256_mul_pd(k, dot);
        ax = _mm256_add_pd(ax, _mm256_mul_pd(rx, s));
        ay = _mm256_add_pd(ay, _mm256_mul_pd(ry, s));
        az = _mm256_add_pd(az, _mm256_mul_pd(rz, s));
    }
    let (mut lx, mut ly, mut lz) = ([0.0; 4], [0.0; 4], [0.0; 4]);
    _mm256_storeu_pd(lx.as_mut_ptr(), ax);
    _mm256_storeu_pd(ly.as_mut_ptr(), ay);
    _mm256_storeu_pd(lz.as_mut_ptr(), az);
    let lane: [Vec3; 4] = std::array::from_fn(|c| Vec3([lx[c], ly[c], lz[c]]));
    acc + ((lane[0] + lane[1]) + (lane[2] + lane[3]))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both paths give the same bits, for every remainder n mod 4, on values spanning many
    /// magnitudes (so a reordered sum would show), and they are the plain sum to round-off.
    #[test]
    fn the_avx2_path_gives_the_scalar_bits() {
        let mut s: u64 = 0x9E3779B97F4A7C15;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let u = (s >> 11) as Real / (1u64 << 53) as Real;
            (u - 0.5) * (10.0 as Real).powi((s % 9) as i32 - 4)
        };
        let v: Vec<Vec3> = (0..50).map(|_| Vec3::new(rnd(), rnd(), rnd())).collect();
        let mut bl = Blocks::default();
        bl.clear();
        let mut all = Vec::new();
        for n in 0..23 {
            let x: Vec<Vec3> = (0..n).map(|_| Vec3::new(rnd(), rnd(), rnd())).collect();
            let j: Vec<u32> = (0..n).map(|q| ((q * 7 + 3) % 50) as u32).collect();
            let k: Vec<Real> = (0..n).map(|_| rnd().abs()).collect();
            bl.push(5, &x, &j, &k);
            all.push((x, j, k));
        }
        for (n, (x, j, k)) in all.iter().enumerate() {
            let (b, js) = bl.of(n);
            assert_eq!(b.len(), n.div_ceil(4));
            let acc = Vec3::new(1.5, -2.0, 0.25);
            let a = scalar(acc, &v, v[5], b, js);
            let c = bl.add_pairs(n, acc, &v, v[5]);
            assert_eq!(a.0.map(Real::to_bits), c.0.map(Real::to_bits), "n = {n}");
            let mut plain = acc;
            for q in 0..n {
                let r = Vec3(x[q].0.map(|c| c as f32 as Real));
                plain += r * ((k[q] as f32 as Real) * r.dot(v[5] - v[j[q] as usize]));
            }
            for d in 0..3 {
                assert!(
                    (plain[d] - a[d]).abs() <= 1e-12 * (1.0 + plain[d].abs()),
                    "n = {n}"
                );
            }
        }
    }
}
