//! Discrete window offset: integer shifts of frame B's windows from a first estimate, so that the
//! second pass sees the same particles in both windows (Westerweel, Dabiri & Gharib 1997).

use crate::field::{Status, VectorField};
use crate::grid::Grid;

/// Per-window shifts from `first`: the 3×3 median of the valid neighbours (robust to an outlier),
/// rounded, and clamped so that the shifted window stays inside the frame. Windows with no
/// valid neighbour keep zero.
pub fn integer_offsets(first: &VectorField) -> Vec<[i32; 2]> {
    let g = &first.grid;
    let mut out = vec![[0i32; 2]; g.len()];
    let mut us = Vec::with_capacity(9);
    let mut vs = Vec::with_capacity(9);
    for iy in 0..g.ny {
        for ix in 0..g.nx {
            us.clear();
            vs.clear();
            for jy in iy.saturating_sub(1)..(iy + 2).min(g.ny) {
                for jx in ix.saturating_sub(1)..(ix + 2).min(g.nx) {
                    let k = first.index(jx, jy);
                    if first.status[k] == Status::Valid {
                        us.push(first.u[k]);
                        vs.push(first.v[k]);
                    }
                }
            }
            if us.is_empty() {
                continue;
            }
            let k = first.index(ix, iy);
            out[k] = [
                median(&mut us).round() as i32,
                median(&mut vs).round() as i32,
            ];
        }
    }
    clamp_offsets(g, out)
}

/// The fraction of the window beyond which a displacement is offset by
/// [`offsets_where_large`]: about where the pairs lost from a window start to decide the
/// error of a single pass.
pub const LARGE_FRACTION: f64 = 0.1;

/// [`integer_offsets`], kept only where the offset is longer than [`LARGE_FRACTION`] of the
/// window's smaller side (zero elsewhere).
pub fn offsets_where_large(first: &VectorField) -> Vec<[i32; 2]> {
    let g = &first.grid;
    let limit = LARGE_FRACTION * g.window_x.min(g.window_y) as f64;
    integer_offsets(first)
        .into_iter()
        .map(|o| {
            if (o[0] as f64).hypot(o[1] as f64) > limit {
                o
            } else {
                [0, 0]
            }
        })
        .collect()
}

/// Clamps each window's offset so that frame B's shifted window stays inside the frame.
pub fn clamp_offsets(g: &Grid, offsets: impl IntoIterator<Item = [i32; 2]>) -> Vec<[i32; 2]> {
    offsets
        .into_iter()
        .enumerate()
        .map(|(k, o)| {
            let (c0, r0) = g.window_origin(k);
            let clamp = |d: i32, start: usize, window: usize, size: usize| {
                (d as i64).clamp(-(start as i64), (size - window - start) as i64) as i32
            };
            [
                clamp(o[0], c0, g.window_x, g.image_width),
                clamp(o[1], r0, g.window_y, g.image_height),
            ]
        })
        .collect()
}

fn median(values: &mut [f32]) -> f32 {
    values.sort_by(f32::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}
