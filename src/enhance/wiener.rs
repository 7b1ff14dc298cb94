//! Adaptive Wiener denoising with MATLAB `wiener2` behaviour: local mean μ and variance σ² of
//! an n × n neighbourhood (zero padding outside the frame, as `filter2` does; for even n the
//! neighbourhood reaches n/2 ahead and n/2 − 1 behind), noise ν² the frame's mean local
//! variance, out = μ + max(σ² − ν², 0) / max(σ², ν²) · (I − μ). Flat, noisy background is
//! smoothed; particles, whose local variance is high, pass almost unchanged.

use crate::image::Image;
use rayon::prelude::*;

/// Rows a thread slides its neighbourhood sums over.
const BAND: usize = 64;

/// Up to this n a row's horizontal sums add the n column sums directly (vectorised);
/// beyond, a running sum slides along the row.
const DIRECT: usize = 8;

pub fn apply(img: &mut Image, n: usize) {
    let (w, h) = (img.width, img.height);
    let total: f64 = (0..h.div_ceil(BAND))
        .into_par_iter()
        .map(|b| {
            let mut t = 0.0;
            band_moments(img, n, b, |_, _, var| t += var.iter().sum::<f64>());
            t
        })
        .sum();
    let noise = total / img.data.len().max(1) as f64;
    let mut out = vec![0.0f32; img.data.len()];
    out.par_chunks_mut((BAND * w).max(1))
        .enumerate()
        .for_each(|(b, chunk)| {
            band_moments(img, n, b, |y, mean, var| {
                let row = &mut chunk[(y - b * BAND) * w..(y - b * BAND + 1) * w];
                for (((o, &mu), &s2), &v) in row.iter_mut().zip(mean).zip(var).zip(img.row(y)) {
                    let gain = (s2 - noise).max(0.0) / s2.max(noise);
                    let gain = if gain.is_finite() { gain } else { 0.0 };
                    *o = (mu + gain * (v as f64 - mu)) as f32;
                }
            })
        });
    img.data = out;
}

/// Calls `f(row, local mean, local variance)` for each row of band `b` (rows b·BAND …): column
/// sums of v and v² over the n rows slid down the band, then summed along the row (f64: exact
/// for integer 16-bit frames, in any order).
fn band_moments(img: &Image, n: usize, b: usize, f: impl FnMut(usize, &[f64], &[f64])) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2.
        return unsafe { band_moments_avx2(img, n, b, f) };
    }
    band_moments_in(img, n, b, f)
}

/// `band_moments` compiled for AVX2: four f64 lanes to a vector, the same operations.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn band_moments_avx2(img: &Image, n: usize, b: usize, f: impl FnMut(usize, &[f64], &[f64])) {
    band_moments_in(img, n, b, f)
}

#[inline(always)]
fn band_moments_in(img: &Image, n: usize, b: usize, mut f: impl FnMut(usize, &[f64], &[f64])) {
    let (w, h) = (img.width, img.height);
    let ahead = n / 2;
    let behind = n - 1 - ahead;
    let per_area = 1.0 / (n * n) as f64;
    let (y0, y1) = (b * BAND, ((b + 1) * BAND).min(h));
    // Column x of the frame at x + behind, zeros beyond the frame's edges.
    let mut sum = vec![0.0f64; w + n - 1];
    let mut sq = vec![0.0f64; w + n - 1];
    for y in y0.saturating_sub(behind)..(y0 + ahead + 1).min(h) {
        let cols = sum[behind..].iter_mut().zip(&mut sq[behind..]);
        for ((s, q), &v) in cols.zip(img.row(y)) {
            let v = v as f64;
            *s += v;
            *q += v * v;
        }
    }
    let (mut mean, mut var) = (vec![0.0; w], vec![0.0; w]);
    for y in y0..y1 {
        if y > y0 {
            let incoming = (y + ahead < h).then(|| img.row(y + ahead));
            let outgoing = (y > behind).then(|| img.row(y - behind - 1));
            let cols = sum[behind..].iter_mut().zip(&mut sq[behind..]);
            match (incoming, outgoing) {
                (Some(a), Some(r)) => {
                    for (((s, q), &a), &r) in cols.zip(a).zip(r) {
                        let (a, r) = (a as f64, r as f64);
                        *s += a - r;
                        *q += a * a - r * r;
                    }
                }
                (Some(a), None) => {
                    for ((s, q), &a) in cols.zip(a) {
                        let a = a as f64;
                        *s += a;
                        *q += a * a;
                    }
                }
                (None, Some(r)) => {
                    for ((s, q), &r) in cols.zip(r) {
                        let r = r as f64;
                        *s -= r;
                        *q -= r * r;
                    }
                }
                (None, None) => {}
            }
        }
        box_row(&sum, n, &mut mean);
        box_row(&sq, n, &mut var);
        for (m, v) in mean.iter_mut().zip(var.iter_mut()) {
            *m *= per_area;
            *v = (*v * per_area - *m * *m).max(0.0);
        }
        f(y, &mean, &var);
    }
}

/// out[x] = cols[x] + … + cols[x + n − 1].
#[inline(always)]
fn box_row(cols: &[f64], n: usize, out: &mut [f64]) {
    let w = out.len();
    if n <= DIRECT {
        out.copy_from_slice(&cols[..w]);
        for k in 1..n {
            for (o, &c) in out.iter_mut().zip(&cols[k..]) {
                *o += c;
            }
        }
    } else {
        let mut s: f64 = cols[..n - 1].iter().sum();
        for (x, o) in out.iter_mut().enumerate() {
            s += cols[x + n - 1];
            *o = s;
            s -= cols[x];
        }
    }
}
