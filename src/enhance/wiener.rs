//! Adaptive Wiener denoising with MATLAB `wiener2` behaviour: local mean μ and variance σ² of
//! an n × n neighbourhood (zero padding outside the frame, as `filter2` does; for even n the
//! neighbourhood reaches n/2 ahead and n/2 − 1 behind), noise ν² the frame's mean local
//! variance, out = μ + max(σ² − ν², 0) / max(σ², ν²) · (I − μ). Flat, noisy background is
//! smoothed; particles, whose local variance is high, pass almost unchanged.

use crate::image::Image;
use rayon::prelude::*;

pub fn apply(img: &mut Image, n: usize) {
    let (mean, var) = local_moments(img, n);
    let noise = var.iter().sum::<f64>() / var.len().max(1) as f64;
    img.data
        .par_iter_mut()
        .zip(mean.par_iter().zip(var.par_iter()))
        .for_each(|(v, (&mu, &s2))| {
            let gain = (s2 - noise).max(0.0) / s2.max(noise);
            let gain = if gain.is_finite() { gain } else { 0.0 };
            *v = (mu + gain * (*v as f64 - mu)) as f32;
        });
}

/// Local mean and variance (divided by n², zero padded), in f64: 16-bit squares in f32
/// would cancel.
fn local_moments(img: &Image, n: usize) -> (Vec<f64>, Vec<f64>) {
    let sums = box_sum(img, n, |v| v);
    let squares = box_sum(img, n, |v| v * v);
    let area = (n * n) as f64;
    let mean: Vec<f64> = sums.par_iter().map(|s| s / area).collect();
    let var = squares
        .par_iter()
        .zip(mean.par_iter())
        .map(|(s2, m)| (s2 / area - m * m).max(0.0))
        .collect();
    (mean, var)
}

/// Sum of f(v) over the n × n neighbourhood of each pixel, outside the frame counting zero.
fn box_sum(img: &Image, n: usize, f: impl Fn(f64) -> f64 + Sync) -> Vec<f64> {
    let (w, h) = (img.width, img.height);
    let ahead = n / 2;
    let behind = n - 1 - ahead;
    // Prefix sums turn each row's window sum into one subtraction.
    let window = |prefix: &[f64], i: usize, len: usize| {
        let hi = (i + ahead + 1).min(len);
        let lo = i.saturating_sub(behind);
        prefix[hi] - prefix[lo]
    };
    let mut rows = vec![0.0; w * h];
    rows.par_chunks_mut(w.max(1))
        .zip(img.data.par_chunks(w.max(1)))
        .for_each(|(out, src)| {
            let mut prefix = Vec::with_capacity(w + 1);
            prefix.push(0.0);
            for &v in src {
                prefix.push(prefix.last().unwrap() + f(v as f64));
            }
            for (x, o) in out.iter_mut().enumerate() {
                *o = window(&prefix, x, w);
            }
        });
    let mut out = vec![0.0; w * h];
    // Columns in strips of 64 so that each thread reads whole cache lines.
    const STRIP: usize = 64;
    let strips: Vec<usize> = (0..w).step_by(STRIP).collect();
    let cols: Vec<Vec<f64>> = strips
        .par_iter()
        .map(|&x0| {
            let x1 = (x0 + STRIP).min(w);
            let sw = x1 - x0;
            let mut prefix = vec![0.0; (h + 1) * sw];
            for y in 0..h {
                for c in 0..sw {
                    prefix[(y + 1) * sw + c] = prefix[y * sw + c] + rows[y * w + x0 + c];
                }
            }
            let mut col = vec![0.0; h * sw];
            for y in 0..h {
                let hi = (y + ahead + 1).min(h);
                let lo = y.saturating_sub(behind);
                for c in 0..sw {
                    col[y * sw + c] = prefix[hi * sw + c] - prefix[lo * sw + c];
                }
            }
            col
        })
        .collect();
    for (&x0, col) in strips.iter().zip(&cols) {
        let sw = col.len() / h.max(1);
        for y in 0..h {
            out[y * w + x0..y * w + x0 + sw].copy_from_slice(&col[y * sw..(y + 1) * sw]);
        }
    }
    out
}
