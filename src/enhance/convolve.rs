//! The tap loops of the separable Gaussian blur, eight pixels to a vector and several vectors
//! in registers at once (AVX2 where the CPU has it). Every output adds its taps one by one in
//! kernel order, starting from zero, without fused multiply-adds, as the `enhance_blur` kernel
//! does: the loops differ only in which pixels share a register, so the sums are the same to
//! the bit on every path.

/// Pixels of one vector.
const LANES: usize = 8;
/// Vectors of a row block held in registers while its taps are summed.
const ROW_VECTORS: usize = 4;
/// Vectors of a column strip held in registers.
const COLUMN_VECTORS: usize = 8;

/// out[x] = Σ_k kernel[k] · padded[x + k]; `padded` is the row with `kernel.len() / 2`
/// replicated edge pixels on each side.
pub fn row(kernel: &[f32], padded: &[f32], out: &mut [f32]) {
    assert_eq!(padded.len(), out.len() + kernel.len() - 1);
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2; the assertion above bounds every load.
        done = unsafe { avx2::row(kernel, padded, out) };
    }
    for (x, o) in out.iter_mut().enumerate().skip(done) {
        *o = taps(kernel, |k| padded[x + k]);
    }
}

/// The column pass for output rows `y0 ..` (as many as `out` holds, `width` each):
/// out[y][x] = Σ_k kernel[k] · src[clamp(y + k − r)][x], rows clamped to `src`'s `height`.
pub fn columns(
    kernel: &[f32],
    src: &[f32],
    width: usize,
    height: usize,
    y0: usize,
    out: &mut [f32],
) {
    assert_eq!(src.len(), width * height);
    let r = (kernel.len() / 2) as i64;
    let source_row =
        |y: usize, k: usize| (y as i64 + k as i64 - r).clamp(0, height as i64 - 1) as usize * width;
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2; `source_row` stays within `src`, whose length is asserted.
        done = unsafe { avx2::columns(kernel, src, width, y0, out, source_row) };
    }
    for (dy, dst) in out.chunks_mut(width).enumerate() {
        for (x, d) in dst.iter_mut().enumerate().skip(done) {
            *d = taps(kernel, |k| src[source_row(y0 + dy, k) + x]);
        }
    }
}

/// One output: the taps added in kernel order.
#[inline(always)]
fn taps(kernel: &[f32], sample: impl Fn(usize) -> f32) -> f32 {
    let mut sum = 0.0f32;
    for (k, &wk) in kernel.iter().enumerate() {
        sum += wk * sample(k);
    }
    sum
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{COLUMN_VECTORS, LANES, ROW_VECTORS};
    use std::arch::x86_64::*;

    /// Blocks of `ROW_VECTORS` vectors along the row; returns the pixels done (the rest is
    /// a tail shorter than one block).
    ///
    /// # Safety
    /// The CPU must have AVX2 and `padded` must hold `out.len() + kernel.len() − 1` samples.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn row(kernel: &[f32], padded: &[f32], out: &mut [f32]) -> usize {
        const BLOCK: usize = LANES * ROW_VECTORS;
        let blocks = out.len() / BLOCK;
        let p = padded.as_ptr();
        for b in 0..blocks {
            let x0 = b * BLOCK;
            let mut acc = [_mm256_setzero_ps(); ROW_VECTORS];
            for (k, &wk) in kernel.iter().enumerate() {
                let w = _mm256_set1_ps(wk);
                for (v, a) in acc.iter_mut().enumerate() {
                    let s = _mm256_loadu_ps(p.add(x0 + k + v * LANES));
                    *a = _mm256_add_ps(*a, _mm256_mul_ps(w, s));
                }
            }
            for (v, a) in acc.iter().enumerate() {
                _mm256_storeu_ps(out.as_mut_ptr().add(x0 + v * LANES), *a);
            }
        }
        blocks * BLOCK
    }

    /// Strips of `COLUMN_VECTORS` vectors, then of single vectors, each walked down the
    /// output rows; returns the columns done.
    ///
    /// # Safety
    /// The CPU must have AVX2, `out` must hold whole rows of `width`, and `source_row` must
    /// give offsets of whole rows within `src`.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn columns(
        kernel: &[f32],
        src: &[f32],
        width: usize,
        y0: usize,
        out: &mut [f32],
        source_row: impl Fn(usize, usize) -> usize,
    ) -> usize {
        let wide = width / (LANES * COLUMN_VECTORS) * (LANES * COLUMN_VECTORS);
        for x0 in (0..wide).step_by(LANES * COLUMN_VECTORS) {
            strip::<COLUMN_VECTORS>(kernel, src, width, y0, out, &source_row, x0);
        }
        let narrow = width / LANES * LANES;
        for x0 in (wide..narrow).step_by(LANES) {
            strip::<1>(kernel, src, width, y0, out, &source_row, x0);
        }
        narrow
    }

    /// Columns x0 … x0 + V·LANES of every output row.
    #[target_feature(enable = "avx2")]
    unsafe fn strip<const V: usize>(
        kernel: &[f32],
        src: &[f32],
        width: usize,
        y0: usize,
        out: &mut [f32],
        source_row: &impl Fn(usize, usize) -> usize,
        x0: usize,
    ) {
        let s = src.as_ptr();
        for dy in 0..out.len() / width {
            let mut acc = [_mm256_setzero_ps(); V];
            for (k, &wk) in kernel.iter().enumerate() {
                let w = _mm256_set1_ps(wk);
                let base = s.add(source_row(y0 + dy, k) + x0);
                for (v, a) in acc.iter_mut().enumerate() {
                    let x = _mm256_loadu_ps(base.add(v * LANES));
                    *a = _mm256_add_ps(*a, _mm256_mul_ps(w, x));
                }
            }
            let d = out.as_mut_ptr().add(dy * width + x0);
            for (v, a) in acc.iter().enumerate() {
                _mm256_storeu_ps(d.add(v * LANES), *a);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Widths around the block sizes, so that blocks, single vectors and tails all run; the
    /// vector paths must give the scalar sums to the bit.
    #[test]
    fn vector_paths_equal_the_scalar_sums() {
        let kernel: Vec<f32> = (0..13)
            .map(|k| 0.3 / (1.0 + (k as f32 - 6.0).powi(2)))
            .collect();
        for width in [1, 7, 8, 31, 32, 33, 64, 71, 137] {
            let height = 19;
            let src: Vec<f32> = (0..width * height)
                .map(|i| ((i * 7919) % 251) as f32 * 0.37 - 20.0)
                .collect();
            let pad = kernel.len() / 2;
            let mut padded = vec![src[0]; width + 2 * pad];
            padded[pad..pad + width].copy_from_slice(&src[..width]);
            padded[pad + width..].fill(src[width - 1]);
            let mut out = vec![0.0; width];
            row(&kernel, &padded, &mut out);
            for (x, &o) in out.iter().enumerate() {
                assert_eq!(
                    o,
                    taps(&kernel, |k| padded[x + k]),
                    "row, width {width}, x {x}"
                );
            }
            let y0 = 3;
            let mut out = vec![0.0; width * 11];
            columns(&kernel, &src, width, height, y0, &mut out);
            for (i, &o) in out.iter().enumerate() {
                let (x, y) = (i % width, y0 + i / width);
                let expected = taps(&kernel, |k| {
                    let sy = (y as i64 + k as i64 - pad as i64).clamp(0, height as i64 - 1);
                    src[sy as usize * width + x]
                });
                assert_eq!(o, expected, "columns, width {width}, x {x}, y {y}");
            }
        }
    }
}
