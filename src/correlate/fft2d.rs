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
