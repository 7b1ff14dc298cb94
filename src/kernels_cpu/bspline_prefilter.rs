//! Twin of `shaders/bspline_prefilter.wgsl`: the recursive B-spline prefilter (Unser 1999;
//! mirror boundaries) along one axis of a frame, in place, so that cubic or quintic B-spline
//! sampling of the deformation interpolates the pixels. The filter is separable: columns, then
//! rows, give the coefficients ([`bspline_coefficients`], [`bspline5_coefficients`]). One
//! invocation per line (a column or a row): the gain of all poles, then per pole a causal
//! pass started from a truncated mirror sum and an anticausal pass.
//!
//! Bindings: 0 `params` (uniform [`PrefilterParams`]), 1 `data` (storage f32, width × height,
//! read and written).

use bytemuck::{Pod, Zeroable};
use rayon::prelude::*;

/// Lines are the frame's columns (signal position k in row k) or its rows.
pub const AXIS_COLUMNS: u32 = 0;
pub const AXIS_ROWS: u32 = 1;

/// Poles of the cubic and quintic B-spline prefilters (Unser 1999).
const CUBIC_POLES: [f64; 1] = [-0.267_949_192_431_122_7];
const QUINTIC_POLES: [f64; 2] = [-0.430_575_347_099_973_8, -0.043_096_288_203_264_65];

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PrefilterParams {
    pub width: u32,
    pub height: u32,
    pub axis: u32,
    pub n_poles: u32,
    /// The product of every pole's gain (1 − z)(1 − 1/z).
    pub gain: f32,
    pub poles: [f32; 2],
    /// Terms of each pole's causal initialisation: the mirror sum stops where |z|ᵏ < 1e-7 (or
    /// at the line's end).
    pub reach: [u32; 2],
    pub _pad: [u32; 3],
}

impl PrefilterParams {
    /// The prefilter of the cubic (`degree` 3) or quintic (5) B-spline along `axis` of a
    /// `width × height` frame.
    pub fn new(width: usize, height: usize, axis: u32, degree: u32) -> Self {
        let poles: &[f64] = if degree == 5 {
            &QUINTIC_POLES
        } else {
            &CUBIC_POLES
        };
        let gain: f64 = poles.iter().map(|z| (1.0 - z) * (1.0 - 1.0 / z)).product();
        let mut p = PrefilterParams {
            width: width as u32,
            height: height as u32,
            axis,
            n_poles: poles.len() as u32,
            gain: gain as f32,
            ..Default::default()
        };
        for (k, &z) in poles.iter().enumerate() {
            p.poles[k] = z as f32;
            p.reach[k] = ((1e-7f64).ln() / z.abs().ln()).ceil() as u32;
        }
        p
    }

    /// (line length, number of lines).
    pub fn lines(&self) -> (usize, usize) {
        let (w, h) = (self.width as usize, self.height as usize);
        if self.axis == AXIS_ROWS {
            (w, h)
        } else {
            (h, w)
        }
    }
}

/// Columns per strip and rows per group of the parallel loops.
const STRIP: usize = 64;
const GROUP: usize = 8;

/// The whole dispatch: every line of `data` along `p.axis` filtered in place (columns as
/// strips of contiguous columns in parallel, rows in groups gathered column by column into the
/// same layout, so that both share [`poles`]). The copies into that layout apply the gain: the
/// same product per sample as the kernel's own gain step, one pass over the lines fewer.
pub fn run(p: &PrefilterParams, data: &mut [f32]) {
    let (w, h) = (p.width as usize, p.height as usize);
    assert_eq!(data.len(), w * h, "prefilter buffer of the wrong size");
    if w == 0 || h == 0 {
        return;
    }
    if p.axis == AXIS_ROWS {
        let frame = data.to_vec();
        rows_from_strips(p, &[frame], data);
    } else {
        for (s, strip) in column_strips(p, data).iter().enumerate() {
            let x0 = s * STRIP;
            let sw = strip.len() / h;
            for (row, src) in data.chunks_exact_mut(w).zip(strip.chunks_exact(sw)) {
                row[x0..x0 + sw].copy_from_slice(src);
            }
        }
    }
}

/// Cubic B-spline coefficients of an image, so that B-spline sampling interpolates the pixels
/// exactly: [`run`] along the columns, then the rows (the rows read the column pass's strips
/// directly).
pub fn bspline_coefficients(image: &[f32], width: usize, height: usize) -> Vec<f32> {
    coefficients(image, width, height, 3)
}

/// Quintic B-spline coefficients of an image (the same prefilter with the two quintic poles).
pub fn bspline5_coefficients(image: &[f32], width: usize, height: usize) -> Vec<f32> {
    coefficients(image, width, height, 5)
}

fn coefficients(image: &[f32], width: usize, height: usize, degree: u32) -> Vec<f32> {
    let mut c = vec![0.0f32; width * height];
    if width == 0 || height == 0 {
        return c;
    }
    let strips = column_strips(
        &PrefilterParams::new(width, height, AXIS_COLUMNS, degree),
        image,
    );
    let rows = PrefilterParams::new(width, height, AXIS_ROWS, degree);
    rows_from_strips(&rows, &strips, &mut c);
    c
}

/// The column pass, strip by strip in parallel, into strip-major buffers (height × strip
/// width), times the gain.
fn column_strips(p: &PrefilterParams, image: &[f32]) -> Vec<Vec<f32>> {
    let (width, height) = (p.width as usize, p.height as usize);
    let gain = copy_gain(p, height);
    (0..width.div_ceil(STRIP))
        .into_par_iter()
        .map(|s| {
            let (x0, x1) = (s * STRIP, ((s + 1) * STRIP).min(width));
            let lanes = x1 - x0;
            let mut buf = Vec::with_capacity(lanes * height);
            for row in image.chunks_exact(width) {
                buf.extend(row[x0..x1].iter().map(|&v| v * gain));
            }
            poles(&mut buf, lanes, p);
            buf
        })
        .collect()
}

/// The gain a copy into lines of length `n` applies for the filter: 1 for lines too short to
/// be filtered, which keep their values (as in the kernel).
fn copy_gain(p: &PrefilterParams, n: usize) -> f32 {
    if n >= 2 {
        p.gain
    } else {
        1.0
    }
}

/// The row pass of the frame held as column strips `strips` (consecutive, the first `STRIP`
/// columns wide unless there is one), a group of rows at a time: gather (transposed, times
/// the gain), filter, scatter into `out`.
fn rows_from_strips(p: &PrefilterParams, strips: &[Vec<f32>], out: &mut [f32]) {
    let (width, height) = (p.width as usize, p.height as usize);
    let gain = copy_gain(p, width);
    out.par_chunks_mut(width * GROUP)
        .enumerate()
        .for_each_init(Vec::new, |buf, (g, rows)| {
            let lanes = rows.len() / width;
            // Every element is written below: a thread's buffer serves all its groups.
            buf.resize(width * lanes, 0.0);
            for (s, strip) in strips.iter().enumerate() {
                let sw = strip.len() / height;
                for r in 0..lanes {
                    let src = &strip[(g * GROUP + r) * sw..][..sw];
                    for (k, &v) in src.iter().enumerate() {
                        buf[(s * STRIP + k) * lanes + r] = v * gain;
                    }
                }
            }
            poles(buf, lanes, p);
            for (r, row) in rows.chunks_exact_mut(width).enumerate() {
                for (x, o) in row.iter_mut().enumerate() {
                    *o = buf[x * lanes + r];
                }
            }
        });
}

/// The prefilter after its gain along the slow axis of `buf` (lines of `lanes` independent
/// signals, signal position k at `buf[k·lanes..(k+1)·lanes]`): per pole, the causal and
/// anticausal passes of one invocation for each lane, in the kernel's order.
fn poles(buf: &mut [f32], lanes: usize, p: &PrefilterParams) {
    let n = buf.len() / lanes;
    if n < 2 {
        return;
    }
    for (&z, &reach) in p.poles.iter().zip(&p.reach).take(p.n_poles as usize) {
        // Causal initialisation with a truncated mirror sum.
        let horizon = n.min(reach as usize);
        let (first, rest) = buf.split_at_mut(lanes);
        let mut zn = z;
        for line in rest.chunks_exact(lanes).take(horizon - 1) {
            for (f, &v) in first.iter_mut().zip(line) {
                *f += zn * v;
            }
            zn *= z;
        }
        for k in 1..n {
            let (done, todo) = buf.split_at_mut(k * lanes);
            let prev = &done[(k - 1) * lanes..];
            for (c, &p) in todo[..lanes].iter_mut().zip(prev) {
                *c += z * p;
            }
        }
        let edge = z / (z * z - 1.0);
        let (head, last) = buf.split_at_mut((n - 1) * lanes);
        for (l, &p) in last.iter_mut().zip(&head[(n - 2) * lanes..]) {
            *l = edge * (z * p + *l);
        }
        for k in (0..n - 1).rev() {
            let (todo, done) = buf.split_at_mut((k + 1) * lanes);
            let next = &done[..lanes];
            for (c, &q) in todo[k * lanes..].iter_mut().zip(next) {
                *c = z * (q - *c);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_passes_of_the_dispatch_equal_the_coefficients_to_the_bit() {
        // Sizes that leave a partial strip and a partial group of rows, and lines too short
        // to filter (the coefficients apply the gain while copying, the dispatch in its pass).
        for (w, h) in [(150, 37), (1, 37), (150, 1), (1, 1)] {
            let img: Vec<f32> = (0..w * h)
                .map(|i| ((i * 2654435761usize) % 1000) as f32 / 4.0)
                .collect();
            for degree in [3, 5] {
                let mut c = img.clone();
                run(&PrefilterParams::new(w, h, AXIS_COLUMNS, degree), &mut c);
                run(&PrefilterParams::new(w, h, AXIS_ROWS, degree), &mut c);
                let fused = coefficients(&img, w, h, degree);
                assert!(
                    c.iter()
                        .zip(&fused)
                        .all(|(a, b)| a.to_bits() == b.to_bits()),
                    "{w}×{h}, degree {degree}"
                );
            }
        }
    }

    #[test]
    fn params_hold_the_poles_gain_and_reach() {
        let p = PrefilterParams::new(10, 20, AXIS_ROWS, 3);
        assert_eq!((p.n_poles, p.lines()), (1, (10, 20)));
        // √3 − 2: gain 6, |z|ᵏ < 1e-7 from k = 13.
        assert!((p.gain - 6.0).abs() < 1e-5 && p.reach[0] == 13, "{p:?}");
        let q = PrefilterParams::new(10, 20, AXIS_COLUMNS, 5);
        assert_eq!((q.n_poles, q.lines()), (2, (20, 10)));
        assert!((q.gain - 120.0).abs() < 1e-3, "{q:?}");
    }
}
