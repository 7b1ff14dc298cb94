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
//!   outermost centres the nearest tile's mapping holds. The histograms count in whole
//!   numbers; the blend runs in f32, eight pixels at a time where the CPU has AVX2.

use crate::image::Image;
use rayon::prelude::*;

pub const BINS: usize = 256;

pub fn apply(img: &mut Image, tile: usize, clip: f64) {
    let (lo, hi, whole) = range(img);
    if hi <= lo || img.data.is_empty() {
        return;
    }
    let levels = Levels::new(lo, hi, whole);
    let tx = Tiles::new(img.width, tile);
    let ty = Tiles::new(img.height, tile);
    let maps: Vec<Map> = (0..ty.count * tx.count)
        .into_par_iter()
        .map(|k| {
            tile_cdf(
                img,
                &levels,
                tx.span(k % tx.count),
                ty.span(k / tx.count),
                clip,
            )
            .into()
        })
        .collect();
    let w = img.width;
    let weights: Vec<f32> = (0..w).map(|x| tx.blend(x).2 as f32).collect();
    let columns = runs(&tx, w);
    let blend = Blend {
        lo,
        quantum: levels.quantum as f32,
        per_width: levels.per_width as f32,
        bins: levels.bins as i32,
        scale: hi - lo,
    };
    #[cfg(target_arch = "x86_64")]
    let avx2 = std::arch::is_x86_feature_detected!("avx2");
    img.data.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let (y0, y1, fy) = ty.blend(y);
        let fy = fy as f32;
        let tile = |i: usize, j: usize| &maps[i * tx.count + j];
        for &(a, b, x0, x1) in &columns {
            let four = [tile(y0, x0), tile(y0, x1), tile(y1, x0), tile(y1, x1)];
            let (row, fx) = (&mut row[a..b], &weights[a..b]);
            let mut done = 0;
            #[cfg(target_arch = "x86_64")]
            if avx2 {
                // SAFETY: the CPU has AVX2; `Blend::split` keeps every index below `bins`,
                // the length of each map's halves.
                done = unsafe { avx2::map(&blend, four, fy, row, fx) };
            }
            for (v, &fx) in row.iter_mut().zip(fx).skip(done) {
                *v = blend.one(four, fx, fy, *v);
            }
        }
    });
}

/// A tile's mapping in f32: the cumulative histogram at each bin's lower edge, then each
/// bin's rise to the next edge.
struct Map {
    cdf: Vec<f32>,
    rise: Vec<f32>,
}

impl From<Vec<f64>> for Map {
    fn from(edges: Vec<f64>) -> Map {
        Map {
            cdf: edges[..edges.len() - 1].iter().map(|&c| c as f32).collect(),
            rise: edges.windows(2).map(|c| (c[1] - c[0]) as f32).collect(),
        }
    }
}

/// The mapping of a value blended from four tiles, in f32, the same operations in the same
/// order on the scalar and the vector path (no fused multiply-adds), so both give the same
/// bits.
struct Blend {
    lo: f32,
    quantum: f32,
    per_width: f32,
    bins: i32,
    scale: f32,
}

impl Blend {
    /// The value's position on the cumulative histogram's axis, in bins, as its bin and the
    /// fraction of that bin below it: the top of the level's quantum, so that a level counts
    /// itself (MATLAB's mapping of an 8-bit level is the sum up to and including its bin).
    fn split(&self, v: f32) -> (usize, f32) {
        let pos = ((v - self.lo + self.quantum) * self.per_width)
            .max(0.0)
            .min(self.bins as f32);
        let k = (pos as i32).min(self.bins - 1);
        (k as usize, pos - k as f32)
    }

    /// Tiles (top left, top right, bottom left, bottom right), weights of the right and
    /// bottom ones.
    fn one(&self, four: [&Map; 4], fx: f32, fy: f32, v: f32) -> f32 {
        let (k, f) = self.split(v);
        let [a, b, c, d] = four.map(|m| m.cdf[k] + f * m.rise[k]);
        let top = a * (1.0 - fx) + b * fx;
        let bottom = c * (1.0 - fx) + d * fx;
        self.lo + self.scale * (top * (1.0 - fy) + bottom * fy)
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{Blend, Map};
    use std::arch::x86_64::*;

    /// `Blend::one` eight values at a time; returns the values done (the rest is shorter
    /// than eight).
    ///
    /// # Safety
    /// The CPU must have AVX2, each map's halves must hold `blend.bins` values.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn map(
        blend: &Blend,
        four: [&Map; 4],
        fy: f32,
        row: &mut [f32],
        fx: &[f32],
    ) -> usize {
        let n = row.len().min(fx.len()) / 8 * 8;
        let lo = _mm256_set1_ps(blend.lo);
        let quantum = _mm256_set1_ps(blend.quantum);
        let per_width = _mm256_set1_ps(blend.per_width);
        let top_bin = _mm256_set1_epi32(blend.bins - 1);
        let bins = _mm256_set1_ps(blend.bins as f32);
        let scale = _mm256_set1_ps(blend.scale);
        let one = _mm256_set1_ps(1.0);
        let (wy, wy1) = (_mm256_set1_ps(fy), _mm256_set1_ps(1.0 - fy));
        for x in (0..n).step_by(8) {
            let v = _mm256_loadu_ps(row.as_ptr().add(x));
            let pos = _mm256_mul_ps(_mm256_add_ps(_mm256_sub_ps(v, lo), quantum), per_width);
            // max with the value first: a NaN position becomes 0, as `f32::max` makes it.
            let pos = _mm256_min_ps(_mm256_max_ps(pos, _mm256_setzero_ps()), bins);
            let k = _mm256_min_epi32(_mm256_cvttps_epi32(pos), top_bin);
            let f = _mm256_sub_ps(pos, _mm256_cvtepi32_ps(k));
            let at = |m: &Map| {
                let c = _mm256_i32gather_ps::<4>(m.cdf.as_ptr(), k);
                let r = _mm256_i32gather_ps::<4>(m.rise.as_ptr(), k);
                _mm256_add_ps(c, _mm256_mul_ps(f, r))
            };
            let [a, b, c, d] = four.map(at);
            let wx = _mm256_loadu_ps(fx.as_ptr().add(x));
            let wx1 = _mm256_sub_ps(one, wx);
            let top = _mm256_add_ps(_mm256_mul_ps(a, wx1), _mm256_mul_ps(b, wx));
            let bottom = _mm256_add_ps(_mm256_mul_ps(c, wx1), _mm256_mul_ps(d, wx));
            let t = _mm256_add_ps(_mm256_mul_ps(top, wy1), _mm256_mul_ps(bottom, wy));
            _mm256_storeu_ps(
                row.as_mut_ptr().add(x),
                _mm256_add_ps(lo, _mm256_mul_ps(scale, t)),
            );
        }
        n
    }
}

/// The runs of pixels along an axis that blend the same two tiles: (start, end, first tile,
/// second tile).
fn runs(tiles: &Tiles, len: usize) -> Vec<(usize, usize, usize, usize)> {
    let mut runs: Vec<(usize, usize, usize, usize)> = Vec::new();
    for p in 0..len {
        let (t0, t1, _) = tiles.blend(p);
        match runs.last_mut() {
            Some(r) if (r.2, r.3) == (t0, t1) => r.1 = p + 1,
            _ => runs.push((p, p + 1, t0, t1)),
        }
    }
    runs
}

/// The frame's least and greatest value and whether every value is a whole number, in one
/// parallel pass.
fn range(img: &Image) -> (f32, f32, bool) {
    // `fract` would call libm's `trunc` for each value.
    let whole = |v: f32| v.is_finite() && (v.abs() >= 8_388_608.0 || v as i32 as f32 == v);
    img.data
        .par_chunks(1 << 16)
        .map(|c| {
            c.iter().fold(
                (f32::INFINITY, f32::NEG_INFINITY, true),
                |(lo, hi, w), &v| {
                    (
                        if v < lo { v } else { lo },
                        if v > hi { v } else { hi },
                        w & whole(v),
                    )
                },
            )
        })
        .reduce(
            || (f32::INFINITY, f32::NEG_INFINITY, true),
            |a, b| (a.0.min(b.0), a.1.max(b.1), a.2 && b.2),
        )
}

/// Where grey levels fall among the bins. For an integer frame a bin holds a whole number of
/// grey levels (ceil(levels / 256)), so an 8-bit frame has one level a bin; otherwise the 256
/// bins split [lo, hi] evenly.
struct Levels {
    lo: f64,
    width: f64,
    per_width: f64,
    /// ⌊2³² / width⌋ + 1 for integer frames of at most 2²⁰ levels: ⌊d · this / 2³²⌋ is
    /// ⌊d / width⌋ for every level d < 256 · width, since d · width < 2³².
    divider: Option<u64>,
    bins: usize,
    /// One grey level for integer frames, 0 otherwise.
    quantum: f64,
}

impl Levels {
    fn new(lo: f32, hi: f32, integer: bool) -> Levels {
        let range = (hi - lo) as f64;
        if integer {
            let levels = range + 1.0;
            let width = (levels / BINS as f64).ceil();
            Levels {
                lo: lo as f64,
                width,
                per_width: 1.0 / width,
                divider: (levels <= (1 << 20) as f64).then(|| (1u64 << 32) / width as u64 + 1),
                bins: (levels / width).ceil() as usize,
                quantum: 1.0,
            }
        } else {
            Levels {
                lo: lo as f64,
                width: range / BINS as f64,
                per_width: BINS as f64 / range,
                divider: None,
                bins: BINS,
                quantum: 0.0,
            }
        }
    }

    /// ⌊(v − lo) / width⌋, the division done only where the reciprocal's product lies
    /// within 1e-9 of a whole number (its error, below 1e-13 over 256 bins, could move it
    /// across), so every value gets exactly the bin the division gives.
    fn bin(&self, v: f32) -> usize {
        let d = v as f64 - self.lo;
        if let Some(m) = self.divider {
            return ((d as u32 as u64 * m) >> 32).min(self.bins as u64 - 1) as usize;
        }
        let q = d * self.per_width;
        let k = q as i32;
        let frac = q - k as f64;
        let k = if frac > 1e-9 && frac < 1.0 - 1e-9 {
            k as usize
        } else {
            (d / self.width) as usize
        };
        k.min(self.bins - 1)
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
    let mut counts = vec![0u32; levels.bins];
    for y in ys.0..ys.1 {
        for &v in &img.row(y)[xs.0..xs.1] {
            counts[levels.bin(v)] += 1;
        }
    }
    let hist = counts.into_iter().map(f64::from);
    let n = ((xs.1 - xs.0) * (ys.1 - ys.0)) as f64;
    let min_limit = (n / BINS as f64).ceil();
    let limit = min_limit + (clip * (n - min_limit)).round();
    let excess: f64 = hist.clone().map(|h| (h - limit).max(0.0)).sum();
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
