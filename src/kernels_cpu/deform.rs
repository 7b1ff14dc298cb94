//! Twin of `shaders/deform.wgsl`: resamples a frame along a displacement predictor given on the
//! vector grid, out(x) = image(x + factor·d(x)), with d interpolated bilinearly between the grid's
//! vectors (extrapolated linearly from the outermost cells out to the frame's edges: held
//! constant, it would leave the pixels between the outermost vectors and the edge deformed by
//! the wrong displacement wherever the flow has a gradient) and the image sampled bilinearly, by Keys'
//! bicubic convolution, or by a cubic or quintic B-spline (the image buffer then holds B-spline
//! coefficients, see [`bspline_coefficients`] and [`bspline5_coefficients`]). Samples outside
//! the frame take the edge value.
//!
//! `factor` is 1 to deform frame B only, and −½ / +½ for frames A / B in symmetric deformation.
//!
//! A frame larger than one storage binding is deformed in row bands: a dispatch writes output
//! rows `row0 .. row0 + rows` and its image buffer holds only frame rows `image_row0 ..
//! image_row0 + image_rows`, those the band reads ([`rows_read`]). Positions, the predictor and
//! the edge clamping stay in frame coordinates, so a band's pixels equal the whole frame's.
//!
//! Bindings: 0 `params` (uniform [`DeformParams`]), 1 `image` (storage f32, width ×
//! image_rows), 2 `grid_u` and 3 `grid_v` (storage f32, grid_ny × grid_nx, x fastest), 4 `out`
//! (storage f32, width × rows).

use bytemuck::{Pod, Zeroable};
use rayon::prelude::*;
use std::ops::Range;

pub const INTERP_BILINEAR: u32 = 0;
pub const INTERP_BICUBIC: u32 = 1;
pub const INTERP_BSPLINE: u32 = 2;
/// Quintic B-spline: six taps per axis, a smaller sub-pixel bias than the cubic one (its
/// interpolation error of a particle image's spectrum is of higher order).
pub const INTERP_BSPLINE5: u32 = 3;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct DeformParams {
    pub width: u32,
    pub height: u32,
    pub grid_nx: u32,
    pub grid_ny: u32,
    /// Position (pixels) of vector (0, 0).
    pub grid_x0: f32,
    pub grid_y0: f32,
    /// Distance between neighbouring vectors (pixels).
    pub grid_dx: f32,
    pub grid_dy: f32,
    pub factor: f32,
    pub interpolation: u32,
    /// The output rows `row0 .. row0 + rows` of the frame.
    pub row0: u32,
    pub rows: u32,
    /// The frame rows `image_row0 .. image_row0 + image_rows` the image buffer holds.
    pub image_row0: u32,
    pub image_rows: u32,
    pub _pad: [u32; 2],
}

impl DeformParams {
    /// The parameters of the whole `width × height` frame (one dispatch).
    #[allow(clippy::too_many_arguments)]
    pub fn frame(
        width: usize,
        height: usize,
        (grid_nx, grid_ny): (usize, usize),
        (grid_x0, grid_y0): (f32, f32),
        (grid_dx, grid_dy): (f32, f32),
        factor: f32,
        interpolation: u32,
    ) -> Self {
        DeformParams {
            width: width as u32,
            height: height as u32,
            grid_nx: grid_nx as u32,
            grid_ny: grid_ny as u32,
            grid_x0,
            grid_y0,
            grid_dx,
            grid_dy,
            factor,
            interpolation,
            row0: 0,
            rows: height as u32,
            image_row0: 0,
            image_rows: height as u32,
            _pad: [0; 2],
        }
    }

    /// The same deformation restricted to output rows `out` read from an image buffer that
    /// holds frame rows `image`.
    pub fn band(&self, out: Range<usize>, image: Range<usize>) -> Self {
        DeformParams {
            row0: out.start as u32,
            rows: out.len() as u32,
            image_row0: image.start as u32,
            image_rows: image.len() as u32,
            ..*self
        }
    }

    /// The frame rows the image buffer holds, as a signed range for the tap arithmetic.
    #[inline(always)]
    fn image_band(&self) -> (i64, i64) {
        let r0 = self.image_row0 as i64;
        (r0, r0 + self.image_rows as i64)
    }
}

/// Cell of a position along one grid axis of `n` vectors: the two neighbouring vectors and the
/// fraction between them, the outermost cell's beyond the outermost vectors (the fraction is
/// then below 0 or above 1: linear extrapolation); a single vector is the value everywhere.
#[inline]
fn grid_cell(pos: f32, origin: f32, step: f32, n: usize) -> (usize, usize, f32) {
    if n < 2 {
        return (0, 0, 0.0);
    }
    let g = (pos - origin) / step;
    let i0 = (g.max(0.0) as usize).min(n - 2);
    (i0, i0 + 1, g - i0 as f32)
}

/// The predictor at pixel position (x, y): bilinear between grid vectors, extrapolated linearly
/// beyond the outermost ones.
#[inline]
pub fn predictor_at(
    p: &DeformParams,
    grid_u: &[f32],
    grid_v: &[f32],
    x: f32,
    y: f32,
) -> (f32, f32) {
    let (nx, ny) = (p.grid_nx as usize, p.grid_ny as usize);
    let (i0, i1, fx) = grid_cell(x, p.grid_x0, p.grid_dx, nx);
    let (j0, j1, fy) = grid_cell(y, p.grid_y0, p.grid_dy, ny);
    let lerp2 = |g: &[f32]| {
        let top = g[j0 * nx + i0] * (1.0 - fx) + g[j0 * nx + i1] * fx;
        let bottom = g[j1 * nx + i0] * (1.0 - fx) + g[j1 * nx + i1] * fx;
        top * (1.0 - fy) + bottom * fy
    };
    (lerp2(grid_u), lerp2(grid_v))
}

/// Keys' cubic convolution kernel (a = −½) weights for the four taps around fraction t.
#[inline]
fn keys_weights(t: f32) -> [f32; 4] {
    let a = -0.5f32;
    let w = |x: f32| {
        let x = x.abs();
        if x <= 1.0 {
            (a + 2.0) * x * x * x - (a + 3.0) * x * x + 1.0
        } else if x < 2.0 {
            a * x * x * x - 5.0 * a * x * x + 8.0 * a * x - 4.0 * a
        } else {
            0.0
        }
    };
    [w(1.0 + t), w(t), w(1.0 - t), w(2.0 - t)]
}

/// Cubic B-spline basis weights for the four taps around fraction t (multiplications by ⅙
/// rather than divisions, the weights summing to one by construction).
#[inline]
fn bspline_weights(t: f32) -> [f32; 4] {
    const SIXTH: f32 = 1.0 / 6.0;
    let (t2, t3) = (t * t, t * t * t);
    let w3 = SIXTH * t3;
    let w0 = SIXTH + 0.5 * (t2 - t) - w3;
    let w1 = 2.0 / 3.0 - t2 + 0.5 * t3;
    [w0, w1, 1.0 - w0 - w1 - w3, w3]
}

/// Quintic B-spline basis weights for the six taps −2 … 3 around fraction t (Thévenaz, Blu &
/// Unser 2000), the two ends and the symmetric pairs written around the centre.
#[inline]
fn bspline5_weights(t: f32) -> [f32; 6] {
    let t2 = t * t;
    let w5 = (1.0 / 120.0) * t * t2 * t2;
    let u2 = t2 - t;
    let u4 = u2 * u2;
    let c = t - 0.5;
    let q = u2 * (u2 - 3.0);
    let w0 = (1.0 / 24.0) * (1.0 / 5.0 + u2 + u4) - w5;
    let (a0, a1) = (
        (1.0 / 24.0) * (u2 * (u2 - 5.0) + 46.0 / 5.0),
        (-1.0 / 12.0) * c * (q + 4.0),
    );
    let (b0, b1) = (
        (1.0 / 16.0) * (9.0 / 5.0 - q),
        (1.0 / 24.0) * c * (u4 - u2 - 5.0),
    );
    [w0, b0 + b1, a0 + a1, a0 - a1, b0 - b1, w5]
}

/// floor(x) as an integer and the fraction x − floor(x), without a libm call (the baseline
/// x86-64 target has no rounding instruction).
#[inline]
fn split(x: f32) -> (i64, f32) {
    let i = x as i64;
    let i = i - (x < i as f32) as i64;
    (i, x - i as f32)
}

/// The image (or coefficient plane) sampled at (x, y). Taps outside the frame take the edge
/// value; samples whose taps are all inside read the image without clamping.
#[inline]
pub fn sample(p: &DeformParams, image: &[f32], x: f32, y: f32) -> f32 {
    match p.interpolation {
        INTERP_BILINEAR => sample_as::<INTERP_BILINEAR>(p, image, x, y),
        INTERP_BICUBIC => sample_as::<INTERP_BICUBIC>(p, image, x, y),
        INTERP_BSPLINE5 => sample_as::<INTERP_BSPLINE5>(p, image, x, y),
        _ => sample_as::<INTERP_BSPLINE>(p, image, x, y),
    }
}

/// The N × N taps around (x, y) (N/2 − 1 before the sample position) with the weights of
/// `weights`, summed along y per column, then across the columns. Taps outside the frame take
/// the edge value; samples whose taps are all inside read the image without clamping.
#[inline(always)]
fn spline_sample<const N: usize>(
    p: &DeformParams,
    image: &[f32],
    x: f32,
    y: f32,
    weights: impl Fn(f32) -> [f32; N],
) -> f32 {
    let (w, h) = (p.width as i64, p.height as i64);
    let (lo, hi) = p.image_band();
    let before = (N / 2 - 1) as i64;
    let (i, tx) = split(x);
    let (j, ty) = split(y);
    let (wx, wy) = (weights(tx), weights(ty));
    let mut acc = [0.0f32; N];
    let after = N as i64 - before;
    if i >= before && j - before >= lo && i + after <= w && j + after <= hi {
        let o = ((j - before - lo) * w + i - before) as usize;
        let w = w as usize;
        let taps = &image[o..o + (N - 1) * w + N];
        for (b, &wyb) in wy.iter().enumerate() {
            let r: &[f32; N] = taps[b * w..b * w + N].try_into().unwrap();
            for a in 0..N {
                acc[a] += wyb * r[a];
            }
        }
    } else {
        let at = |a: i64, b: i64| {
            image[(((j + b).clamp(0, h - 1) - lo) * w + (i + a).clamp(0, w - 1)) as usize]
        };
        for (b, &wyb) in wy.iter().enumerate() {
            for (a, acc) in acc.iter_mut().enumerate() {
                *acc += wyb * at(a as i64 - before, b as i64 - before);
            }
        }
    }
    let mut sum = wx[0] * acc[0];
    for a in 1..N {
        sum += wx[a] * acc[a];
    }
    sum
}

/// [`sample`] for one interpolation, fixed at compile time so that row loops carry no branch.
#[inline(always)]
fn sample_as<const INTERP: u32>(p: &DeformParams, image: &[f32], x: f32, y: f32) -> f32 {
    match INTERP {
        INTERP_BILINEAR => {}
        INTERP_BICUBIC => return spline_sample(p, image, x, y, keys_weights),
        INTERP_BSPLINE5 => return spline_sample(p, image, x, y, bspline5_weights),
        _ => return spline_sample(p, image, x, y, bspline_weights),
    }
    let (w, h) = (p.width as i64, p.height as i64);
    let (lo, hi) = p.image_band();
    let (i, tx) = split(x);
    let (j, ty) = split(y);
    let at = |a: i64, b: i64| {
        image[(((j + b).clamp(0, h - 1) - lo) * w + (i + a).clamp(0, w - 1)) as usize]
    };
    let rows: [[f32; 2]; 2] = if i >= 0 && j >= lo && i + 1 < w && j + 1 < hi {
        let o = ((j - lo) * w + i) as usize;
        let (w, image) = (w as usize, &image[o..]);
        [[image[0], image[1]], [image[w], image[w + 1]]]
    } else {
        [[at(0, 0), at(1, 0)], [at(0, 1), at(1, 1)]]
    };
    let top = rows[0][0] * (1.0 - tx) + rows[0][1] * tx;
    let bottom = rows[1][0] * (1.0 - tx) + rows[1][1] * tx;
    top * (1.0 - ty) + bottom * ty
}

/// One invocation's work: output pixel (x, y).
#[inline]
pub fn deform_pixel(
    p: &DeformParams,
    image: &[f32],
    grid_u: &[f32],
    grid_v: &[f32],
    x: usize,
    y: usize,
) -> f32 {
    let (fx, fy) = (x as f32, y as f32);
    let (u, v) = predictor_at(p, grid_u, grid_v, fx, fy);
    sample(p, image, fx + p.factor * u, fy + p.factor * v)
}

/// The pixels `pixels` along one axis grouped into spans that share a grid cell of
/// [`grid_cell`]: (first vector, second vector, pixels), in order.
fn cell_spans(
    pixels: Range<usize>,
    origin: f32,
    step: f32,
    n: usize,
) -> Vec<(usize, usize, Range<usize>)> {
    let mut spans: Vec<(usize, usize, Range<usize>)> = Vec::new();
    for x in pixels {
        let (i0, i1, _) = grid_cell(x as f32, origin, step, n);
        match spans.last_mut() {
            Some((j0, j1, r)) if (*j0, *j1) == (i0, i1) => r.end = x + 1,
            _ => spans.push((i0, i1, x..x + 1)),
        }
    }
    spans
}

/// The frame rows the dispatch of `p` reads for its output rows (the taps of every sample,
/// after the edge clamping), with one row of margin each way for rounding; the whole frame
/// where the predictor is not finite. Within a grid cell the sample row y + factor·v(x, y) is
/// bilinear in (x, y), so its extremes over a cell's pixels are at their corners: the bound
/// costs four predictor evaluations per cell, not one per pixel.
pub fn rows_read(p: &DeformParams, grid_u: &[f32], grid_v: &[f32]) -> Range<usize> {
    let (w, h) = (p.width as usize, p.height as usize);
    let out = p.row0 as usize..(p.row0 + p.rows) as usize;
    if out.is_empty() {
        return 0..0;
    }
    let (nx, ny) = (p.grid_nx as usize, p.grid_ny as usize);
    let xs = cell_spans(0..w, p.grid_x0, p.grid_dx, nx);
    let ys = cell_spans(out, p.grid_y0, p.grid_dy, ny);
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for (_, _, ry) in &ys {
        for y in [ry.start, ry.end - 1] {
            for (_, _, rx) in &xs {
                for x in [rx.start, rx.end - 1] {
                    let (_, v) = predictor_at(p, grid_u, grid_v, x as f32, y as f32);
                    let sy = y as f32 + p.factor * v;
                    lo = lo.min(sy);
                    hi = hi.max(sy);
                }
            }
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return 0..h;
    }
    let (before, taps) = match p.interpolation {
        INTERP_BILINEAR => (0, 2),
        INTERP_BSPLINE5 => (2, 6),
        _ => (1, 4),
    };
    let first = lo.floor() as i64 - before - 1;
    let last = hi.floor() as i64 - before + taps;
    let clamp = |r: i64| r.clamp(0, h as i64 - 1) as usize;
    clamp(first)..clamp(last) + 1
}

/// The whole dispatch, rows in parallel: [`deform_pixel`] for every pixel of the output rows,
/// with the predictor's interpolation split by axis — between grid rows once per pixel row,
/// then along the row over the spans of pixels that share a grid cell (found once per
/// dispatch). Equal to [`deform_pixel`] up to f32 rounding.
pub fn run(p: &DeformParams, image: &[f32], grid_u: &[f32], grid_v: &[f32], out: &mut [f32]) {
    let w = p.width as usize;
    assert!(
        image.len() >= w * p.image_rows as usize
            && out.len() == w * p.rows as usize
            && p.image_row0 + p.image_rows <= p.height,
        "deformation buffers smaller than the band (see check_sizes)"
    );
    let (nx, ny) = (p.grid_nx as usize, p.grid_ny as usize);
    let fx: Vec<f32> = (0..w)
        .map(|x| grid_cell(x as f32, p.grid_x0, p.grid_dx, nx).2)
        .collect();
    let spans = cell_spans(0..w, p.grid_x0, p.grid_dx, nx);
    out.par_chunks_mut(w)
        .enumerate()
        .with_min_len(4)
        .for_each_init(
            || {
                (
                    vec![0.0f32; nx],
                    vec![0.0f32; nx],
                    vec![0.0f32; w],
                    vec![0.0f32; w],
                )
            },
            |(ru, rv, pu, pv), (k, row)| {
                let y = p.row0 as usize + k;
                // The predictor along this pixel row, at every grid column, then every pixel.
                let (j0, j1, fy) = grid_cell(y as f32, p.grid_y0, p.grid_dy, ny);
                let (u0, u1) = (&grid_u[j0 * nx..][..nx], &grid_u[j1 * nx..][..nx]);
                let (v0, v1) = (&grid_v[j0 * nx..][..nx], &grid_v[j1 * nx..][..nx]);
                for i in 0..nx {
                    ru[i] = u0[i] * (1.0 - fy) + u1[i] * fy;
                    rv[i] = v0[i] * (1.0 - fy) + v1[i] * fy;
                }
                for (i0, i1, r) in &spans {
                    let (a0, a1, b0, b1) = (ru[*i0], ru[*i1], rv[*i0], rv[*i1]);
                    let (pu, pv, fx) = (&mut pu[r.clone()], &mut pv[r.clone()], &fx[r.clone()]);
                    for ((u, v), &f) in pu.iter_mut().zip(pv.iter_mut()).zip(fx) {
                        *u = a0 * (1.0 - f) + a1 * f;
                        *v = b0 * (1.0 - f) + b1 * f;
                    }
                }
                let row_of = match p.interpolation {
                    INTERP_BILINEAR => deform_row::<INTERP_BILINEAR>,
                    INTERP_BICUBIC => deform_row::<INTERP_BICUBIC>,
                    INTERP_BSPLINE5 => deform_row::<INTERP_BSPLINE5>,
                    _ => deform_row::<INTERP_BSPLINE>,
                };
                row_of(p, image, pu, pv, y as f32, row);
            },
        );
}

/// One output row, given the predictor (pu, pv) at every pixel of it. On x86-64 with AVX2,
/// eight pixels at a time where that is possible ([`avx2`]); the rest pixel by pixel.
fn deform_row<const INTERP: u32>(
    p: &DeformParams,
    image: &[f32],
    pu: &[f32],
    pv: &[f32],
    y: f32,
    row: &mut [f32],
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2; `run` checked that `image` holds the whole frame.
        unsafe { avx2::deform_row::<INTERP>(p, image, pu, pv, y, row) };
        return;
    }
    deform_pixels::<INTERP>(p, image, pu, pv, y, 0, row);
}

/// Pixels x0, x0 + 1, … of a row, one by one.
#[inline(always)]
fn deform_pixels<const INTERP: u32>(
    p: &DeformParams,
    image: &[f32],
    pu: &[f32],
    pv: &[f32],
    y: f32,
    x0: usize,
    out: &mut [f32],
) {
    let f = p.factor;
    for (k, o) in out.iter_mut().enumerate() {
        let x = x0 + k;
        *o = sample_as::<INTERP>(p, image, x as f32 + f * pu[x], y + f * pv[x]);
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2;

/// The buffers must match the band and grid sizes of `p`, and the band lie inside the frame
/// (the kernel has no bounds logic).
pub fn check_sizes(
    p: &DeformParams,
    image: &[f32],
    grid_u: &[f32],
    grid_v: &[f32],
) -> crate::error::Result<()> {
    let n = p.width as usize * p.image_rows as usize;
    let cells = p.grid_nx as usize * p.grid_ny as usize;
    let inside = p.row0 as u64 + p.rows as u64 <= p.height as u64
        && p.image_row0 as u64 + p.image_rows as u64 <= p.height as u64;
    if image.len() != n || grid_u.len() != cells || grid_v.len() != cells || cells == 0 || !inside {
        return Err(crate::error::Error::Mismatch(format!(
            "deformation of rows {}..{} of a {}×{} frame from rows {}..{} on a {}×{} grid got {} \
             pixels and {}/{} vectors",
            p.row0,
            p.row0 as u64 + p.rows as u64,
            p.width,
            p.height,
            p.image_row0,
            p.image_row0 as u64 + p.image_rows as u64,
            p.grid_nx,
            p.grid_ny,
            image.len(),
            grid_u.len(),
            grid_v.len()
        )));
    }
    Ok(())
}

/// [`run`] into `out` (any length; resized, its allocation kept: [`run`] writes every
/// pixel, so a reused frame needs no clearing and no page faults), after [`check_sizes`].
pub fn run_checked(
    p: &DeformParams,
    image: &[f32],
    grid_u: &[f32],
    grid_v: &[f32],
    mut out: Vec<f32>,
) -> crate::error::Result<Vec<f32>> {
    check_sizes(p, image, grid_u, grid_v)?;
    out.resize(p.width as usize * p.rows as usize, 0.0);
    run(p, image, grid_u, grid_v, &mut out);
    Ok(out)
}

pub use super::bspline_prefilter::{bspline5_coefficients, bspline_coefficients};

#[cfg(test)]
mod tests {
    use super::*;

    const EVERY_INTERPOLATION: [u32; 4] = [
        INTERP_BILINEAR,
        INTERP_BICUBIC,
        INTERP_BSPLINE,
        INTERP_BSPLINE5,
    ];

    fn params(w: usize, h: usize, interpolation: u32) -> DeformParams {
        DeformParams {
            width: w as u32,
            height: h as u32,
            grid_nx: 2,
            grid_ny: 2,
            grid_x0: 0.0,
            grid_y0: 0.0,
            grid_dx: (w - 1) as f32,
            grid_dy: (h - 1) as f32,
            factor: 1.0,
            interpolation,
            row0: 0,
            rows: h as u32,
            image_row0: 0,
            image_rows: h as u32,
            _pad: [0; 2],
        }
    }

    /// The sample buffer of an interpolation: the pixels, or their B-spline coefficients.
    fn prepared(img: &[f32], w: usize, h: usize, interp: u32) -> Vec<f32> {
        match interp {
            INTERP_BSPLINE => bspline_coefficients(img, w, h),
            INTERP_BSPLINE5 => bspline5_coefficients(img, w, h),
            _ => img.to_vec(),
        }
    }

    #[test]
    fn every_interpolation_reproduces_pixels_and_linear_ramps() {
        // Large enough that the quintic prefilter's mirrored edges (its slower pole decays as
        // 0.43ᵏ) do not reach the sample points.
        let (w, h) = (40, 36);
        let img: Vec<f32> = (0..w * h)
            .map(|i| 3.0 * (i % w) as f32 + 2.0 * (i / w) as f32)
            .collect();
        for interp in EVERY_INTERPOLATION {
            let p = params(w, h, interp);
            let data = prepared(&img, w, h, interp);
            // Interior sample points away from the clamped border.
            for &(x, y) in &[(18.0f32, 17.0f32), (17.3, 18.6), (20.5, 17.25)] {
                let expect = 3.0 * x + 2.0 * y;
                let got = sample(&p, &data, x, y);
                assert!(
                    (got - expect).abs() < 1e-3,
                    "interp {interp} at ({x},{y}): {got} vs {expect}"
                );
            }
        }
    }

    #[test]
    fn cubic_methods_are_exact_on_quadratics_where_bilinear_is_not() {
        let (w, h) = (32, 32);
        let f = |x: f32, y: f32| 0.05 * x * x - 0.03 * x * y + 0.02 * y * y;
        let img: Vec<f32> = (0..w * h)
            .map(|i| f((i % w) as f32, (i / w) as f32))
            .collect();
        let (x, y) = (15.4f32, 13.7f32);
        let bilinear = sample(&params(w, h, INTERP_BILINEAR), &img, x, y);
        let bicubic = sample(&params(w, h, INTERP_BICUBIC), &img, x, y);
        let coeffs = bspline_coefficients(&img, w, h);
        let bspline = sample(&params(w, h, INTERP_BSPLINE), &coeffs, x, y);
        assert!((bilinear - f(x, y)).abs() > 5e-3);
        assert!((bicubic - f(x, y)).abs() < 2e-3, "{bicubic} vs {}", f(x, y));
        assert!((bspline - f(x, y)).abs() < 2e-3, "{bspline} vs {}", f(x, y));
    }

    #[test]
    fn the_quintic_spline_is_exact_on_quartics_where_the_cubic_is_not() {
        let (w, h) = (48, 44);
        // Centred on the frame so that the values stay modest in f32.
        let f = |x: f32, y: f32| {
            let (x, y) = ((x - 24.0) / 8.0, (y - 22.0) / 8.0);
            3.0 * x.powi(4) - 2.0 * x * x * y * y + y.powi(4) + x * y.powi(3) - 4.0 * x.powi(3)
        };
        let img: Vec<f32> = (0..w * h)
            .map(|i| f((i % w) as f32, (i / w) as f32))
            .collect();
        let (cubic, quintic) = (
            bspline_coefficients(&img, w, h),
            bspline5_coefficients(&img, w, h),
        );
        let mut worst = [0.0f32; 2];
        for &(x, y) in &[
            (23.4f32, 21.7f32),
            (25.8, 19.35),
            (20.1, 24.9),
            (26.5, 23.5),
        ] {
            let e3 = sample(&params(w, h, INTERP_BSPLINE), &cubic, x, y) - f(x, y);
            let e5 = sample(&params(w, h, INTERP_BSPLINE5), &quintic, x, y) - f(x, y);
            worst = [worst[0].max(e3.abs()), worst[1].max(e5.abs())];
        }
        println!(
            "quartic: cubic spline {:.2e}, quintic {:.2e}",
            worst[0], worst[1]
        );
        assert!(worst[1] < 1e-4, "quintic {}", worst[1]);
        assert!(
            worst[0] > 20.0 * worst[1],
            "cubic {} vs quintic {}",
            worst[0],
            worst[1]
        );
    }

    #[test]
    fn quintic_weights_sum_to_one_and_sample_the_spline_at_the_knots() {
        let w = bspline5_weights(0.0);
        let knots = [1.0, 26.0, 66.0, 26.0, 1.0, 0.0].map(|x: f32| x / 120.0);
        for (a, b) in w.iter().zip(&knots) {
            assert!((a - b).abs() < 1e-7, "{w:?}");
        }
        for t in [0.1f32, 0.37, 0.5, 0.93] {
            let w = bspline5_weights(t);
            assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6, "{t}: {w:?}");
            // Symmetric: the weights at t are those at 1 − t reversed.
            let m = bspline5_weights(1.0 - t);
            for k in 0..6 {
                assert!((w[k] - m[5 - k]).abs() < 1e-6, "{t}: {w:?} vs {m:?}");
            }
        }
    }

    #[test]
    fn coefficients_interpolate_every_pixel_of_a_random_frame() {
        // Sizes that leave partial column strips and row groups; B-spline sampling at a pixel
        // is the 3×3 stencil [1 4 1]/6 ⊗ [1 4 1]/6 of the coefficients (mirror at the edges).
        let (w, h) = (150, 37);
        let img: Vec<f32> = (0..w * h)
            .map(|i| ((i * 2654435761usize) % 1000) as f32 / 4.0)
            .collect();
        for (c, k) in [
            (bspline_coefficients(&img, w, h), vec![1.0, 4.0, 1.0]),
            (
                bspline5_coefficients(&img, w, h),
                vec![1.0, 26.0, 66.0, 26.0, 1.0],
            ),
        ] {
            let sum: f64 = k.iter().sum();
            let k: Vec<f64> = k.iter().map(|x| x / sum).collect();
            check_stencil(&img, &c, w, h, &k);
        }
    }

    /// B-spline sampling at every pixel is the stencil k ⊗ k of the coefficients (mirrored at
    /// the edges), which must give the pixels back.
    fn check_stencil(img: &[f32], c: &[f32], w: usize, h: usize, k: &[f64]) {
        let half = (k.len() / 2) as i64;
        let at = |x: i64, y: i64| {
            let m = |k: i64, n: i64| {
                if k < 0 {
                    -k
                } else if k >= n {
                    2 * n - 2 - k
                } else {
                    k
                }
            };
            c[(m(y, h as i64) * w as i64 + m(x, w as i64)) as usize] as f64
        };
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let mut s = 0.0;
                for (b, kb) in k.iter().enumerate() {
                    for (a, ka) in k.iter().enumerate() {
                        s += kb * ka * at(x + a as i64 - half, y + b as i64 - half);
                    }
                }
                let e = img[y as usize * w + x as usize] as f64;
                assert!((s - e).abs() < 2e-3, "({x},{y}): {s} vs {e}");
            }
        }
    }

    #[test]
    fn the_row_wise_dispatch_equals_the_per_pixel_kernel() {
        let (w, h) = (40, 30);
        let img: Vec<f32> = (0..w * h)
            .map(|i| ((i * 7919) % 255) as f32 + 0.25 * (i % 13) as f32)
            .collect();
        let u: Vec<f32> = (0..12).map(|k| 0.7 * (k as f32 - 5.0)).collect();
        let v: Vec<f32> = (0..12).map(|k| 0.3 * (k as f32 % 4.0) - 0.9).collect();
        for interp in EVERY_INTERPOLATION {
            let p = DeformParams {
                grid_nx: 4,
                grid_ny: 3,
                grid_x0: 5.0,
                grid_y0: 4.0,
                grid_dx: 10.0,
                grid_dy: 11.0,
                factor: -0.5,
                ..params(w, h, interp)
            };
            let mut out = vec![0.0; w * h];
            run(&p, &img, &u, &v, &mut out);
            for y in 0..h {
                for x in 0..w {
                    let d = deform_pixel(&p, &img, &u, &v, x, y);
                    let o = out[y * w + x];
                    assert!(
                        (o - d).abs() <= 1e-4 * d.abs().max(1.0),
                        "{interp} ({x},{y}): {o} vs {d}"
                    );
                }
            }
        }
    }

    /// Row `y` pixel by pixel into `slow`, and (with AVX2) every block of it that can be done
    /// in registers, which must give the same bits; returns how many blocks were, and how
    /// many of those had lanes in two columns (relative to their pixels) or rows.
    fn row_both<const I: u32>(
        p: &DeformParams,
        data: &[f32],
        pu: &[f32],
        pv: &[f32],
        y: f32,
        slow: &mut [f32],
    ) -> (usize, [usize; 2]) {
        deform_pixels::<I>(p, data, pu, pv, y, 0, slow);
        let mut blocks = 0;
        let mut spread = [0; 2];
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            let mut fast = [0.0f32; 8];
            for x0 in (0..slow.len() - 7).step_by(8) {
                // SAFETY: AVX2 is present; `data` holds the whole frame.
                let done =
                    unsafe { avx2::block::<I>(p, data, &pu[x0..], &pv[x0..], x0, y, &mut fast) };
                if done {
                    blocks += 1;
                    assert_eq!(fast, slow[x0..x0 + 8], "interp {I}, row {y}, block at {x0}");
                    let (cols, rows): (Vec<i64>, Vec<i64>) = (x0..x0 + 8)
                        .map(|x| {
                            let sx = x as f32 + p.factor * pu[x];
                            let sy = y + p.factor * pv[x];
                            (split(sx).0 - x as i64, split(sy).0)
                        })
                        .unzip();
                    for (n, at) in spread.iter_mut().zip([cols, rows]) {
                        *n += at.iter().any(|&c| c != at[0]) as usize;
                    }
                }
            }
        }
        (blocks, spread)
    }

    /// The eight-pixel blocks give the bits of the pixel-by-pixel row, for a smooth predictor
    /// and a rougher one (a one-pixel wiggle between neighbouring vectors).
    #[test]
    fn the_vector_blocks_equal_the_scalar_row_to_the_bit() {
        let (w, h) = (203, 61);
        let img: Vec<f32> = (0..w * h)
            .map(|i| ((i * 2654435761usize) % 997) as f32 * 0.37)
            .collect();
        for (amplitude, rough) in [(3.2f32, false), (6.0, true)] {
            let (gnx, gny) = (14usize, 5usize);
            let u: Vec<f32> = (0..gnx * gny)
                .map(|k| {
                    let (i, j) = ((k % gnx) as f32, (k / gnx) as f32);
                    let wiggle = if rough { (k % 3) as f32 - 1.0 } else { 0.0 };
                    amplitude * (0.3 * i).sin() + 0.4 * j + wiggle
                })
                .collect();
            let v: Vec<f32> = u.iter().map(|x| -0.7 * x + 0.45).collect();
            for interp in EVERY_INTERPOLATION {
                let p = DeformParams {
                    width: w as u32,
                    height: h as u32,
                    grid_nx: gnx as u32,
                    grid_ny: gny as u32,
                    grid_x0: 7.0,
                    grid_y0: 6.0,
                    grid_dx: 15.0,
                    grid_dy: 12.0,
                    factor: 0.5,
                    interpolation: interp,
                    row0: 0,
                    rows: h as u32,
                    image_row0: 0,
                    image_rows: h as u32,
                    _pad: [0; 2],
                };
                let data = &prepared(&img, w, h, interp);
                let mut out = vec![0.0; w * h];
                run(&p, data, &u, &v, &mut out);
                // The same rows, pixel by pixel, from the per-row predictor of `run`.
                let mut slow = vec![0.0; w * h];
                let (mut blocks, mut spread) = (0, [0; 2]);
                let both = match interp {
                    INTERP_BILINEAR => row_both::<INTERP_BILINEAR>,
                    INTERP_BICUBIC => row_both::<INTERP_BICUBIC>,
                    INTERP_BSPLINE5 => row_both::<INTERP_BSPLINE5>,
                    _ => row_both::<INTERP_BSPLINE>,
                };
                for y in 0..h {
                    let (pu, pv): (Vec<f32>, Vec<f32>) = (0..w)
                        .map(|x| predictor_at(&p, &u, &v, x as f32, y as f32))
                        .unzip();
                    let (b, s) = both(&p, data, &pu, &pv, y as f32, &mut slow[y * w..][..w]);
                    blocks += b;
                    spread = [spread[0] + s[0], spread[1] + s[1]];
                }
                // `run` (its predictor interpolated by axis, so positions differ by rounding)
                // agrees to the rounding times this rough frame's gradients.
                let scale = data.iter().fold(0.0f32, |m, x| m.max(x.abs()));
                for (o, s) in out.iter().zip(&slow) {
                    assert!((o - s).abs() <= 1e-4 * scale, "{o} vs {s}");
                }
                let total = h * (w / 8);
                println!(
                    "interp {interp}, rough {rough}: {blocks} of {total} blocks in registers, \
                     {spread:?} of them over two columns / rows"
                );
                #[cfg(target_arch = "x86_64")]
                if std::arch::is_x86_feature_detected!("avx2") {
                    let least = if rough { total / 4 } else { total / 2 };
                    assert!(blocks > least, "only {blocks} of {total} blocks vectorised");
                    // Both the blocks whose lanes share a column (row) and the others are met.
                    for n in spread {
                        assert!(n > 0 && n < blocks, "{spread:?} of {blocks} blocks spread");
                    }
                }
            }
        }
    }

    #[test]
    fn predictor_is_bilinear_between_vectors_and_linear_beyond() {
        let p = DeformParams {
            grid_nx: 3,
            grid_ny: 2,
            grid_x0: 10.0,
            grid_y0: 20.0,
            grid_dx: 8.0,
            grid_dy: 4.0,
            ..params(64, 64, INTERP_BILINEAR)
        };
        // u = (x − 10) + (y − 20)/4 at the vectors: a plane, which bilinear interpolation
        // and linear extrapolation give back everywhere.
        let u = [0.0, 8.0, 16.0, 1.0, 9.0, 17.0];
        let v = [0.0; 6];
        let plane = |x: f32, y: f32| (x - 10.0) + (y - 20.0) / 4.0;
        for (x, y) in [
            (14.0, 22.0),
            (0.0, 0.0),
            (100.0, 100.0),
            (3.0, 23.0),
            (30.0, 63.0),
        ] {
            let got = predictor_at(&p, &u, &v, x, y).0;
            assert!((got - plane(x, y)).abs() < 1e-4, "({x}, {y}): {got}");
        }
        // One vector: the same value everywhere.
        let single = DeformParams {
            grid_nx: 1,
            grid_ny: 1,
            ..p
        };
        assert_eq!(
            predictor_at(&single, &[2.5], &[-1.0], 60.0, 3.0),
            (2.5, -1.0)
        );
    }

    /// A frame, a 5×4 predictor grid whose vertical displacement reaches ±9 px (more beyond
    /// the outermost vectors, where it is extrapolated), and the parameters of the frame.
    fn band_case(interp: u32) -> (Vec<f32>, Vec<f32>, Vec<f32>, DeformParams) {
        let (w, h) = (61, 83);
        let img: Vec<f32> = (0..w * h)
            .map(|i| ((i * 2654435761usize) % 997) as f32 / 7.0)
            .collect();
        let (nx, ny) = (5usize, 4usize);
        let u: Vec<f32> = (0..nx * ny).map(|k| 1.5 - (k % 3) as f32).collect();
        let v: Vec<f32> = (0..nx * ny)
            .map(|k| 9.0 * (((k * 7) % 5) as f32 / 2.0 - 1.0))
            .collect();
        let p = DeformParams::frame(w, h, (nx, ny), (6.0, 9.5), (12.0, 21.0), 0.8, interp);
        (prepared(&img, w, h, interp), u, v, p)
    }

    #[test]
    fn rows_read_holds_every_tap_of_the_band() {
        for interp in EVERY_INTERPOLATION {
            let (_, u, v, p) = band_case(interp);
            let (w, h) = (p.width as usize, p.height as usize);
            let (taps, before) = match interp {
                INTERP_BILINEAR => (2, 0),
                INTERP_BSPLINE5 => (6, 2),
                _ => (4, 1),
            };
            for (row0, rows) in [(0, h), (0, 7), (20, 1), (31, 17), (70, 13)] {
                let band = p.band(row0..row0 + rows, 0..0);
                let reads = rows_read(&band, &u, &v);
                // Every pixel's taps, after clamping, by brute force.
                for y in row0..row0 + rows {
                    for x in 0..w {
                        let (_, dv) = predictor_at(&p, &u, &v, x as f32, y as f32);
                        let j = (y as f32 + p.factor * dv).floor() as i64;
                        for b in 0..taps {
                            let r = (j - before + b).clamp(0, h as i64 - 1) as usize;
                            assert!(reads.contains(&r), "{interp} {row0}+{rows}: {r} {reads:?}");
                        }
                    }
                }
                assert!(
                    reads.len() < h || rows == h,
                    "{interp} {row0}+{rows}: {reads:?}"
                );
            }
        }
    }

    #[test]
    fn a_reused_buffer_of_any_length_and_content_gives_the_fresh_frame_to_the_bit() {
        for interp in EVERY_INTERPOLATION {
            let (data, u, v, p) = band_case(interp);
            let n = p.width as usize * p.height as usize;
            let fresh = run_checked(&p, &data, &u, &v, Vec::new()).unwrap();
            for len in [n / 3, n, 2 * n] {
                let stale = vec![f32::NAN; len];
                let again = run_checked(&p, &data, &u, &v, stale).unwrap();
                assert_eq!(again.len(), n);
                assert!(
                    again
                        .iter()
                        .zip(&fresh)
                        .all(|(a, b)| a.to_bits() == b.to_bits()),
                    "interpolation {interp}, buffer of {len}"
                );
            }
        }
    }

    #[test]
    fn bands_equal_the_whole_frame_to_the_bit() {
        for interp in EVERY_INTERPOLATION {
            let (data, u, v, p) = band_case(interp);
            let (w, h) = (p.width as usize, p.height as usize);
            let whole = run_checked(&p, &data, &u, &v, Vec::new()).unwrap();
            let mut banded = Vec::new();
            for (row0, rows) in [(0, 9), (9, 30), (39, 1), (40, 43)] {
                let band = p.band(row0..row0 + rows, 0..0);
                let reads = rows_read(&band, &u, &v);
                let band = p.band(row0..row0 + rows, reads.clone());
                let image = &data[reads.start * w..reads.end * w];
                banded.extend(run_checked(&band, image, &u, &v, Vec::new()).unwrap());
            }
            assert_eq!(banded.len(), w * h);
            assert!(banded == whole, "interpolation {interp}");
        }
        // A band whose image buffer does not lie inside the frame is refused.
        let (data, u, v, p) = band_case(INTERP_BILINEAR);
        let w = p.width as usize;
        let bad = p.band(0..4, 80..90);
        assert!(run_checked(&bad, &data[..10 * w], &u, &v, Vec::new()).is_err());
    }
}
