//! Twin of `shaders/fft.wgsl`: batched radix-2 Stockham FFT along rows or columns of many
//! windows, with the same parameters, twiddle table and butterfly order, so that the kernel
//! can be checked value by value. The CPU engine itself uses rustfft; this transform exists to
//! test the kernel and is tested against a direct DFT.
//!
//! Layout: complex (`Complex32`, `vec2<f32>` in WGSL), window-major, row-major within a window (`n_windows × ny × nx`).
//! Unnormalised forward (exp(−2πi…)) and inverse (exp(+2πi…)), like rustfft.

use super::Complex32;
use bytemuck::{Pod, Zeroable};

/// Smallest and largest supported line length.
pub const MIN_SIZE: usize = 16;
pub const MAX_SIZE: usize = 256;

/// Values one workgroup transforms (`512 / n` lines of length n).
pub const GROUP_VALUES: usize = 512;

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

/// One pass over all lines of `data`, as the kernel does it (one line at a time here).
pub fn fft_lines(data: &mut [Complex32], p: &FftParams, twiddles: &[Complex32]) {
    let n = p.n as usize;
    let half = n / 2;
    let stride = p.elem_stride as usize;
    let mut a = vec![Complex32::new(0.0, 0.0); n];
    let mut b = a.clone();
    for g in 0..p.lines as usize {
        let base = p.line_base(g);
        for (pos, v) in a.iter_mut().enumerate() {
            *v = data[base + pos * stride];
        }
        for st in 0..p.log2n {
            let ns = 1usize << st;
            for j in 0..half {
                let k = j & (ns - 1);
                let mut w = twiddles[k << (p.log2n - 1 - st)];
                if p.inverse != 0 {
                    w.im = -w.im;
                }
                let v0 = a[j];
                let v1 = a[j + half] * w;
                let d = ((j >> st) << (st + 1)) + k;
                b[d] = v0 + v1;
                b[d + ns] = v0 - v1;
            }
            std::mem::swap(&mut a, &mut b);
        }
        for (pos, v) in a.iter().enumerate() {
            data[base + pos * stride] = *v;
        }
    }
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

    /// Direct 2-D DFT in f64 of one window.
    fn dft2d(x: &[Complex32], nx: usize, ny: usize, sign: f64) -> Vec<[f64; 2]> {
        let mut out = vec![[0.0f64; 2]; nx * ny];
        for ky in 0..ny {
            for kx in 0..nx {
                let (mut re, mut im) = (0.0, 0.0);
                for y in 0..ny {
                    for xx in 0..nx {
                        let a = sign
                            * 2.0
                            * std::f64::consts::PI
                            * ((kx * xx) as f64 / nx as f64 + (ky * y) as f64 / ny as f64);
                        let v = x[y * nx + xx];
                        let (c, s) = (a.cos(), a.sin());
                        re += v.re as f64 * c - v.im as f64 * s;
                        im += v.re as f64 * s + v.im as f64 * c;
                    }
                }
                out[ky * nx + kx] = [re, im];
            }
        }
        out
    }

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
        for &(nx, ny) in &[(16, 16), (32, 16), (16, 64)] {
            let windows = 2;
            let x = seeded(nx * ny * windows, (nx * 31 + ny) as u64);
            for (inverse, sign) in [(false, -1.0), (true, 1.0)] {
                let mut y = x.clone();
                fft2d(&mut y, nx, ny, windows, inverse);
                for w in 0..windows {
                    let r = dft2d(&x[w * nx * ny..(w + 1) * nx * ny], nx, ny, sign);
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
