//! Adaptive Wiener denoising with MATLAB `wiener2` behaviour: local mean μ and variance σ² of
//! an n × n neighbourhood (zero padding outside the frame, as `filter2` does; for even n the
//! neighbourhood reaches n/2 ahead and n/2 − 1 behind), noise ν² the frame's mean local
//! variance, out = μ + max(σ² − ν², 0) / max(σ², ν²) · (I − μ). Flat, noisy background is
//! smoothed; particles, whose local variance is high, pass almost unchanged.

use crate::image::Image;
use rayon::prelude::*;

/// Rows a thread slides its neighbourhood sums over.
const BAND: usize = 64;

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

/// Calls `f(row, local mean, local variance)` for each row of band `b` (rows b·BAND …), the
/// n × n sums slid down the band column by column (f64: exact for integer 16-bit frames).
fn band_moments(img: &Image, n: usize, b: usize, mut f: impl FnMut(usize, &[f64], &[f64])) {
    let (w, h) = (img.width, img.height);
    let ahead = n / 2;
    let behind = n - 1 - ahead;
    let area = (n * n) as f64;
    let (y0, y1) = (b * BAND, ((b + 1) * BAND).min(h));
    let mut sum = vec![0.0f64; w];
    let mut sq = vec![0.0f64; w];
    let add = |sum: &mut [f64], sq: &mut [f64], y: usize, sign: f64| {
        for ((s, q), &v) in sum.iter_mut().zip(sq.iter_mut()).zip(img.row(y)) {
            let v = v as f64;
            *s += sign * v;
            *q += sign * v * v;
        }
    };
    for y in y0.saturating_sub(behind)..(y0 + ahead + 1).min(h) {
        add(&mut sum, &mut sq, y, 1.0);
    }
    let (mut mean, mut var) = (vec![0.0; w], vec![0.0; w]);
    let (mut ps, mut pq) = (vec![0.0; w + 1], vec![0.0; w + 1]);
    for y in y0..y1 {
        if y > y0 {
            if y + ahead < h {
                add(&mut sum, &mut sq, y + ahead, 1.0);
            }
            if y > behind {
                add(&mut sum, &mut sq, y - behind - 1, -1.0);
            }
        }
        for x in 0..w {
            ps[x + 1] = ps[x] + sum[x];
            pq[x + 1] = pq[x] + sq[x];
        }
        for x in 0..w {
            let (lo, hi) = (x.saturating_sub(behind), (x + ahead + 1).min(w));
            let m = (ps[hi] - ps[lo]) / area;
            mean[x] = m;
            var[x] = ((pq[hi] - pq[lo]) / area - m * m).max(0.0);
        }
        f(y, &mean, &var);
    }
}
