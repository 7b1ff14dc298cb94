//! The grey model view at figure size: area averaging (each output pixel is the mean of the
//! source area it covers, fractional pixels weighted by their overlap), one output row at a
//! time, so a 50-Mpixel frame never becomes a full-resolution canvas; then a contrast stretch.

use crate::image::Image;
use rayon::prelude::*;

/// Share of the averaged pixels clipped at each end by the automatic grey stretch.
pub const GREY_CLIP: f64 = 0.005;

/// For each output cell along one axis: the first source index and the overlap weights of
/// the source pixels it covers (pixel j covers [j, j + 1), output cell X covers
/// [X·n/m, (X + 1)·n/m)).
fn coverage(n: usize, m: usize) -> Vec<(usize, Vec<f64>)> {
    let scale = n as f64 / m as f64;
    (0..m)
        .map(|x| {
            let (a, b) = (x as f64 * scale, (x + 1) as f64 * scale);
            let first = a.floor() as usize;
            let last = (b.ceil() as usize).min(n);
            let weights = (first..last.max(first + 1))
                .map(|j| (b.min(j as f64 + 1.0) - a.max(j as f64)).max(0.0))
                .collect();
            (first, weights)
        })
        .collect()
}

/// `img` averaged down (or up) to `width × height`, values in the image's native scale.
pub fn area_average(img: &Image, width: usize, height: usize) -> Vec<f32> {
    let cols = coverage(img.width, width);
    let rows = coverage(img.height, height);
    let mut out = vec![0.0f32; width * height];
    out.par_chunks_mut(width)
        .zip(rows.par_iter())
        .for_each(|(line, (first_row, row_weights))| {
            let mut acc = vec![0.0f64; width];
            for (di, wy) in row_weights.iter().enumerate() {
                let src = img.row(first_row + di);
                for (a, (first_col, col_weights)) in acc.iter_mut().zip(&cols) {
                    let s: f64 = col_weights
                        .iter()
                        .zip(&src[*first_col..])
                        .map(|(w, p)| w * f64::from(*p))
                        .sum();
                    *a += wy * s;
                }
            }
            let area = (img.width as f64 / width as f64) * (img.height as f64 / height as f64);
            for (o, a) in line.iter_mut().zip(acc) {
                *o = (a / area) as f32;
            }
        });
    out
}

/// The grey stretch: the [`GREY_CLIP`] quantiles of the averaged view, or its min and max when
/// those coincide.
pub fn auto_range(values: &[f32]) -> (f32, f32) {
    let mut v: Vec<f32> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (0.0, 1.0);
    }
    v.sort_unstable_by(f32::total_cmp);
    let n = v.len();
    let rank = |p: f64| ((p * n as f64).ceil() as usize).clamp(1, n) - 1;
    let (lo, hi) = (v[rank(GREY_CLIP)], v[rank(1.0 - GREY_CLIP)]);
    if hi > lo {
        (lo, hi)
    } else if v[n - 1] > v[0] {
        (v[0], v[n - 1])
    } else {
        (v[0] - 0.5, v[0] + 0.5)
    }
}

/// Grey level in [0, 1] of an averaged value under the stretch `lo..hi`.
#[inline]
pub fn grey(value: f32, (lo, hi): (f32, f32)) -> f64 {
    (f64::from(value - lo) / f64::from(hi - lo)).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn averaging_is_the_mean_over_covered_area() {
        let img = Image::from_vec(6, 4, (0..24).map(|i| i as f32).collect()).unwrap();
        // 2×2 blocks: the mean of each block.
        let out = area_average(&img, 3, 2);
        assert_eq!(out, vec![3.5, 5.5, 7.5, 15.5, 17.5, 19.5]);
        // 6 → 4 columns: cell 1 covers [1.5, 3): half of column 1 and all of column 2.
        let out = area_average(&img, 4, 4);
        let want = (0.5 * 1.0 + 2.0) / 1.5;
        assert!((out[1] - want).abs() < 1e-6, "{}", out[1]);
        // Linear ramps average to the value at the cell centre.
        let ramp = Image::from_vec(9, 3, (0..27).map(|i| (i % 9) as f32 * 2.0).collect()).unwrap();
        let out = area_average(&ramp, 3, 1);
        assert_eq!(out, vec![2.0, 8.0, 14.0]);
    }

    #[test]
    fn stretch_clips_and_handles_flat_views() {
        let v: Vec<f32> = (0..1000).map(|i| i as f32).collect();
        assert_eq!(auto_range(&v), (4.0, 994.0));
        assert_eq!(grey(4.0, (4.0, 994.0)), 0.0);
        assert_eq!(grey(2000.0, (4.0, 994.0)), 1.0);
        let (lo, hi) = auto_range(&[3.0; 5]);
        assert!(lo < 3.0 && hi > 3.0);
    }
}
