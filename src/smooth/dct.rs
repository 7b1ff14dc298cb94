//! Orthonormal DCT-II through a complex FFT of the same length (Makhoul 1980), in 1-D and
//! separably in 2-D: the transform that diagonalises the Laplacian of the smoother.

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// Orthonormal 2-D DCT-II and its inverse on an nx × ny grid (x fastest).
pub(super) struct Dct2d {
    pub(super) nx: usize,
    pub(super) ny: usize,
    x: Dct1d,
    y: Dct1d,
}

impl Dct2d {
    pub(super) fn new(nx: usize, ny: usize) -> Self {
        let mut planner = FftPlanner::new();
        Dct2d {
            nx,
            ny,
            x: Dct1d::new(nx, &mut planner),
            y: Dct1d::new(ny, &mut planner),
        }
    }

    pub(super) fn forward(&self, data: &[f64]) -> Vec<f64> {
        self.apply(data, Dct1d::forward)
    }

    pub(super) fn inverse(&self, data: &[f64]) -> Vec<f64> {
        self.apply(data, Dct1d::inverse)
    }

    fn apply(&self, data: &[f64], op: fn(&Dct1d, &mut [f64], &mut Vec<Complex<f64>>)) -> Vec<f64> {
        let (nx, ny) = (self.nx, self.ny);
        let mut out = data.to_vec();
        let mut scratch = Vec::new();
        for row in out.chunks_exact_mut(nx) {
            op(&self.x, row, &mut scratch);
        }
        let mut column = vec![0.0; ny];
        for ix in 0..nx {
            for iy in 0..ny {
                column[iy] = out[iy * nx + ix];
            }
            op(&self.y, &mut column, &mut scratch);
            for iy in 0..ny {
                out[iy * nx + ix] = column[iy];
            }
        }
        out
    }
}

/// Orthonormal DCT-II of length n through one complex FFT of length n (Makhoul 1980):
/// reorder even samples forwards and odd samples backwards, transform, rotate by e^(−iπk/2n).
struct Dct1d {
    n: usize,
    forward: Arc<dyn Fft<f64>>,
    inverse: Arc<dyn Fft<f64>>,
    /// e^(−iπk/2n).
    twiddle: Vec<Complex<f64>>,
    /// Orthonormal scale of coefficient k.
    scale: Vec<f64>,
}

impl Dct1d {
    fn new(n: usize, planner: &mut FftPlanner<f64>) -> Self {
        let twiddle = (0..n)
            .map(|k| Complex::from_polar(1.0, -std::f64::consts::PI * k as f64 / (2.0 * n as f64)))
            .collect();
        let scale = (0..n)
            .map(|k| {
                if k == 0 {
                    (1.0 / n as f64).sqrt()
                } else {
                    (2.0 / n as f64).sqrt()
                }
            })
            .collect();
        Dct1d {
            n,
            forward: planner.plan_fft_forward(n),
            inverse: planner.plan_fft_inverse(n),
            twiddle,
            scale,
        }
    }

    fn forward(&self, x: &mut [f64], buf: &mut Vec<Complex<f64>>) {
        let n = self.n;
        buf.clear();
        buf.resize(n, Complex::default());
        for i in 0..n.div_ceil(2) {
            buf[i] = Complex::new(x[2 * i], 0.0);
        }
        for i in 0..n / 2 {
            buf[n - 1 - i] = Complex::new(x[2 * i + 1], 0.0);
        }
        self.forward.process(buf);
        for k in 0..n {
            x[k] = (buf[k] * self.twiddle[k]).re * self.scale[k];
        }
    }

    fn inverse(&self, x: &mut [f64], buf: &mut Vec<Complex<f64>>) {
        let n = self.n;
        buf.clear();
        buf.resize(n, Complex::default());
        let y = |k: usize| if k < n { x[k] / self.scale[k] } else { 0.0 };
        for (k, b) in buf.iter_mut().enumerate() {
            *b = Complex::new(y(k), -y(n - k)) * self.twiddle[k].conj();
        }
        self.inverse.process(buf);
        let norm = 1.0 / n as f64;
        for i in 0..n.div_ceil(2) {
            x[2 * i] = buf[i].re * norm;
        }
        for i in 0..n / 2 {
            x[2 * i + 1] = buf[n - 1 - i].re * norm;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive_dct(x: &[f64]) -> Vec<f64> {
        let n = x.len() as f64;
        (0..x.len())
            .map(|k| {
                let s = if k == 0 {
                    (1.0 / n).sqrt()
                } else {
                    (2.0 / n).sqrt()
                };
                s * x
                    .iter()
                    .enumerate()
                    .map(|(i, v)| {
                        v * (std::f64::consts::PI * (2 * i + 1) as f64 * k as f64 / (2.0 * n)).cos()
                    })
                    .sum::<f64>()
            })
            .collect()
    }

    #[test]
    fn dct_matches_the_definition_and_inverts() {
        let mut planner = FftPlanner::new();
        for n in [1, 2, 5, 8, 13] {
            let d = Dct1d::new(n, &mut planner);
            let x: Vec<f64> = (0..n).map(|i| ((i * 7 + 3) % 11) as f64 - 4.5).collect();
            let mut y = x.clone();
            let mut buf = Vec::new();
            d.forward(&mut y, &mut buf);
            for (a, b) in y.iter().zip(naive_dct(&x)) {
                assert!((a - b).abs() < 1e-12, "n = {n}");
            }
            d.inverse(&mut y, &mut buf);
            for (a, b) in y.iter().zip(&x) {
                assert!((a - b).abs() < 1e-12, "n = {n}");
            }
        }
    }
}
