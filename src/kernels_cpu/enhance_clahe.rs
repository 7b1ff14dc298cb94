//! Twin of `shaders/enhance_clahe.wgsl`: contrast-limited adaptive histogram equalisation on a
//! band of frame rows in three passes, [`MODE_HISTOGRAM`] (each pixel adds one to its tile's
//! bin), [`MODE_CDF`] (one invocation per tile: clipped, redistributed, cumulated) and
//! [`MODE_MAP`] (bilinear blend of the four neighbouring tiles' CDFs). The tables (bins, bin
//! thresholds, tiles of each column and row) are the CPU step's own (`enhance::clahe`).
//!
//! Bindings: 0 `params` (uniform [`ClaheParams`]), 1 `src` (storage f32, the band), 2 `axes`
//! (storage `[f32; 4]`: columns then frame rows), 3 `thresholds` (storage f32), 4 `hist`
//! (storage u32, [`BINS`] per tile), 5 `cdf` (storage f32, [`BINS`] + 1 per tile), 6 `dst`
//! (storage f32, the band).

use crate::enhance::clahe::KernelLayout;
use bytemuck::{Pod, Zeroable};

/// Bins of a tile's histogram (at most; an integer frame of few levels uses fewer).
pub const BINS: usize = 256;
pub const MODE_HISTOGRAM: u32 = 0;
pub const MODE_CDF: u32 = 1;
pub const MODE_MAP: u32 = 2;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct ClaheParams {
    pub width: u32,
    /// Frame row of the band's first row.
    pub band_row0: u32,
    /// Pixels of the band ([`MODE_CDF`]: tiles).
    pub len: u32,
    pub mode: u32,
    pub tiles_x: u32,
    pub tiles_y: u32,
    pub bins: u32,
    pub thresholds: u32,
    pub lo: f32,
    pub range: f32,
    pub quantum: f32,
    pub bin_width: f32,
    pub clip: f32,
    pub _pad: [u32; 3],
}

impl ClaheParams {
    /// The parameters of a frame of `width` columns spanning [lo, hi] laid out as `layout`
    /// (band, length and mode left to each pass).
    pub(crate) fn for_layout(
        width: usize,
        layout: &KernelLayout,
        lo: f32,
        hi: f32,
        clip: f64,
    ) -> ClaheParams {
        ClaheParams {
            width: width as u32,
            tiles_x: layout.tiles_x as u32,
            tiles_y: layout.tiles_y as u32,
            bins: layout.bins as u32,
            thresholds: layout.thresholds.len() as u32,
            lo,
            range: hi - lo,
            quantum: layout.quantum as f32,
            bin_width: layout.bin_width as f32,
            clip: clip as f32,
            ..Default::default()
        }
    }
}

fn bin_of(thresholds: &[f32], v: f32) -> usize {
    thresholds.partition_point(|&t| v >= t)
}

fn eval(p: &ClaheParams, cdf: &[f32], tile: usize, pos: f32) -> f32 {
    let k = (pos as usize).min(p.bins as usize - 1);
    let f = pos - k as f32;
    let c = &cdf[tile * (BINS + 1)..];
    c[k] + f * (c[k + 1] - c[k])
}

fn clip_tile(p: &ClaheParams, hist: &[u32], cdf: &mut [f32], tile: usize) {
    let bins = p.bins as usize;
    let h = &hist[tile * BINS..tile * BINS + bins];
    let n: u32 = h.iter().sum();
    let min_limit = n.div_ceil(BINS as u32);
    let limit = min_limit + (p.clip * (n - min_limit) as f32 + 0.5).floor() as u32;
    let excess: u32 = h.iter().map(|&c| c.max(limit) - limit).sum();
    let share = excess as f32 / p.bins as f32;
    let out = &mut cdf[tile * (BINS + 1)..(tile + 1) * (BINS + 1)];
    out[0] = 0.0;
    let mut total = 0.0f32;
    for (b, &c) in h.iter().enumerate() {
        total += c.min(limit) as f32 + share;
        out[b + 1] = total / n.max(1) as f32;
    }
}

/// The whole dispatch.
#[allow(clippy::too_many_arguments)]
pub fn run(
    p: &ClaheParams,
    src: &[f32],
    axes: &[[f32; 4]],
    thresholds: &[f32],
    hist: &mut [u32],
    cdf: &mut [f32],
    dst: &mut [f32],
) {
    let thresholds = &thresholds[..p.thresholds as usize];
    let w = p.width as usize;
    for i in 0..p.len as usize {
        if p.mode == MODE_CDF {
            clip_tile(p, hist, cdf, i);
            continue;
        }
        let column = axes[i % w];
        let row = axes[w + p.band_row0 as usize + i / w];
        let v = src[i];
        let tiles_x = p.tiles_x as usize;
        if p.mode == MODE_HISTOGRAM {
            let tile = row[0] as usize * tiles_x + column[0] as usize;
            hist[tile * BINS + bin_of(thresholds, v)] += 1;
            continue;
        }
        let pos = ((v - p.lo + p.quantum) / p.bin_width).clamp(0.0, p.bins as f32);
        let (tx0, tx1, fx) = (column[1] as usize, column[2] as usize, column[3]);
        let at = |ty: f32, tx: usize| eval(p, cdf, ty as usize * tiles_x + tx, pos);
        let top = at(row[1], tx0) * (1.0 - fx) + at(row[1], tx1) * fx;
        let bottom = at(row[2], tx0) * (1.0 - fx) + at(row[2], tx1) * fx;
        let f = top * (1.0 - row[3]) + bottom * row[3];
        dst[i] = p.lo + p.range * f;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::enhance::clahe::kernel_layout;
    use crate::enhance::Step;
    use crate::image::Image;

    /// The three passes over a 16-bit and a fractional frame equal the `clahe` step.
    #[test]
    fn three_passes_equal_the_clahe_step() {
        let (w, h) = (70, 45);
        let integer: Vec<f32> = (0..w * h)
            .map(|i| (1000 + (i * 7919) % 40_000 + 300 * (i % w)) as f32)
            .collect();
        let fractional: Vec<f32> = integer.iter().map(|v| v * 1.0e-3 + 0.25).collect();
        for (data, is_int) in [(integer, true), (fractional, false)] {
            let img = Image::from_vec(w, h, data.clone()).unwrap();
            let mut expected = img.clone();
            Step::Clahe {
                tile: 16,
                clip: 0.02,
            }
            .apply(&mut expected);
            let (lo, hi) = img.min_max();
            let l = kernel_layout(w, h, 16, lo, hi, is_int);
            let tiles = l.tiles_x * l.tiles_y;
            let base = ClaheParams::for_layout(w, &l, lo, hi, 0.02);
            let mut hist = vec![0u32; tiles * BINS];
            let mut cdf = vec![0.0f32; tiles * (BINS + 1)];
            let mut out = vec![0.0f32; w * h];
            for (mode, len) in [
                (MODE_HISTOGRAM, w * h),
                (MODE_CDF, tiles),
                (MODE_MAP, w * h),
            ] {
                let p = ClaheParams {
                    mode,
                    len: len as u32,
                    ..base
                };
                let (axes, thresholds) = (&l.axes, &l.thresholds);
                run(&p, &data, axes, thresholds, &mut hist, &mut cdf, &mut out);
            }
            for (a, b) in out.iter().zip(&expected.data) {
                assert!((a - b).abs() <= 1e-4 * b.abs(), "{a} vs {b}");
            }
        }
    }
}
