//! Twin of `shaders/enhance_blur.wgsl`: one pass of the separable Gaussian background estimate
//! on a band of frame rows, edge pixels replicated. Pass [`AXIS_ROWS`] blurs along rows; pass
//! [`AXIS_COLUMNS_SUBTRACT`] blurs along columns and subtracts the result from the original,
//! clipped at zero (particles are brighter than the background); [`AXIS_COLUMNS_HIGHPASS`]
//! subtracts signed (high-pass, local normalisation) and [`AXIS_COLUMNS`] only blurs (the
//! local variance of local normalisation).
//!
//! Bindings: 0 `params` (uniform [`BlurParams`]), 1 `src` (storage f32, the band), 2 `weights`
//! (storage f32, 2·radius + 1 normalised taps), 3 `original` (storage f32, the band before any
//! blur), 4 `dst` (storage f32: laid out like the band for rows; `out_rows` rows for columns).

use bytemuck::{Pod, Zeroable};

pub const AXIS_ROWS: u32 = 0;
pub const AXIS_COLUMNS_SUBTRACT: u32 = 1;
pub const AXIS_COLUMNS_HIGHPASS: u32 = 2;
pub const AXIS_COLUMNS: u32 = 3;
/// Side of the square block of output pixels one workgroup of a column pass computes.
pub const BLOCK: u32 = 16;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct BlurParams {
    pub width: u32,
    /// Rows of the whole frame (where the replicated edge is).
    pub image_height: u32,
    /// Frame row of the band's first row.
    pub band_row0: u32,
    pub band_rows: u32,
    /// First output row, relative to the band.
    pub out_row0: u32,
    pub out_rows: u32,
    pub radius: u32,
    pub axis: u32,
}

/// Workgroups of one dispatch: 256 consecutive output pixels each along rows, a
/// [`BLOCK`] × [`BLOCK`] block of output pixels each along columns (the kernel loads the rows a
/// block's taps span into workgroup memory once).
pub fn workgroups(p: &BlurParams) -> usize {
    if p.axis == AXIS_ROWS {
        (p.out_rows as usize * p.width as usize).div_ceil(super::enhance_minmax::THREADS)
    } else {
        p.width.div_ceil(BLOCK) as usize * p.out_rows.div_ceil(BLOCK) as usize
    }
}

/// One invocation: output pixel `i` (row-major over `out_rows × width`).
#[inline]
pub fn pixel(p: &BlurParams, src: &[f32], weights: &[f32], original: &[f32], i: usize) -> f32 {
    let w = p.width as usize;
    let x = i % w;
    let r = p.radius as i64;
    if p.axis == AXIS_ROWS {
        let y = p.out_row0 as usize + i / w;
        let mut sum = 0.0f32;
        for (k, &wk) in weights.iter().enumerate() {
            let sx = (x as i64 + k as i64 - r).clamp(0, w as i64 - 1) as usize;
            sum += wk * src[y * w + sx];
        }
        sum
    } else {
        let y = (p.band_row0 + p.out_row0) as usize + i / w;
        let mut sum = 0.0f32;
        for (k, &wk) in weights.iter().enumerate() {
            let sy = (y as i64 + k as i64 - r).clamp(0, p.image_height as i64 - 1) as usize;
            sum += wk * src[(sy - p.band_row0 as usize) * w + x];
        }
        let original = original[(y - p.band_row0 as usize) * w + x];
        match p.axis {
            AXIS_COLUMNS_SUBTRACT => (original - sum).max(0.0),
            AXIS_COLUMNS_HIGHPASS => original - sum,
            _ => sum,
        }
    }
}

/// The whole dispatch.
pub fn run(p: &BlurParams, src: &[f32], weights: &[f32], original: &[f32], dst: &mut [f32]) {
    let w = p.width as usize;
    let n = p.out_rows as usize * w;
    let base = if p.axis == AXIS_ROWS {
        p.out_row0 as usize * w
    } else {
        0
    };
    for i in 0..n {
        dst[base + i] = pixel(p, src, weights, original, i);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::enhance::{subtract_background, Background};
    use crate::image::Image;

    /// Both passes over the whole frame as one band equal the CPU enhancement.
    #[test]
    fn two_passes_equal_subtract_background() {
        let (w, h) = (37, 23);
        let data: Vec<f32> = (0..w * h)
            .map(|i| ((i * 7919) % 251) as f32 + (i % w) as f32)
            .collect();
        let img = Image::from_vec(w, h, data.clone()).unwrap();
        let bg = Background {
            window: 9,
            sigma: 2.5,
        };
        let mut expected = img.clone();
        subtract_background(&mut expected, &bg);

        let weights = crate::enhance::gaussian_kernel(&bg);
        let radius = (weights.len() / 2) as u32;
        let mut p = BlurParams {
            width: w as u32,
            image_height: h as u32,
            band_row0: 0,
            band_rows: h as u32,
            out_row0: 0,
            out_rows: h as u32,
            radius,
            axis: AXIS_ROWS,
        };
        let mut rows = vec![0.0; w * h];
        run(&p, &data, &weights, &data, &mut rows);
        p.axis = AXIS_COLUMNS_SUBTRACT;
        let mut out = vec![0.0; w * h];
        run(&p, &rows, &weights, &data, &mut out);
        for (a, b) in out.iter().zip(&expected.data) {
            assert!((a - b).abs() <= 1e-4 * b.abs().max(1.0), "{a} vs {b}");
        }
    }
}
