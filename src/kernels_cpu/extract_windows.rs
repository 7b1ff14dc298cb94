//! Twin of `shaders/extract_windows.wgsl`: cuts window pairs out of frames A and B, subtracts
//! each window's mean and packs them as one complex plane z = a + i·b, so that one complex FFT
//! transforms both windows.
//!
//! For linear correlation each window sits in the top-left corner of a larger plane
//! (`plane_x × plane_y`, twice the window) whose rest is zero, so that the circular correlation
//! of the planes is the linear correlation of the windows.
//!
//! With `weight` non-zero each window is multiplied, after subtracting its weighted mean, by a
//! separable weighting window ([`axis_weight`]: Gaussian or Blackman, Astarita 2007), the same
//! in both frames, so that the correlation answers mostly to the window's centre.
//!
//! Bindings: 0 `params` (uniform [`ExtractParams`]), 1 `image_a` and 2 `image_b` (storage,
//! f32 rows `band_row0 ..` of the frames), 3 `windows` (storage, `n_windows × plane_y ×
//! plane_x` complex, row-major), 4 `stats` (storage, one [`WindowStats`] per window),
//! 5 `offsets` (storage, one `vec2<i32>` per window of the chunk: how far frame B's window is
//! shifted from frame A's, in pixels; read only when `use_offsets` is 1).
//!
//! The caller guarantees that every shifted window lies inside the frame (see
//! `correlate::offset`), so the kernel needs no bounds logic.

use super::lane_sums::{Lanes, LANES};
use super::Complex32;
use bytemuck::{Pod, Zeroable};

/// Uniform parameters; field order and types match the WGSL struct.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct ExtractParams {
    /// Width of the frames in pixels (row stride of the image buffers).
    pub image_width: u32,
    /// First frame row held in the image buffers (they may hold a band only).
    pub band_row0: u32,
    pub window_x: u32,
    pub window_y: u32,
    pub step_x: u32,
    pub step_y: u32,
    /// Top-left pixel of grid window 0.
    pub origin_x: u32,
    pub origin_y: u32,
    /// Windows per grid row.
    pub grid_nx: u32,
    /// Grid index of the first window of this chunk.
    pub first_window: u32,
    /// Windows in this chunk.
    pub n_windows: u32,
    /// 1 when binding 5 holds per-window offsets of frame B's windows, 0 for none.
    pub use_offsets: u32,
    /// Size of the plane each window is written into (zero-padded beyond the window); 0 means
    /// the window size (circular correlation).
    pub plane_x: u32,
    pub plane_y: u32,
    /// Weighting of the windows: [`WEIGHT_NONE`], [`WEIGHT_GAUSS`] or [`WEIGHT_BLACKMAN`].
    pub weight: u32,
    pub _pad: u32,
}

/// Top-hat windows (every pixel counts the same).
pub const WEIGHT_NONE: u32 = 0;
/// Gaussian of σ a quarter of the window (0.14 at its edges).
pub const WEIGHT_GAUSS: u32 = 1;
/// Blackman window (0.42 − 0.5 cos 2πx + 0.08 cos 4πx over the pixel centres).
pub const WEIGHT_BLACKMAN: u32 = 2;

/// Weight of pixel `i` of `n` along one axis of a window (1 for [`WEIGHT_NONE`]); a window's
/// weight at (r, c) is the product of its row's and its column's.
#[inline]
pub fn axis_weight(kind: u32, i: u32, n: u32) -> f32 {
    let x = (i as f32 + 0.5) / n as f32;
    match kind {
        WEIGHT_GAUSS => {
            let t = 4.0 * (x - 0.5);
            (-0.5 * t * t).exp()
        }
        WEIGHT_BLACKMAN => {
            let a = std::f32::consts::TAU * x;
            0.42 - 0.5 * a.cos() + 0.08 * (2.0 * a).cos()
        }
        _ => 1.0,
    }
}

/// A window's weights (row-major, [`axis_weight`] of the row × of the column) and their sum
/// (the product of the axes' sums, each in pixel order as the kernel sums them).
struct Weights {
    key: (u32, u32, u32),
    table: Vec<f32>,
    sum: f64,
}

impl Weights {
    fn new(kind: u32, wx: u32, wy: u32) -> Self {
        let axis = |n: u32| -> Vec<f32> { (0..n).map(|i| axis_weight(kind, i, n)).collect() };
        let (cols, rows) = (axis(wx), axis(wy));
        let sum = |w: &[f32]| w.iter().sum::<f32>();
        Weights {
            key: (kind, wx, wy),
            table: rows
                .iter()
                .flat_map(|&r| cols.iter().map(move |&c| r * c))
                .collect(),
            sum: f64::from(sum(&rows) * sum(&cols)),
        }
    }
}

thread_local! {
    /// The last window shape's weights on this thread: a dispatch cuts thousands of windows of
    /// one shape, and the exponentials would otherwise cost a tenth of the extraction.
    static WEIGHTS: std::cell::RefCell<Option<std::rc::Rc<Weights>>> =
        const { std::cell::RefCell::new(None) };
}

/// The weights of windows of `p`'s shape and weighting.
fn weights_of(p: &ExtractParams) -> std::rc::Rc<Weights> {
    WEIGHTS.with(|cell| {
        let key = (p.weight, p.window_x, p.window_y);
        let mut cached = cell.borrow_mut();
        match cached.as_ref() {
            Some(w) if w.key == key => w.clone(),
            _ => cached
                .insert(std::rc::Rc::new(Weights::new(key.0, key.1, key.2)))
                .clone(),
        }
    })
}

impl ExtractParams {
    /// The plane each window is written into.
    #[inline]
    pub fn plane(&self) -> (usize, usize) {
        let pick = |plane: u32, window: u32| plane.max(window) as usize;
        (
            pick(self.plane_x, self.window_x),
            pick(self.plane_y, self.window_y),
        )
    }
}

/// Per-window means and variances (population) of A and B; a zero variance marks a blank window.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct WindowStats {
    pub mean_a: f32,
    pub mean_b: f32,
    pub var_a: f32,
    pub var_b: f32,
}

impl WindowStats {
    /// A window with no texture in either frame cannot be correlated. The relative threshold
    /// absorbs f32 rounding of the mean of a constant float window.
    pub fn is_blank(&self) -> bool {
        let blank = |var: f32, mean: f32| var <= 1e-12 * mean * mean || var <= f32::MIN_POSITIVE;
        blank(self.var_a, self.mean_a) || blank(self.var_b, self.mean_b)
    }
}

/// Top-left pixel (column, row in the full frame) of the chunk's `local`-th window.
#[inline]
pub fn window_origin(p: &ExtractParams, local: usize) -> (usize, usize) {
    let k = p.first_window as usize + local;
    let ix = k % p.grid_nx as usize;
    let iy = k / p.grid_nx as usize;
    (
        p.origin_x as usize + ix * p.step_x as usize,
        p.origin_y as usize + iy * p.step_y as usize,
    )
}

/// One workgroup's work: window `local` of the chunk into `out` (the plane, `plane_y × plane_x`).
/// `offset` is frame B's window shift (`offsets[local]`, or zero when `use_offsets` is 0).
pub fn extract_window(
    p: &ExtractParams,
    image_a: &[f32],
    image_b: &[f32],
    local: usize,
    offset: [i32; 2],
    out: &mut [Complex32],
) -> WindowStats {
    extract(p, image_a, image_b, local, offset, out, simd_rows())
}

/// [`extract_window`]; `simd`: the rows' full chunks go through the AVX2 loops (the caller
/// found AVX2).
fn extract(
    p: &ExtractParams,
    image_a: &[f32],
    image_b: &[f32],
    local: usize,
    offset: [i32; 2],
    out: &mut [Complex32],
    simd: bool,
) -> WindowStats {
    let weights = (p.weight != WEIGHT_NONE).then(|| weights_of(p));
    let weights = weights.as_deref();
    let (wx, wy) = (p.window_x as usize, p.window_y as usize);
    let (c0, r0) = window_origin(p, local);
    let stride = p.image_width as usize;
    let row_start = |r: usize| (r0 + r - p.band_row0 as usize) * stride + c0;
    let shift = offset[1] as isize * stride as isize + offset[0] as isize;
    let row_start_b = |r: usize| (row_start(r) as isize + shift) as usize;
    let rows = |r: usize| {
        let (s, t) = (row_start(r), row_start_b(r));
        let w = weights.map(|w| &w.table[r * wx..(r + 1) * wx]);
        (&image_a[s..s + wx], &image_b[t..t + wx], w)
    };
    // Weighted values w·a summed (plain values without weights).
    let mut sums = [Lanes::default(); 2];
    for r in 0..wy {
        let (a, b, w) = rows(r);
        let done = if simd {
            simd_sums(a, b, w, &mut sums)
        } else {
            0
        };
        let (a, b) = (&a[done..], &b[done..]);
        match w {
            None => {
                sums[0].add(a);
                sums[1].add(b);
            }
            Some(w) => {
                let w = &w[done..];
                lane_rows(a, b, &mut sums, |j, a, b| (w[j] * a, w[j] * b));
            }
        }
    }
    let n = (wx * wy) as f64;
    let total = weights.map_or(n, |w| w.sum);
    let means = (
        (sums[0].total() / total) as f32,
        (sums[1].total() / total) as f32,
    );
    let (mean_a, mean_b) = means;
    // w·(a − mean) written (a − mean without weights), its squares summed.
    let mut ss = [Lanes::default(); 2];
    let (px, py) = p.plane();
    let zero = Complex32::new(0.0, 0.0);
    for r in 0..py {
        let row = &mut out[r * px..(r + 1) * px];
        if r >= wy {
            row.fill(zero);
            continue;
        }
        row[wx..].fill(zero);
        let (a, b, w) = rows(r);
        let dst = &mut row[..wx];
        let done = if simd {
            simd_centre(a, b, w, means, dst, &mut ss)
        } else {
            0
        };
        let (a, b, dst) = (&a[done..], &b[done..], &mut dst[done..]);
        match w {
            None => centre_row(a, b, dst, &mut ss, |_, a, b| (a - mean_a, b - mean_b)),
            Some(w) => {
                let w = &w[done..];
                centre_row(a, b, dst, &mut ss, |j, a, b| {
                    (w[j] * (a - mean_a), w[j] * (b - mean_b))
                });
            }
        }
    }
    WindowStats {
        mean_a,
        mean_b,
        var_a: (ss[0].total() / n) as f32,
        var_b: (ss[1].total() / n) as f32,
    }
}

/// Whether the rows' full chunks of eight pixels go through the AVX2 loops.
#[inline]
fn simd_rows() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// The first pass of [`extract_window`] over a row's full chunks with AVX2; returns the pixels
/// done (the scalar loop adds the rest to the lanes they belong to).
#[inline]
fn simd_sums(a: &[f32], b: &[f32], w: Option<&[f32]>, sums: &mut [Lanes; 2]) -> usize {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: called only when `simd_rows` found AVX2; the function bounds its loads.
    return unsafe { avx2::sums(a, b, w, sums) };
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (a, b, w, sums);
        0
    }
}

/// The second pass of [`extract_window`] over a row's full chunks with AVX2, as
/// [`simd_sums`].
#[inline]
fn simd_centre(
    a: &[f32],
    b: &[f32],
    w: Option<&[f32]>,
    means: (f32, f32),
    dst: &mut [Complex32],
    ss: &mut [Lanes; 2],
) -> usize {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: called only when `simd_rows` found AVX2; the function bounds its accesses.
    return unsafe { avx2::centre(a, b, w, means, dst, ss) };
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (a, b, w, means, dst, ss);
        0
    }
}

/// The two passes' loops eight pixels to a vector: each lane's sums take the same values in
/// the same order as the scalar loops (lane k, `f32` products and differences converted to
/// `f64`, no fused multiply-adds), so the statistics are the same to the bit.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{Complex32, Lanes, LANES};
    use std::arch::x86_64::*;

    /// Lanes 0–3 and 4–7 of both sums in registers.
    #[inline(always)]
    unsafe fn load(sums: &mut [Lanes; 2]) -> [[__m256d; 2]; 2] {
        let at = |l: &mut Lanes| {
            let p = l.lanes_mut().as_ptr();
            [_mm256_loadu_pd(p), _mm256_loadu_pd(p.add(4))]
        };
        let [s0, s1] = sums;
        [at(s0), at(s1)]
    }

    #[inline(always)]
    unsafe fn store(sums: &mut [Lanes; 2], acc: [[__m256d; 2]; 2]) {
        for (l, a) in sums.iter_mut().zip(acc) {
            let p = l.lanes_mut().as_mut_ptr();
            _mm256_storeu_pd(p, a[0]);
            _mm256_storeu_pd(p.add(4), a[1]);
        }
    }

    /// acc += f64(v), lane by lane.
    #[inline(always)]
    unsafe fn add(acc: &mut [__m256d; 2], v: __m256) {
        acc[0] = _mm256_add_pd(acc[0], _mm256_cvtps_pd(_mm256_castps256_ps128(v)));
        acc[1] = _mm256_add_pd(acc[1], _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(v)));
    }

    /// # Safety
    /// The CPU must have AVX2; `b` and `w` must be as long as `a`.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn sums(
        a: &[f32],
        b: &[f32],
        w: Option<&[f32]>,
        sums: &mut [Lanes; 2],
    ) -> usize {
        let full = a.len() / LANES * LANES;
        assert!(b.len() >= full && w.is_none_or(|w| w.len() >= full));
        let mut acc = load(sums);
        for q in (0..full).step_by(LANES) {
            let (mut va, mut vb) = (
                _mm256_loadu_ps(a.as_ptr().add(q)),
                _mm256_loadu_ps(b.as_ptr().add(q)),
            );
            if let Some(w) = w {
                let vw = _mm256_loadu_ps(w.as_ptr().add(q));
                va = _mm256_mul_ps(vw, va);
                vb = _mm256_mul_ps(vw, vb);
            }
            add(&mut acc[0], va);
            add(&mut acc[1], vb);
        }
        store(sums, acc);
        full
    }

    /// # Safety
    /// The CPU must have AVX2; `b`, `w` and `dst` must be as long as `a`.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn centre(
        a: &[f32],
        b: &[f32],
        w: Option<&[f32]>,
        (mean_a, mean_b): (f32, f32),
        dst: &mut [Complex32],
        ss: &mut [Lanes; 2],
    ) -> usize {
        let full = a.len() / LANES * LANES;
        assert!(b.len() >= full && dst.len() >= full && w.is_none_or(|w| w.len() >= full));
        let (ma, mb) = (_mm256_set1_ps(mean_a), _mm256_set1_ps(mean_b));
        let out = dst.as_mut_ptr() as *mut f32;
        let mut acc = load(ss);
        for q in (0..full).step_by(LANES) {
            let mut da = _mm256_sub_ps(_mm256_loadu_ps(a.as_ptr().add(q)), ma);
            let mut db = _mm256_sub_ps(_mm256_loadu_ps(b.as_ptr().add(q)), mb);
            if let Some(w) = w {
                let vw = _mm256_loadu_ps(w.as_ptr().add(q));
                da = _mm256_mul_ps(vw, da);
                db = _mm256_mul_ps(vw, db);
            }
            // (da, db) interleaved as complex values.
            let (lo, hi) = (_mm256_unpacklo_ps(da, db), _mm256_unpackhi_ps(da, db));
            _mm256_storeu_ps(out.add(2 * q), _mm256_permute2f128_ps::<0x20>(lo, hi));
            _mm256_storeu_ps(
                out.add(2 * q + LANES),
                _mm256_permute2f128_ps::<0x31>(lo, hi),
            );
            add(&mut acc[0], _mm256_mul_ps(da, da));
            add(&mut acc[1], _mm256_mul_ps(db, db));
        }
        store(ss, acc);
        full
    }
}

/// Adds `f(j, a[j], b[j])` over one row to the lane sums, element j to lane j mod 8.
#[inline(always)]
fn lane_rows(
    a: &[f32],
    b: &[f32],
    sums: &mut [Lanes; 2],
    f: impl Fn(usize, f32, f32) -> (f32, f32),
) {
    row_lanes::<false>(a, b, &mut [], sums, f);
}

/// Writes `dst[j] = f(j, a[j], b[j])` as complex values and adds the squares (in `f32`) of
/// both parts to the lane sums, element j to lane j mod 8.
#[inline(always)]
fn centre_row(
    a: &[f32],
    b: &[f32],
    dst: &mut [Complex32],
    sums: &mut [Lanes; 2],
    f: impl Fn(usize, f32, f32) -> (f32, f32),
) {
    row_lanes::<true>(a, b, dst, sums, f);
}

/// The loop of [`lane_rows`] (`STORE` false: the values are summed) and [`centre_row`]
/// (`STORE` true: stored, their squares summed), eight pixels at a time through arrays so
/// that the lanes vectorise.
#[inline(always)]
fn row_lanes<const STORE: bool>(
    a: &[f32],
    b: &[f32],
    dst: &mut [Complex32],
    sums: &mut [Lanes; 2],
    f: impl Fn(usize, f32, f32) -> (f32, f32),
) {
    let len = a.len();
    let (a, b) = (&a[..len], &b[..len]);
    let dst = if STORE { &mut dst[..len] } else { dst };
    let full = len / LANES * LANES;
    let mut terms = [[0.0f32; LANES]; 2];
    for q in (0..full).step_by(LANES) {
        chunk_terms::<STORE, LANES>((q, 0), a, b, dst, &mut terms, &f);
        sums[0].add8(&terms[0]);
        sums[1].add8(&terms[1]);
    }
    let m = len - full;
    for j in 0..m {
        chunk_terms::<STORE, 1>((full + j, j), a, b, dst, &mut terms, &f);
    }
    sums[0].add(&terms[0][..m]);
    sums[1].add(&terms[1][..m]);
}

/// Pixels `q .. q + M` of one row (`(q, t)`) into `terms[..][t .. t + M]`, for [`row_lanes`].
#[inline(always)]
fn chunk_terms<const STORE: bool, const M: usize>(
    (q, t): (usize, usize),
    a: &[f32],
    b: &[f32],
    dst: &mut [Complex32],
    terms: &mut [[f32; LANES]; 2],
    f: &impl Fn(usize, f32, f32) -> (f32, f32),
) {
    for j in 0..M {
        let (x, y) = f(q + j, a[q + j], b[q + j]);
        if STORE {
            dst[q + j] = Complex32::new(x, y);
            terms[0][t + j] = x * x;
            terms[1][t + j] = y * y;
        } else {
            terms[0][t + j] = x;
            terms[1][t + j] = y;
        }
    }
}

/// The whole dispatch: every window of the chunk.
pub fn run(
    p: &ExtractParams,
    image_a: &[f32],
    image_b: &[f32],
    windows: &mut [Complex32],
    stats: &mut [WindowStats],
    offsets: &[[i32; 2]],
) {
    let (px, py) = p.plane();
    let size = px * py;
    for (local, (out, st)) in windows
        .chunks_exact_mut(size)
        .zip(stats.iter_mut())
        .take(p.n_windows as usize)
        .enumerate()
    {
        *st = extract_window(
            p,
            image_a,
            image_b,
            local,
            offset_of(p, offsets, local),
            out,
        );
    }
}

/// Frame B's shift for window `local`: `offsets[local]` when offsets are in use, else zero.
#[inline]
pub fn offset_of(p: &ExtractParams, offsets: &[[i32; 2]], local: usize) -> [i32; 2] {
    if p.use_offsets == 1 {
        offsets[local]
    } else {
        [0, 0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels_cpu::fft::tests::seeded;

    /// The kernel written plainly, one pixel at a time (pixel k of a row to lane k mod 8).
    fn naive(
        p: &ExtractParams,
        a: &[f32],
        b: &[f32],
        local: usize,
        offset: [i32; 2],
    ) -> (Vec<Complex32>, WindowStats) {
        let (wx, wy) = (p.window_x as usize, p.window_y as usize);
        let (c0, r0) = window_origin(p, local);
        let stride = p.image_width as usize;
        let at_a = |r: usize, c: usize| a[(r0 + r) * stride + c0 + c];
        let at_b = |r: usize, c: usize| {
            let y = (r0 + r) as isize + offset[1] as isize;
            let x = (c0 + c) as isize + offset[0] as isize;
            b[y as usize * stride + x as usize]
        };
        let w = |r: usize, c: usize| {
            axis_weight(p.weight, r as u32, wy as u32) * axis_weight(p.weight, c as u32, wx as u32)
        };
        let weighted = p.weight != WEIGHT_NONE;
        let (mut sa, mut sb) = (Lanes::default(), Lanes::default());
        for r in 0..wy {
            for c in 0..wx {
                let (va, vb) = if weighted {
                    (w(r, c) * at_a(r, c), w(r, c) * at_b(r, c))
                } else {
                    (at_a(r, c), at_b(r, c))
                };
                sa.add_at(c, f64::from(va));
                sb.add_at(c, f64::from(vb));
            }
        }
        let n = (wx * wy) as f64;
        let total = if weighted {
            let axis = |m: usize| (0..m).map(move |i| axis_weight(p.weight, i as u32, m as u32));
            f64::from(axis(wy).sum::<f32>() * axis(wx).sum::<f32>())
        } else {
            n
        };
        let (ma, mb) = ((sa.total() / total) as f32, (sb.total() / total) as f32);
        let (px, py) = p.plane();
        let mut out = vec![Complex32::new(0.0, 0.0); px * py];
        let (mut qa, mut qb) = (Lanes::default(), Lanes::default());
        for r in 0..wy {
            for c in 0..wx {
                let (da, db) = if weighted {
                    (w(r, c) * (at_a(r, c) - ma), w(r, c) * (at_b(r, c) - mb))
                } else {
                    (at_a(r, c) - ma, at_b(r, c) - mb)
                };
                out[r * px + c] = Complex32::new(da, db);
                qa.add_at(c, f64::from(da * da));
                qb.add_at(c, f64::from(db * db));
            }
        }
        let stats = WindowStats {
            mean_a: ma,
            mean_b: mb,
            var_a: (qa.total() / n) as f32,
            var_b: (qb.total() / n) as f32,
        };
        (out, stats)
    }

    fn bits(v: &[Complex32]) -> Vec<(u32, u32)> {
        v.iter().map(|c| (c.re.to_bits(), c.im.to_bits())).collect()
    }

    #[test]
    fn matches_the_pixel_by_pixel_kernel_to_the_bit() {
        let (w, h) = (300usize, 260usize);
        let noise = seeded(w * h, 99);
        // Floats of every magnitude, and whole grey levels (the sums of an 8-bit frame).
        let float_a: Vec<f32> = noise.iter().map(|c| 1e3 * c.re * c.re + c.im).collect();
        let float_b: Vec<f32> = noise.iter().map(|c| c.im * 7.0 - c.re).collect();
        let grey_a: Vec<f32> = noise
            .iter()
            .map(|c| ((c.re + 0.5) * 255.0).floor())
            .collect();
        let grey_b: Vec<f32> = noise
            .iter()
            .map(|c| ((c.im + 0.5) * 255.0).floor())
            .collect();
        let shapes = [
            (8, 8),
            (13, 7),
            (20, 20),
            (32, 32),
            (48, 40),
            (64, 64),
            (128, 96),
        ];
        for (images, (a, b)) in [(&float_a, &float_b), (&grey_a, &grey_b)]
            .iter()
            .enumerate()
        {
            for &(wx, wy) in &shapes {
                for weight in [WEIGHT_NONE, WEIGHT_GAUSS, WEIGHT_BLACKMAN] {
                    for linear in [false, true] {
                        let p = ExtractParams {
                            image_width: w as u32,
                            window_x: wx,
                            window_y: wy,
                            step_x: 37,
                            step_y: 29,
                            origin_x: 9,
                            origin_y: 11,
                            grid_nx: 3,
                            n_windows: 4,
                            plane_x: if linear { 2 * wx } else { 0 },
                            plane_y: if linear { 2 * wy } else { 0 },
                            weight,
                            ..ExtractParams::default()
                        };
                        let (px, py) = p.plane();
                        for (local, offset) in [(0, [0, 0]), (2, [3, -5]), (3, [-7, 2])] {
                            let mut out = vec![Complex32::new(9.0, 9.0); px * py];
                            let st = extract_window(&p, a, b, local, offset, &mut out);
                            let (want, want_st) = naive(&p, a, b, local, offset);
                            // The loops without AVX2 too.
                            let mut scalar = out.clone();
                            let scalar_st = extract(&p, a, b, local, offset, &mut scalar, false);
                            assert_eq!(bits(&scalar), bits(&want));
                            assert_eq!(
                                bytemuck::bytes_of(&scalar_st),
                                bytemuck::bytes_of(&want_st)
                            );
                            let case = format!("images {images} {wx}x{wy} weight {weight} linear {linear} window {local}");
                            assert_eq!(bits(&out), bits(&want), "{case}");
                            assert_eq!(
                                bytemuck::bytes_of(&st),
                                bytemuck::bytes_of(&want_st),
                                "{case}"
                            );
                        }
                    }
                }
            }
        }
    }
}
