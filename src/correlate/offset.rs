//! Discrete window offset: integer shifts of frame B's windows from a first estimate, so that the
//! second pass sees the same particles in both windows (Westerweel, Dabiri & Gharib 1997).

use crate::field::{Status, VectorField};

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
            let (c0, r0) = g.window_origin(k);
            let clamp = |d: f32, start: usize, window: usize, size: usize| {
                (d.round() as i64).clamp(-(start as i64), (size - window - start) as i64) as i32
            };
            out[k] = [
                clamp(median(&mut us), c0, g.window_x, g.image_width),
                clamp(median(&mut vs), r0, g.window_y, g.image_height),
            ];
        }
    }
    out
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
