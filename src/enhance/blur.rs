//! The separable Gaussian blur with replicated edges that the background, high-pass and
//! local-normalisation steps share (and the `enhance_blur` kernel's twin reproduces).
//!
//! The frame is blurred tile by tile: a tile's row pass (over the rows its column pass needs)
//! stays in a buffer the size of a core's cache, and the step's arithmetic on the input and
//! on the result is done on the way in and out. Each step then reads its frame once and
//! writes its result once, instead of streaming a full-size intermediate through memory
//! between passes; the sums are those of the plain two passes, in the same order.

use super::convolve;
use super::Background;
use crate::image::Image;
use rayon::prelude::*;

/// Output rows of a tile: tall, so that the rows its row pass adds above and below (the
/// kernel's radius each side) are a small part of its work.
const TILE_ROWS: usize = 128;
/// Output columns of a tile: with its rows' row pass, a few hundred kB.
const TILE_COLUMNS: usize = 256;

/// Image minus its Gaussian blur, clipped at zero (particles are brighter than the background).
pub fn subtract_background(img: &mut Image, bg: &Background) {
    *img = blur_map(img, bg, |v| v, |v, b| (v - b).max(0.0));
}

/// Gaussian blur of σ px with a kernel reaching 3σ each side.
pub fn gaussian(img: &Image, sigma: f64) -> Image {
    gaussian_blur(img, &gaussian_of(sigma))
}

/// Separable Gaussian blur with edge pixels replicated.
pub fn gaussian_blur(img: &Image, bg: &Background) -> Image {
    blur_map(img, bg, |v| v, |_, b| b)
}

/// The blur of [`gaussian`]: σ px, the kernel reaching 3σ each side.
pub fn gaussian_of(sigma: f64) -> Background {
    Background {
        window: 2 * (3.0 * sigma).ceil() as usize,
        sigma,
    }
}

/// Normalised Gaussian weights for offsets −r … r, r = window / 2.
pub fn gaussian_kernel(bg: &Background) -> Vec<f32> {
    let r = (bg.window / 2) as i64;
    let w: Vec<f64> = (-r..=r)
        .map(|k| (-(k as f64).powi(2) / (2.0 * bg.sigma * bg.sigma)).exp())
        .collect();
    let sum: f64 = w.iter().sum();
    w.iter().map(|&x| (x / sum) as f32).collect()
}

/// out = post(v, G·pre(I)) at each pixel, v its value in `img`: the Gaussian `bg` of the
/// image mapped by `pre`, edges replicated, combined with the input by `post`.
pub fn blur_map(
    img: &Image,
    bg: &Background,
    pre: impl Fn(f32) -> f32 + Sync,
    post: impl Fn(f32, f32) -> f32 + Sync,
) -> Image {
    let mut out = Image::zeros(img.width, img.height);
    blur_map_into(img, bg, pre, post, &mut out);
    out
}

/// [`blur_map`] into `out`, a frame of `img`'s size whose values are overwritten: a step that
/// has a frame-sized buffer to spare saves the page faults of a new one (200 MB at 50 Mpixel).
pub fn blur_map_into(
    img: &Image,
    bg: &Background,
    pre: impl Fn(f32) -> f32 + Sync,
    post: impl Fn(f32, f32) -> f32 + Sync,
    out: &mut Image,
) {
    assert_eq!((out.width, out.height), (img.width, img.height));
    let kernel = gaussian_kernel(bg);
    let r = kernel.len() / 2;
    let (w, h) = (img.width, img.height);
    if out.data.is_empty() {
        return;
    }
    let tile_rows = TILE_ROWS.min(h);
    let tile_columns = TILE_COLUMNS.min(w);
    out.data
        .par_chunks_mut(tile_rows * w)
        .enumerate()
        .for_each_init(
            || Scratch {
                padded: vec![0.0; tile_columns + 2 * r],
                rows: vec![0.0; (tile_rows + 2 * r) * tile_columns],
                tile: vec![0.0; tile_rows * tile_columns],
            },
            |scratch, (band, dst)| {
                let y0 = band * tile_rows;
                let y1 = y0 + dst.len() / w;
                // Frame rows s0 ..= s1 are the rows the band's column pass reads.
                let (s0, s1) = (y0.saturating_sub(r), (y1 + r - 1).min(h - 1));
                for x0 in (0..w).step_by(tile_columns) {
                    let x1 = (x0 + tile_columns).min(w);
                    let cols = x1 - x0;
                    let padded = &mut scratch.padded[..cols + 2 * r];
                    for (j, s) in (s0..=s1).enumerate() {
                        let src = img.row(s);
                        for (i, p) in padded.iter_mut().enumerate() {
                            let x = (x0 + i).saturating_sub(r).min(w - 1);
                            *p = pre(src[x]);
                        }
                        convolve::row(&kernel, padded, &mut scratch.rows[j * cols..(j + 1) * cols]);
                    }
                    let rows = &scratch.rows[..(s1 - s0 + 1) * cols];
                    let tile = &mut scratch.tile[..(y1 - y0) * cols];
                    convolve::columns(&kernel, rows, cols, s1 - s0 + 1, y0 - s0, tile);
                    for (dy, blurred) in tile.chunks(cols).enumerate() {
                        let row = (y0 + dy) * w;
                        let d = &mut dst[dy * w + x0..dy * w + x1];
                        let v = &img.data[row + x0..row + x1];
                        for ((d, &b), &v) in d.iter_mut().zip(blurred).zip(v) {
                            *d = post(v, b);
                        }
                    }
                }
            },
        );
}

/// A thread's buffers for one tile: a padded input row, the row pass, the column pass.
struct Scratch {
    padded: Vec<f32>,
    rows: Vec<f32>,
    tile: Vec<f32>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The blur against the 2-D sum written out in f64 with clamped coordinates, on frames
    /// wider than the vector strips and shorter than the kernel (both edges replicate at once).
    #[test]
    fn blur_equals_the_direct_sum_with_replicated_edges() {
        for (w, h, sigma) in [(150, 40, 10.0), (9, 200, 3.0), (67, 67, 1.5)] {
            let data: Vec<f32> = (0..w * h)
                .map(|i| ((i * 2_654_435_761usize) % 1021) as f32 + (i / w) as f32)
                .collect();
            let img = Image::from_vec(w, h, data.clone()).unwrap();
            let bg = gaussian_of(sigma);
            let got = gaussian_blur(&img, &bg);
            let r = (bg.window / 2) as i64;
            let g: Vec<f64> = (-r..=r)
                .map(|k| (-(k * k) as f64 / (2.0 * sigma * sigma)).exp())
                .collect();
            let total: f64 = g.iter().sum();
            let (lo, hi) = img.min_max();
            for y in 0..h as i64 {
                for x in 0..w as i64 {
                    let mut s = 0.0;
                    for dy in -r..=r {
                        let sy = (y + dy).clamp(0, h as i64 - 1) as usize;
                        for dx in -r..=r {
                            let sx = (x + dx).clamp(0, w as i64 - 1) as usize;
                            s += g[(dy + r) as usize]
                                * g[(dx + r) as usize]
                                * data[sy * w + sx] as f64;
                        }
                    }
                    let expected = s / (total * total);
                    let v = got.get(x as usize, y as usize) as f64;
                    assert!(
                        (v - expected).abs() <= 1e-5 * (hi - lo) as f64,
                        "{w}×{h}, σ {sigma}, ({x}, {y}): {v} vs {expected}"
                    );
                }
            }
        }
    }
}
