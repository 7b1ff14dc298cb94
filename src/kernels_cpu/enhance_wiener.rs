//! Twin of `shaders/enhance_wiener.wgsl`: MATLAB `wiener2` on a band of frame rows. Local mean
//! μ and variance σ² of an n × n neighbourhood, zero outside the frame (n / 2 ahead, n − 1 −
//! n / 2 behind), the variance taken about the mean so that 16-bit levels keep their precision
//! in f32. Pass [`MODE_VARIANCE`] writes σ² (the noise ν² is the frame's mean of it); pass
//! [`MODE_APPLY`] writes μ + max(σ² − ν², 0) / max(σ², ν²) · (v − μ).
//!
//! Bindings: 0 `params` (uniform [`WienerParams`]), 1 `src` (storage f32, the band from frame
//! row `band_row0`), 2 `dst` (storage f32, `out_rows` rows from band row `out_row0`).

use bytemuck::{Pod, Zeroable};

pub const MODE_VARIANCE: u32 = 0;
pub const MODE_APPLY: u32 = 1;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct WienerParams {
    pub width: u32,
    pub image_height: u32,
    pub band_row0: u32,
    pub out_row0: u32,
    pub out_rows: u32,
    pub n: u32,
    pub mode: u32,
    pub noise: f32,
}

/// Rows a neighbourhood reaches beyond its pixel (the band's halo).
pub fn reach(n: usize) -> usize {
    n / 2
}

/// One invocation: output pixel `i`.
pub fn pixel(p: &WienerParams, src: &[f32], i: usize) -> f32 {
    let w = p.width as i64;
    let x = (i % p.width as usize) as i64;
    let y = (p.band_row0 + p.out_row0) as i64 + (i / p.width as usize) as i64;
    let ahead = (p.n / 2) as i64;
    let behind = p.n as i64 - 1 - ahead;
    let (x0, x1) = ((x - behind).max(0), (x + ahead + 1).min(w));
    let (y0, y1) = (
        (y - behind).max(0),
        (y + ahead + 1).min(p.image_height as i64),
    );
    let area = (p.n * p.n) as f32;
    let row0 = p.band_row0 as i64;
    let at = |yy: i64, xx: i64| src[((yy - row0) * w + xx) as usize];
    let mut sum = 0.0f32;
    for yy in y0..y1 {
        for xx in x0..x1 {
            sum += at(yy, xx);
        }
    }
    let mean = sum / area;
    let mut sq = 0.0f32;
    for yy in y0..y1 {
        for xx in x0..x1 {
            let d = at(yy, xx) - mean;
            sq += d * d;
        }
    }
    let outside = area - ((y1 - y0) * (x1 - x0)) as f32;
    let variance = (sq + outside * mean * mean) / area;
    if p.mode == MODE_VARIANCE {
        return variance;
    }
    let top = (variance - p.noise).max(0.0);
    let bottom = variance.max(p.noise);
    let gain = if bottom > 0.0 { top / bottom } else { 0.0 };
    mean + gain * (at(y, x) - mean)
}

/// The whole dispatch.
pub fn run(p: &WienerParams, src: &[f32], dst: &mut [f32]) {
    let n = (p.out_rows * p.width) as usize;
    for (i, d) in dst[..n].iter_mut().enumerate() {
        *d = pixel(p, src, i);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::Image;

    /// Both passes over the whole frame equal the `wiener` step, for odd and even n.
    #[test]
    fn two_passes_equal_the_wiener_step() {
        let (w, h) = (23, 17);
        let data: Vec<f32> = (0..w * h)
            .map(|i| (20_000 + (i * 7919) % 2003) as f32)
            .collect();
        for n in [3usize, 4] {
            let mut expected = Image::from_vec(w, h, data.clone()).unwrap();
            crate::enhance::Step::Wiener { n }.apply(&mut expected);
            let mut p = WienerParams {
                width: w as u32,
                image_height: h as u32,
                out_rows: h as u32,
                n: n as u32,
                mode: MODE_VARIANCE,
                ..Default::default()
            };
            let mut var = vec![0.0; w * h];
            run(&p, &data, &mut var);
            p.noise = (var.iter().map(|&v| v as f64).sum::<f64>() / var.len() as f64) as f32;
            p.mode = MODE_APPLY;
            let mut out = vec![0.0; w * h];
            run(&p, &data, &mut out);
            for (a, b) in out.iter().zip(&expected.data) {
                assert!((a - b).abs() <= 1e-4 * b.abs(), "n {n}: {a} vs {b}");
            }
        }
    }
}
