//! Contrast-limited adaptive histogram equalisation (Zuiderveld 1994) with PIVlab's parameters:
//! tiles of about `tile` px (round(size / tile) tiles per axis, as PIVlab asks MATLAB's
//! `adapthisteq` for) and the clip limit as a fraction in MATLAB's convention.
//!
//! - Bit depth: at most 256 bins span the frame's own range [lo, hi], each a whole number of
//!   grey levels for integer frames (one level a bin for 8-bit frames). Inside a bin the
//!   mapping follows the cumulative histogram linearly, level by level, instead of stepping,
//!   so a 16-bit frame keeps its 65 536 levels: two different inputs in the same bin map to
//!   different outputs. The result is in [lo, hi].
//! - Clip: a tile of N pixels clips each bin at ceil(N/256) + round(clip·(N − ceil(N/256)))
//!   counts (`adapthisteq` with its 256 bins), and spreads the excess evenly over the bins. OpenCV's
//!   `clipLimit` is the same limit in units of the mean bin count N/256:
//!   clipLimit_OpenCV ≈ 1 + clip·255 (0.01 → 3.55).
//! - Between tile centres the four neighbouring mappings are blended bilinearly; beyond the
//!   outermost centres the nearest tile's mapping holds.

use crate::image::Image;
use rayon::prelude::*;

pub const BINS: usize = 256;

pub fn apply(img: &mut Image, tile: usize, clip: f64) {
    let (lo, hi) = img.min_max();
    if hi <= lo || img.data.is_empty() {
        return;
    }
    let levels = Levels::of(img, lo, hi);
    let tx = Tiles::new(img.width, tile);
    let ty = Tiles::new(img.height, tile);
    let cdfs: Vec<Vec<f64>> = (0..ty.count * tx.count)
        .into_par_iter()
        .map(|k| {
            tile_cdf(
                img,
                &levels,
                tx.span(k % tx.count),
                ty.span(k / tx.count),
                clip,
            )
        })
        .collect();
    let w = img.width;
    let columns: Vec<(usize, usize, f64)> = (0..w).map(|x| tx.blend(x)).collect();
    img.data.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let (y0, y1, fy) = ty.blend(y);
        for (v, &(x0, x1, fx)) in row.iter_mut().zip(&columns) {
            let pos = levels.position(*v);
            let at = |i: usize, j: usize| eval(&cdfs[i * tx.count + j], pos);
            let top = at(y0, x0) * (1.0 - fx) + at(y0, x1) * fx;
            let bottom = at(y1, x0) * (1.0 - fx) + at(y1, x1) * fx;
            let f = top * (1.0 - fy) + bottom * fy;
            *v = (lo as f64 + (hi - lo) as f64 * f) as f32;
        }
    });
}

/// Where grey levels fall among the bins. For an integer frame a bin holds a whole number of
/// grey levels (ceil(levels / 256)), so an 8-bit frame has one level a bin; otherwise the 256
/// bins split [lo, hi] evenly.
struct Levels {
    lo: f64,
    width: f64,
    bins: usize,
    /// One grey level for integer frames, 0 otherwise.
    quantum: f64,
}

impl Levels {
    fn of(img: &Image, lo: f32, hi: f32) -> Levels {
        Levels::new(lo, hi, img.data.par_iter().all(|v| v.fract() == 0.0))
    }

    fn new(lo: f32, hi: f32, integer: bool) -> Levels {
        let range = (hi - lo) as f64;
        if integer {
            let levels = range + 1.0;
            let width = (levels / BINS as f64).ceil();
            Levels {
                lo: lo as f64,
                width,
                bins: (levels / width).ceil() as usize,
                quantum: 1.0,
            }
        } else {
            Levels {
                lo: lo as f64,
                width: range / BINS as f64,
                bins: BINS,
                quantum: 0.0,
            }
        }
    }

    fn bin(&self, v: f32) -> usize {
        (((v as f64 - self.lo) / self.width) as usize).min(self.bins - 1)
    }

    /// Position on the cumulative histogram's axis, in bins: the top of the level's quantum,
    /// so that a level counts itself (MATLAB's mapping of an 8-bit level is the sum up to and
    /// including its bin).
    fn position(&self, v: f32) -> f64 {
        ((v as f64 - self.lo + self.quantum) / self.width).clamp(0.0, self.bins as f64)
    }
}

/// Cumulative clipped histogram of one tile at the bin edges, 0 … 1 (BINS + 1 values).
fn tile_cdf(
    img: &Image,
    levels: &Levels,
    xs: (usize, usize),
    ys: (usize, usize),
    clip: f64,
) -> Vec<f64> {
    let mut hist = vec![0.0f64; levels.bins];
    for y in ys.0..ys.1 {
        for &v in &img.row(y)[xs.0..xs.1] {
            hist[levels.bin(v)] += 1.0;
        }
    }
    let n = ((xs.1 - xs.0) * (ys.1 - ys.0)) as f64;
    let min_limit = (n / BINS as f64).ceil();
    let limit = min_limit + (clip * (n - min_limit)).round();
    let excess: f64 = hist.iter().map(|&h| (h - limit).max(0.0)).sum();
    let share = excess / levels.bins as f64;
    let mut cdf = Vec::with_capacity(levels.bins + 1);
    cdf.push(0.0);
    let mut total = 0.0;
    for h in hist {
        total += h.min(limit) + share;
        cdf.push(total / n);
    }
    cdf
}

/// The cumulative histogram at a fractional bin position, linear between bin edges.
fn eval(cdf: &[f64], pos: f64) -> f64 {
    let k = (pos as usize).min(cdf.len() - 2);
    let f = pos - k as f64;
    cdf[k] + f * (cdf[k + 1] - cdf[k])
}

/// The tiles along one axis: count, spans and centres.
struct Tiles {
    len: usize,
    count: usize,
}

impl Tiles {
    fn new(len: usize, tile: usize) -> Tiles {
        let count = ((len as f64 / tile as f64).round() as usize).clamp(1, len.max(1));
        Tiles { len, count }
    }

    fn span(&self, k: usize) -> (usize, usize) {
        (k * self.len / self.count, (k + 1) * self.len / self.count)
    }

    fn centre(&self, k: usize) -> f64 {
        let (a, b) = self.span(k);
        (a + b - 1) as f64 / 2.0
    }

    /// The two tiles whose centres bracket pixel `p`, and the weight of the second.
    fn blend(&self, p: usize) -> (usize, usize, f64) {
        let p = p as f64;
        let last = self.count - 1;
        if p <= self.centre(0) {
            return (0, 0, 0.0);
        }
        if p >= self.centre(last) {
            return (last, last, 0.0);
        }
        let k = (0..last)
            .find(|&k| p < self.centre(k + 1))
            .unwrap_or(last - 1);
        let (c0, c1) = (self.centre(k), self.centre(k + 1));
        (k, k + 1, (p - c0) / (c1 - c0))
    }
}

/// What the `enhance_clahe` kernel needs from the frame's range and shape, made by the same
/// code as the CPU step: the bins, and for each column then each row its tile and the two
/// tiles it blends with their weight.
pub(crate) struct KernelLayout {
    pub bins: usize,
    pub bin_width: f64,
    pub quantum: f64,
    pub tiles_x: usize,
    pub tiles_y: usize,
    /// (tile, first tile, second tile, weight of the second), `width` columns then `height` rows.
    pub axes: Vec<[f32; 4]>,
    /// The smallest f32 of each bin after the first: a value's bin is the number of
    /// thresholds it reaches, exactly the bin the CPU step computes in f64.
    pub thresholds: Vec<f32>,
}

/// The kernel's layout of a `width` × `height` frame spanning [lo, hi] (integer: every value
/// a whole number).
pub(crate) fn kernel_layout(
    width: usize,
    height: usize,
    tile: usize,
    lo: f32,
    hi: f32,
    integer: bool,
) -> KernelLayout {
    let levels = Levels::new(lo, hi, integer);
    let tx = Tiles::new(width, tile);
    let ty = Tiles::new(height, tile);
    fn axis(tiles: &Tiles, len: usize) -> impl Iterator<Item = [f32; 4]> + '_ {
        (0..len).map(move |p| {
            let tile = (0..tiles.count)
                .find(|&k| p < tiles.span(k).1)
                .unwrap_or(tiles.count - 1);
            let (a, b, f) = tiles.blend(p);
            [tile as f32, a as f32, b as f32, f as f32]
        })
    }
    let thresholds = (1..levels.bins)
        .map(|k| {
            let mut c = (levels.lo + k as f64 * levels.width) as f32;
            while levels.bin(c) >= k {
                c = c.next_down();
            }
            while levels.bin(c) < k {
                c = c.next_up();
            }
            c
        })
        .collect();
    KernelLayout {
        bins: levels.bins,
        bin_width: levels.width,
        quantum: levels.quantum,
        tiles_x: tx.count,
        tiles_y: ty.count,
        axes: axis(&tx, width).chain(axis(&ty, height)).collect(),
        thresholds,
    }
}
