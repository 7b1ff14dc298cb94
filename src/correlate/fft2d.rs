//! 2-D FFT of one window with rustfft: the CPU stand-in for `shaders/fft.wgsl`.
//!
//! The forward transform leaves the spectrum transposed (column-major) and the inverse takes it
//! so: the cross spectrum is element-wise with the axes swapped, which saves two transposes per
//! window.

use crate::kernels_cpu::Complex32;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// Plans for one window size, shared by all threads.
#[derive(Clone)]
pub struct Fft2dPlan {
    pub nx: usize,
    pub ny: usize,
    fwd_x: Arc<dyn Fft<f32>>,
    fwd_y: Arc<dyn Fft<f32>>,
    inv_x: Arc<dyn Fft<f32>>,
    inv_y: Arc<dyn Fft<f32>>,
}

impl Fft2dPlan {
    pub fn new(nx: usize, ny: usize) -> Self {
        let mut planner = FftPlanner::new();
        Fft2dPlan {
            nx,
            ny,
            fwd_x: planner.plan_fft_forward(nx),
            fwd_y: planner.plan_fft_forward(ny),
            inv_x: planner.plan_fft_inverse(nx),
            inv_y: planner.plan_fft_inverse(ny),
        }
    }

    /// Scratch length the transforms need.
    pub fn scratch_len(&self) -> usize {
        [&self.fwd_x, &self.fwd_y, &self.inv_x, &self.inv_y]
            .iter()
            .map(|f| f.get_inplace_scratch_len())
            .max()
            .unwrap_or(0)
    }

    /// `data` (ny × nx, row-major) → spectrum in `out`, transposed (nx × ny). `data` is clobbered.
    pub fn forward_transposed(
        &self,
        data: &mut [Complex32],
        out: &mut [Complex32],
        scratch: &mut [Complex32],
    ) {
        self.fwd_x.process_with_scratch(data, scratch);
        transpose(data, out, self.nx, self.ny);
        self.fwd_y.process_with_scratch(out, scratch);
    }

    /// Whether the plane is square, so that [`Self::forward_in_place`] and
    /// [`Self::inverse_in_place`] apply.
    pub fn is_square(&self) -> bool {
        self.nx == self.ny
    }

    /// As [`Self::forward_transposed`] with the spectrum left in `data`, for square planes:
    /// the same transforms in the same order (the same values), one plane instead of two, so
    /// that a thread's planes stay in its L2 cache.
    pub fn forward_in_place(&self, data: &mut [Complex32], scratch: &mut [Complex32]) {
        assert!(self.is_square(), "in-place 2-D FFT of a non-square plane");
        self.fwd_x.process_with_scratch(data, scratch);
        transpose_square(data, self.nx);
        self.fwd_y.process_with_scratch(data, scratch);
    }

    /// As [`Self::inverse_from_transposed`] with the signal left in `spec`, for square planes.
    pub fn inverse_in_place(&self, spec: &mut [Complex32], scratch: &mut [Complex32]) {
        assert!(self.is_square(), "in-place 2-D FFT of a non-square plane");
        self.inv_y.process_with_scratch(spec, scratch);
        transpose_square(spec, self.ny);
        self.inv_x.process_with_scratch(spec, scratch);
    }

    /// Transposed spectrum `spec` (nx × ny, clobbered) → signal in `out` (ny × nx, row-major).
    pub fn inverse_from_transposed(
        &self,
        spec: &mut [Complex32],
        out: &mut [Complex32],
        scratch: &mut [Complex32],
    ) {
        self.inv_y.process_with_scratch(spec, scratch);
        transpose(spec, out, self.ny, self.nx);
        self.inv_x.process_with_scratch(out, scratch);
    }
}

/// Square `n × n` matrix transposed in place, in blocks for the cache (4 × 4 blocks in
/// registers with AVX2: a pure permutation, so the same bits on every path).
pub fn transpose_square(m: &mut [Complex32], n: usize) {
    assert!(m.len() >= n * n);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2; the assertion bounds every access.
        unsafe { avx2::transpose_square(m, n) };
        return;
    }
    transpose_square_blocks(m, n);
}

fn transpose_square_blocks(m: &mut [Complex32], n: usize) {
    const B: usize = 16;
    for r0 in (0..n).step_by(B) {
        for c0 in (r0..n).step_by(B) {
            for r in r0..(r0 + B).min(n) {
                let from = if c0 == r0 { r + 1 } else { c0 };
                for c in from..(c0 + B).min(n) {
                    m.swap(r * n + c, c * n + r);
                }
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use crate::kernels_cpu::Complex32;
    use std::arch::x86_64::*;

    /// Rows `r .. r + 4`, columns `c .. c + 4` of the `n`-wide matrix at `m`, as four vectors
    /// of four complex values (one `f64` lane each).
    #[inline(always)]
    unsafe fn load(m: *const Complex32, n: usize, r: usize, c: usize) -> [__m256d; 4] {
        let at = |k: usize| _mm256_loadu_pd(m.add((r + k) * n + c) as *const f64);
        [at(0), at(1), at(2), at(3)]
    }

    /// Stores the transpose of the 4 × 4 block `v` at rows `r ..`, columns `c ..`.
    #[inline(always)]
    unsafe fn store_transposed(m: *mut Complex32, n: usize, r: usize, c: usize, v: [__m256d; 4]) {
        let t0 = _mm256_unpacklo_pd(v[0], v[1]);
        let t1 = _mm256_unpackhi_pd(v[0], v[1]);
        let t2 = _mm256_unpacklo_pd(v[2], v[3]);
        let t3 = _mm256_unpackhi_pd(v[2], v[3]);
        let rows = [
            _mm256_permute2f128_pd(t0, t2, 0x20),
            _mm256_permute2f128_pd(t1, t3, 0x20),
            _mm256_permute2f128_pd(t0, t2, 0x31),
            _mm256_permute2f128_pd(t1, t3, 0x31),
        ];
        for (k, row) in rows.into_iter().enumerate() {
            _mm256_storeu_pd(m.add((r + k) * n + c) as *mut f64, row);
        }
    }

    /// # Safety
    /// The CPU must have AVX2 and `m` must hold `n × n` values.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn transpose_square(m: &mut [Complex32], n: usize) {
        let full = n / 4 * 4;
        let p = m.as_mut_ptr();
        for r in (0..full).step_by(4) {
            store_transposed(p, n, r, r, load(p, n, r, r));
            for c in (r + 4..full).step_by(4) {
                let (upper, lower) = (load(p, n, r, c), load(p, n, c, r));
                store_transposed(p, n, c, r, upper);
                store_transposed(p, n, r, c, lower);
            }
        }
        // The last n − full rows and columns.
        for r in 0..n {
            for c in full.max(r + 1)..n {
                m.swap(r * n + c, c * n + r);
            }
        }
    }
}

/// `src` has `rows` rows of `cols`; `dst` gets `cols` rows of `rows`. Blocked for the cache.
pub fn transpose(src: &[Complex32], dst: &mut [Complex32], cols: usize, rows: usize) {
    const B: usize = 16;
    for r0 in (0..rows).step_by(B) {
        for c0 in (0..cols).step_by(B) {
            for r in r0..(r0 + B).min(rows) {
                for c in c0..(c0 + B).min(cols) {
                    dst[c * rows + r] = src[r * cols + c];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels_cpu::fft::tests::seeded;

    #[test]
    fn square_transpose_in_place_matches_the_copying_one() {
        for n in [1usize, 4, 6, 15, 16, 37, 128] {
            let m = seeded(n * n, 12345);
            let mut copy = vec![Complex32::new(0.0, 0.0); n * n];
            transpose(&m, &mut copy, n, n);
            let mut inplace = m.clone();
            transpose_square(&mut inplace, n);
            assert_eq!(inplace, copy, "n = {n}");
            let mut blocks = m.clone();
            transpose_square_blocks(&mut blocks, n);
            assert_eq!(blocks, copy, "n = {n}");
        }
    }

    #[test]
    fn in_place_transforms_give_the_same_bits() {
        let n = 64;
        let plan = Fft2dPlan::new(n, n);
        let mut scratch = vec![Complex32::new(0.0, 0.0); plan.scratch_len()];
        let x = seeded(n * n, 12345);
        let (mut a, mut b) = (x.clone(), x);
        let mut spec = vec![Complex32::new(0.0, 0.0); n * n];
        plan.forward_transposed(&mut a, &mut spec, &mut scratch);
        plan.forward_in_place(&mut b, &mut scratch);
        assert_eq!(spec, b);
        let mut back = vec![Complex32::new(0.0, 0.0); n * n];
        plan.inverse_from_transposed(&mut spec, &mut back, &mut scratch);
        plan.inverse_in_place(&mut b, &mut scratch);
        assert_eq!(back, b);
    }
}
