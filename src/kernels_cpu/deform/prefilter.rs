//! B-spline prefilters: the coefficients that make cubic and quintic B-spline sampling of the
//! deformation interpolate the pixels (Unser 1999).

use rayon::prelude::*;

/// Poles of the cubic and quintic B-spline prefilters (Unser 1999).
const CUBIC_POLES: [f64; 1] = [-0.267_949_192_431_122_7];
const QUINTIC_POLES: [f64; 2] = [-0.430_575_347_099_973_8, -0.043_096_288_203_264_65];

/// Cubic B-spline coefficients of an image (Unser's recursive prefilter, pole √3 − 2, mirror
/// boundaries), so that B-spline sampling interpolates the pixels exactly.
pub fn bspline_coefficients(image: &[f32], width: usize, height: usize) -> Vec<f32> {
    spline_coefficients(image, width, height, &CUBIC_POLES)
}

/// Quintic B-spline coefficients of an image (the same prefilter with the two quintic poles).
pub fn bspline5_coefficients(image: &[f32], width: usize, height: usize) -> Vec<f32> {
    spline_coefficients(image, width, height, &QUINTIC_POLES)
}

/// B-spline coefficients for the prefilter `poles`.
///
/// The filter is separable, so columns and rows are filtered in either order. Columns: strips
/// of contiguous columns in parallel, each filtered row after row (one vectorisable update of
/// the strip per row). Rows: groups of rows in parallel, each group gathered column by column
/// into the same strip layout, so that both directions share [`prefilter_strip`].
fn spline_coefficients(image: &[f32], width: usize, height: usize, poles: &[f64]) -> Vec<f32> {
    const STRIP: usize = 64;
    const GROUP: usize = 8;
    let mut c = vec![0.0f32; width * height];
    if width == 0 || height == 0 {
        return c;
    }
    // Columns, strip by strip, into strip-major buffers (height × strip width).
    let strips: Vec<Vec<f32>> = (0..width.div_ceil(STRIP))
        .into_par_iter()
        .map(|s| {
            let (x0, x1) = (s * STRIP, ((s + 1) * STRIP).min(width));
            let lanes = x1 - x0;
            let mut buf = Vec::with_capacity(lanes * height);
            for row in image.chunks_exact(width) {
                buf.extend_from_slice(&row[x0..x1]);
            }
            prefilter_strip(&mut buf, lanes, poles);
            buf
        })
        .collect();
    // Rows, a group at a time: gather from the strips (transposed), filter, scatter back.
    c.par_chunks_mut(width * GROUP)
        .enumerate()
        .for_each(|(g, rows)| {
            let lanes = rows.len() / width;
            let mut buf = vec![0.0f32; width * lanes];
            for (s, strip) in strips.iter().enumerate() {
                let sw = strip.len() / height;
                for r in 0..lanes {
                    let src = &strip[(g * GROUP + r) * sw..][..sw];
                    for (k, &v) in src.iter().enumerate() {
                        buf[(s * STRIP + k) * lanes + r] = v;
                    }
                }
            }
            prefilter_strip(&mut buf, lanes, poles);
            for (r, row) in rows.chunks_exact_mut(width).enumerate() {
                for (x, o) in row.iter_mut().enumerate() {
                    *o = buf[x * lanes + r];
                }
            }
        });
    c
}

/// The recursive prefilter along the slow axis of `buf` (lines of `lanes` independent signals,
/// signal position k at `buf[k·lanes..(k+1)·lanes]`): the gain of all poles, then a causal and
/// an anticausal pass per pole.
fn prefilter_strip(buf: &mut [f32], lanes: usize, poles: &[f64]) {
    let n = buf.len() / lanes;
    if n < 2 {
        return;
    }
    let gain: f64 = poles.iter().map(|z| (1.0 - z) * (1.0 - 1.0 / z)).product();
    let gain = gain as f32;
    for v in buf.iter_mut() {
        *v *= gain;
    }
    for &z64 in poles {
        let z = z64 as f32;
        // Causal initialisation with a truncated mirror sum.
        let horizon = n.min(((1e-7f64).ln() / z64.abs().ln()).ceil() as usize);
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
