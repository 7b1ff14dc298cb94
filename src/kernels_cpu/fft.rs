//! Twin of `shaders/fft.wgsl` (and of the stages in `shaders/prelude/fft.wgsl`, which
//! `column_spectrum` shares): batched mixed radix-4/2 Stockham FFT along rows or columns of
//! many windows, with the same parameters, twiddle table and butterfly order, so that the
//! kernel can be checked value by value. The CPU engine itself uses rustfft; this transform
//! exists to test the kernel and is tested against a direct DFT.
//!
//! Layout: complex (`Complex32`, `vec2<f32>` in WGSL), window-major, row-major within a window (`n_windows × ny × nx`).
//! Unnormalised forward (exp(−2πi…)) and inverse (exp(+2πi…)), like rustfft.

use super::Complex32;
use bytemuck::{Pod, Zeroable};

/// Smallest and largest supported line length.
pub const MIN_SIZE: usize = 16;
pub const MAX_SIZE: usize = 256;

/// Invocations of a workgroup (`FFT_THREADS` of shaders/prelude/fft.wgsl).
pub const THREADS: usize = 128;

/// Values one workgroup transforms (`512 / n` lines of length n): one radix-4 butterfly per
/// invocation and stage.
pub const GROUP_VALUES: usize = 4 * THREADS;

/// Uniform parameters of one pass; layout identical to `Params` in `fft.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct FftParams {
    pub n: u32,
    pub log2n: u32,
    pub lines: u32,
    pub lines_per_window: u32,
    pub line_step: u32,
    pub elem_stride: u32,
    pub window_len: u32,
    pub inverse: u32,
}

/// Whether the kernel handles a line length.
pub fn supported(n: usize) -> bool {
    n.is_power_of_two() && (MIN_SIZE..=MAX_SIZE).contains(&n)
}

impl FftParams {
    /// The pass along the rows (lines of length nx) of `n_windows` windows of `nx × ny`.
    pub fn rows(nx: usize, ny: usize, n_windows: usize, inverse: bool) -> Self {
        FftParams {
            n: nx as u32,
            log2n: nx.trailing_zeros(),
            lines: (n_windows * ny) as u32,
            lines_per_window: ny as u32,
            line_step: nx as u32,
            elem_stride: 1,
            window_len: (nx * ny) as u32,
            inverse: inverse.into(),
        }
    }

    /// The pass along the columns (lines of length ny).
    pub fn columns(nx: usize, ny: usize, n_windows: usize, inverse: bool) -> Self {
        FftParams {
            n: ny as u32,
            log2n: ny.trailing_zeros(),
            lines: (n_windows * nx) as u32,
            lines_per_window: nx as u32,
            line_step: 1,
            elem_stride: nx as u32,
            window_len: (nx * ny) as u32,
            inverse: inverse.into(),
        }
    }

    /// Workgroups the kernel needs for this pass.
    pub fn workgroups(&self) -> usize {
        let per_group = GROUP_VALUES / self.n as usize;
        (self.lines as usize).div_ceil(per_group)
    }

    fn line_base(&self, g: usize) -> usize {
        let lpw = self.lines_per_window as usize;
        (g / lpw) * self.window_len as usize + (g % lpw) * self.line_step as usize
    }
}

/// W_n^q = exp(−2πi q / n) for q < n/2, computed in f64 and rounded once.
pub fn twiddles(n: usize) -> Vec<Complex32> {
    (0..n / 2)
        .map(|q| {
            let a = -2.0 * std::f64::consts::PI * q as f64 / n as f64;
            Complex32::new(a.cos() as f32, a.sin() as f32)
        })
        .collect()
}

/// W_n^q for q < n from the table of q < n/2 (W_n^(q + n/2) = −W_n^q, exact), conjugated for
/// the inverse: the lookup of the kernel's `twiddle`.
#[inline]
fn twiddle(twiddles: &[Complex32], q: usize, inverse: bool) -> Complex32 {
    let half = twiddles.len();
    let mut w = if q < half {
        twiddles[q]
    } else {
        -twiddles[q - half]
    };
    if inverse {
        w.im = -w.im;
    }
    w
}

/// One line of `n` values, transformed from `a` with `b` as scratch (the result ends in `a`):
/// a radix-2 stage first when log₂ n is odd (sub-transforms of one value need no twiddles),
/// then radix-4 stages, Stockham order, as one workgroup of the kernel does it.
pub fn transform_line(
    a: &mut Vec<Complex32>,
    b: &mut Vec<Complex32>,
    twiddles: &[Complex32],
    inverse: bool,
) {
    let n = a.len();
    let log2n = n.trailing_zeros();
    let mut ns = 1usize;
    if log2n % 2 == 1 {
        let half = n / 2;
        for j in 0..half {
            let (v0, v1) = (a[j], a[j + half]);
            b[2 * j] = v0 + v1;
            b[2 * j + 1] = v0 - v1;
        }
        std::mem::swap(a, b);
        ns = 2;
    }
    let quarter = n / 4;
    while ns < n {
        let stride = n / (4 * ns);
        for j in 0..quarter {
            let k = j & (ns - 1);
            let v0 = a[j];
            let v1 = a[j + quarter] * twiddle(twiddles, k * stride, inverse);
            let v2 = a[j + 2 * quarter] * twiddle(twiddles, 2 * k * stride, inverse);
            let v3 = a[j + 3 * quarter] * twiddle(twiddles, 3 * k * stride, inverse);
            let y = radix4(v0, v1, v2, v3, inverse);
            let d = (j / ns) * 4 * ns + k;
            for (r, y) in y.into_iter().enumerate() {
                b[d + r * ns] = y;
            }
        }
        std::mem::swap(a, b);
        ns *= 4;
    }
}

/// The 4-point DFT of (v0, v1, v2, v3), forward or inverse, as the kernel's `radix4`.
#[inline]
fn radix4(
    v0: Complex32,
    v1: Complex32,
    v2: Complex32,
    v3: Complex32,
    inverse: bool,
) -> [Complex32; 4] {
    let (a0, a1, a2) = (v0 + v2, v0 - v2, v1 + v3);
    let d = v1 - v3;
    // d · (∓i)
    let a3 = if inverse {
        Complex32::new(-d.im, d.re)
    } else {
        Complex32::new(d.im, -d.re)
    };
    [a0 + a2, a1 + a3, a0 - a2, a1 - a3]
}

/// One pass over all lines of `data`, as the kernel does it (one line at a time here).
pub fn fft_lines(data: &mut [Complex32], p: &FftParams, twiddles: &[Complex32]) {
    for_each_line(data, p, |a, b| {
        transform_line(a, b, twiddles, p.inverse != 0)
    });
}

/// Gathers each line of `data` into a buffer, runs `transform` on it (with a second buffer of
/// the same length; the result in the first) and scatters it back.
fn for_each_line(
    data: &mut [Complex32],
    p: &FftParams,
    mut transform: impl FnMut(&mut Vec<Complex32>, &mut Vec<Complex32>),
) {
    let stride = p.elem_stride as usize;
    let mut a = vec![Complex32::new(0.0, 0.0); p.n as usize];
    let mut b = a.clone();
    for g in 0..p.lines as usize {
        let base = p.line_base(g);
        for (pos, v) in a.iter_mut().enumerate() {
            *v = data[base + pos * stride];
        }
        transform(&mut a, &mut b);
        for (pos, v) in a.iter().enumerate() {
            data[base + pos * stride] = *v;
        }
    }
}

/// The radix-2 Stockham pass of `shaders/correlate_fused.wgsl` (one stage per bit, the same
/// twiddle table), line by line: the twin of that kernel's transforms.
pub fn radix2_lines(data: &mut [Complex32], p: &FftParams, twiddles: &[Complex32]) {
    let half = p.n as usize / 2;
    for_each_line(data, p, |a, b| {
        for st in 0..p.log2n {
            let ns = 1usize << st;
            for j in 0..half {
                let k = j & (ns - 1);
                let w = twiddle(twiddles, k << (p.log2n - 1 - st), p.inverse != 0);
                let v0 = a[j];
                let v1 = a[j + half] * w;
                let d = ((j >> st) << (st + 1)) + k;
                b[d] = v0 + v1;
                b[d + ns] = v0 - v1;
            }
            std::mem::swap(a, b);
        }
    });
}

/// Direct 2-D DFT of one `nx × ny` window in f64 (rows, then columns, each a sum over all
/// samples with exactly computed exponentials): the reference the FFT kernels are tested
/// against. `inverse` flips the exponent's sign; unnormalised.
pub fn direct_dft2d(x: &[Complex32], nx: usize, ny: usize, inverse: bool) -> Vec<[f64; 2]> {
    let sign = if inverse { 1.0 } else { -1.0 };
    let line = |v: &[[f64; 2]]| -> Vec<[f64; 2]> {
        let n = v.len();
        (0..n)
            .map(|k| {
                v.iter().enumerate().fold([0.0, 0.0], |[re, im], (t, s)| {
                    let a = sign * 2.0 * std::f64::consts::PI * ((k * t) % n) as f64 / n as f64;
                    let (c, si) = (a.cos(), a.sin());
                    [re + s[0] * c - s[1] * si, im + s[0] * si + s[1] * c]
                })
            })
            .collect()
    };
    let mut out: Vec<[f64; 2]> = x.iter().map(|c| [c.re as f64, c.im as f64]).collect();
    for row in out.chunks_exact_mut(nx) {
        let t = line(row);
        row.copy_from_slice(&t);
    }
    for c in 0..nx {
        let col: Vec<[f64; 2]> = (0..ny).map(|r| out[r * nx + c]).collect();
        for (r, v) in line(&col).into_iter().enumerate() {
            out[r * nx + c] = v;
        }
    }
    out
}

/// 2-D transform of `n_windows` windows of `nx × ny`: rows, then columns.
pub fn fft2d(data: &mut [Complex32], nx: usize, ny: usize, n_windows: usize, inverse: bool) {
    assert!(supported(nx) && supported(ny), "FFT size {nx}×{ny}");
    assert_eq!(data.len(), nx * ny * n_windows);
    fft_lines(
        data,
        &FftParams::rows(nx, ny, n_windows, inverse),
        &twiddles(nx),
    );
    fft_lines(
        data,
        &FftParams::columns(nx, ny, n_windows, inverse),
        &twiddles(ny),
    );
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Reproducible complex test data in [-0.5, 0.5).
    pub(crate) fn seeded(len: usize, seed: u64) -> Vec<Complex32> {
        let mut s = seed;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 40) as f32 / (1u64 << 24) as f32) - 0.5
        };
        (0..len).map(|_| Complex32::new(next(), next())).collect()
    }

    #[test]
    fn matches_direct_dft_forward_and_inverse() {
        for &(nx, ny) in &[
            (16, 16),
            (32, 16),
            (16, 64),
            (128, 128),
            (256, 256),
            (256, 32),
        ] {
            let windows = 2;
            let x = seeded(nx * ny * windows, (nx * 31 + ny) as u64);
            for inverse in [false, true] {
                let mut y = x.clone();
                fft2d(&mut y, nx, ny, windows, inverse);
                for w in 0..windows {
                    let r = direct_dft2d(&x[w * nx * ny..(w + 1) * nx * ny], nx, ny, inverse);
                    let scale = ((nx * ny) as f64).sqrt();
                    for (q, e) in r.iter().enumerate() {
                        let g = y[w * nx * ny + q];
                        let err =
                            ((g.re as f64 - e[0]).powi(2) + (g.im as f64 - e[1]).powi(2)).sqrt();
                        assert!(err < 1e-5 * scale * 8.0, "{nx}×{ny} q={q}: {g:?} vs {e:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn forward_then_inverse_scales_by_size() {
        let (nx, ny) = (256, 32);
        let x = seeded(nx * ny, 5);
        let mut y = x.clone();
        fft2d(&mut y, nx, ny, 1, false);
        fft2d(&mut y, nx, ny, 1, true);
        let s = (nx * ny) as f32;
        for (a, b) in x.iter().zip(&y) {
            assert!((a.re - b.re / s).abs() < 1e-5 && (a.im - b.im / s).abs() < 1e-5);
        }
    }

    #[test]
    fn radix2_lines_matches_the_radix4_transform() {
        for (nx, ny) in [(16, 32), (128, 64)] {
            let x = seeded(nx * ny, 9);
            for inverse in [false, true] {
                let mut r4 = x.clone();
                fft2d(&mut r4, nx, ny, 1, inverse);
                let mut r2 = x.clone();
                radix2_lines(&mut r2, &FftParams::rows(nx, ny, 1, inverse), &twiddles(nx));
                radix2_lines(
                    &mut r2,
                    &FftParams::columns(nx, ny, 1, inverse),
                    &twiddles(ny),
                );
                let scale = ((nx * ny) as f32).sqrt();
                for (a, b) in r4.iter().zip(&r2) {
                    assert!((a - b).norm() < 1e-5 * scale, "{nx}×{ny}: {a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn impulse_gives_flat_spectrum() {
        let (nx, ny) = (64, 128);
        let mut x = vec![Complex32::new(0.0, 0.0); nx * ny];
        x[0] = Complex32::new(1.0, 0.0);
        fft2d(&mut x, nx, ny, 1, false);
        assert!(x
            .iter()
            .all(|v| (v.re - 1.0).abs() < 1e-6 && v.im.abs() < 1e-6));
    }

    #[test]
    fn sizes() {
        assert!(supported(16) && supported(256) && supported(128));
        assert!(!supported(8) && !supported(512) && !supported(48));
        assert_eq!(FftParams::rows(16, 16, 3, false).workgroups(), 2);
        assert_eq!(FftParams::columns(256, 128, 1, true).workgroups(), 64);
    }
}
