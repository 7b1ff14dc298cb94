//! Twin of `shaders/peak_fit.wgsl`: for each window, finds the correlation peak, its quality
//! (SNR, peak ratio) and its sub-pixel position.
//!
//! The correlation planes come packed two per complex plane (see `cross_spectrum`): window k is
//! the real part of plane k / 2 when k is even, the imaginary part when k is odd. Zero shift is
//! at index 0; indices wrap circularly, so shift s along an axis of n samples sits at index
//! s mod n and the shifts represented are −n/2 … n/2 − 1. For linear correlation the planes
//! are twice the window (`window_x`, `window_y`), so shifts up to the window size are seen.
//!
//! Bindings: 0 `params` (uniform [`PeakParams`]), 1 `planes` (storage, packed complex planes),
//! 2 `stats` (storage, `WindowStats` per window, from `extract_windows`), 3 `results`
//! (storage, one [`PeakResult`] per window).

use super::extract_windows::WindowStats;
use super::lane_sums::{Lanes, LANES};
use super::Complex32;
use bytemuck::{Pod, Zeroable};

/// `subpixel` codes.
pub const SUBPIXEL_GAUSS3: u32 = 0;
pub const SUBPIXEL_GAUSS2D: u32 = 1;
pub const SUBPIXEL_SMOOTH: u32 = 2;

/// Half-size of the neighbourhood the smoothed fit reads ([`smoothed_peak`]): 7 × 7 values.
pub const SMOOTH_RADIUS: usize = 3;
/// Width (px) of the Gaussian the smoothed fit convolves the plane with.
pub const SMOOTH_SIGMA: f32 = 1.0;
/// Newton steps of the smoothed fit at most.
pub const SMOOTH_STEPS: usize = 8;

/// `status` codes (the same numbers as `field::Status`). A peak the window cannot measure
/// (see [`measurable_shift`]) or that the sub-pixel fit cannot place is no correlation too.
pub const STATUS_VALID: u32 = 0;
pub const STATUS_NO_CORRELATION: u32 = 6;

/// Largest sub-pixel correction (px per axis) a fit may make: beyond one pixel the integer
/// peak was not the maximum and the fit extrapolates.
pub const MAX_SUBPIXEL: f32 = 1.0;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct PeakParams {
    pub nx: u32,
    pub ny: u32,
    pub n_windows: u32,
    pub subpixel: u32,
    /// Half-size of the square around the highest peak where the second peak is not sought.
    pub exclusion: u32,
    /// Largest |shift| searched per axis, in pixels; 0 searches the whole plane.
    pub max_shift: u32,
    /// Window size behind each plane (the overlap of the windows at a shift); 0 means the
    /// plane size (circular correlation).
    pub window_x: u32,
    pub window_y: u32,
}

impl PeakParams {
    /// The windows whose overlap the peak neighbourhood is divided by.
    #[inline]
    pub fn window(&self) -> (usize, usize) {
        let pick = |w: u32, n: u32| if w == 0 { n } else { w } as usize;
        (pick(self.window_x, self.nx), pick(self.window_y, self.ny))
    }
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PeakResult {
    /// Displacement of B relative to A, pixels (NaN when there is no correlation).
    pub dx: f32,
    pub dy: f32,
    pub snr: f32,
    /// Highest over second-highest peak; +∞ when no second peak exists.
    pub peak_ratio: f32,
    pub status: u32,
    /// Height of the correlation maximum.
    pub peak: f32,
    pub _pad: [u32; 2],
}

impl PeakResult {
    fn no_correlation() -> Self {
        PeakResult {
            dx: f32::NAN,
            dy: f32::NAN,
            snr: 0.0,
            peak_ratio: 0.0,
            status: STATUS_NO_CORRELATION,
            peak: 0.0,
            _pad: [0; 2],
        }
    }
}

/// Signed shift represented by index `i` of an axis of `n` samples.
#[inline]
pub fn shift_of(i: usize, n: usize) -> i32 {
    ((i + n / 2) % n) as i32 - (n / 2) as i32
}

/// Largest |integer shift| whose 3-point neighbourhood stays inside the shifts an axis of `n`
/// plane samples holds, −n/2 … n/2 − 1: a peak beyond it wraps across the aliasing edge,
/// so the measured displacement is always below n/2 (half the window for circular
/// correlation, the window for linear).
#[inline]
pub fn measurable_shift(n: usize) -> i32 {
    (n / 2) as i32 - 1
}

/// Circular distance between two indices on an axis of `n` samples.
#[inline]
fn circular_distance(a: usize, b: usize, n: usize) -> usize {
    let d = a.abs_diff(b);
    d.min(n - d)
}

thread_local! {
    /// This thread's copy of the plane being fitted, one real value per sample: the searches
    /// read it contiguously (eight values to a vector) instead of every other float.
    static VALUES: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// One workgroup's work: window `k` of the chunk. `plane` is the packed plane `k / 2`.
pub fn fit_window(
    p: &PeakParams,
    plane: &[Complex32],
    stats: &WindowStats,
    k: usize,
) -> PeakResult {
    if stats.is_blank() {
        return PeakResult::no_correlation();
    }
    VALUES.with(|cell| {
        let mut values = cell.borrow_mut();
        values.resize((p.nx * p.ny) as usize, 0.0);
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2.
            return unsafe { fit_avx2(p, plane, k, &mut values) };
        }
        fit(p, plane, k, &mut values, false)
    })
}

/// [`fit`] compiled for AVX2: the same operations in the same order, in wider registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn fit_avx2(
    p: &PeakParams,
    plane: &[Complex32],
    k: usize,
    values: &mut [f32],
) -> PeakResult {
    fit(p, plane, k, values, true)
}

#[inline(always)]
/// `simd`: the CPU has AVX2 (the caller checked).
fn fit(
    p: &PeakParams,
    plane: &[Complex32],
    k: usize,
    values: &mut [f32],
    simd: bool,
) -> PeakResult {
    let (nx, ny) = (p.nx as usize, p.ny as usize);
    // Plane mean and variance over every sample (sample i in lane i mod 8).
    let (sum, sum2) = split_plane(&plane[..nx * ny], k % 2 == 1, values, simd);
    let values = &*values;
    let at = |x: usize, y: usize| values[y * nx + x];

    // Highest value (first index on ties) among the shifts searched.
    let max_shift = p.max_shift as i32;
    let (best, best_i) = if max_shift == 0 {
        first_max(values, 0, (f32::NEG_INFINITY, 0), simd)
    } else {
        let searched = |i: usize, n: usize| shift_of(i, n).abs() <= max_shift;
        let mut found = (f32::NEG_INFINITY, 0);
        for y in (0..ny).filter(|&y| searched(y, ny)) {
            let mut x = 0;
            while x < nx {
                if !searched(x, nx) {
                    x += 1;
                    continue;
                }
                let end = (x..nx).find(|&e| !searched(e, nx)).unwrap_or(nx);
                found = first_max(&values[y * nx + x..y * nx + end], y * nx + x, found, simd);
                x = end;
            }
        }
        found
    };
    let n = (nx * ny) as f64;
    let mean = sum.total() / n;
    let std = (sum2.total() / n - mean * mean).max(0.0).sqrt();
    if best <= 0.0 || !best.is_finite() || std <= 0.0 {
        return PeakResult::no_correlation();
    }
    let (px, py) = (best_i % nx, best_i / nx);
    let (ix, iy) = (shift_of(px, nx), shift_of(py, ny));
    if ix.abs() > measurable_shift(nx) || iy.abs() > measurable_shift(ny) {
        return PeakResult::no_correlation();
    }

    // Second peak: the highest 3×3 local maximum outside the exclusion square. Only values
    // above the highest found so far can raise it, so eight values at a time are passed over
    // at once unless one of them is higher (the maximum does not depend on the order).
    let excl = p.exclusion as usize;
    let mut second = f32::NEG_INFINITY;
    // Neighbours on a circular axis without a division per pixel.
    let before = |i: usize, n: usize| if i == 0 { n - 1 } else { i - 1 };
    let after = |i: usize, n: usize| if i + 1 == n { 0 } else { i + 1 };
    for y in 0..ny {
        let row_excluded = circular_distance(y, py, ny) <= excl;
        let rows = [before(y, ny), y, after(y, ny)];
        let row = &values[y * nx..(y + 1) * nx];
        for (q, chunk) in row.chunks(LANES).enumerate() {
            if !chunk.iter().fold(false, |any, &c| any | (c > second)) {
                continue;
            }
            for (j, &c) in chunk.iter().enumerate() {
                let x = q * LANES + j;
                if row_excluded && circular_distance(x, px, nx) <= excl {
                    continue;
                }
                if c <= second {
                    continue;
                }
                let cols = [before(x, nx), x, after(x, nx)];
                let is_local_max = rows.iter().all(|&r| cols.iter().all(|&q| at(q, r) <= c));
                if is_local_max {
                    second = c;
                }
            }
        }
    }
    let peak_ratio = if second > 0.0 {
        best / second
    } else {
        f32::INFINITY
    };

    peak_result(
        p,
        at,
        Peak {
            best,
            index: (px, py),
            shift: (ix, iy),
            mean,
            std,
            ratio: peak_ratio,
        },
    )
}

/// The highest peak of a plane, as the search found it.
struct Peak {
    best: f32,
    /// Its index (column, row) in the plane.
    index: (usize, usize),
    /// The shift (x, y) that index represents.
    shift: (i32, i32),
    /// The plane's mean and standard deviation.
    mean: f64,
    std: f64,
    /// Highest over second-highest peak.
    ratio: f32,
}

/// The sub-pixel fit at `peak` and the window's result; `at(x, y)` reads the plane.
fn peak_result(p: &PeakParams, at: impl Fn(usize, usize) -> f32, peak: Peak) -> PeakResult {
    let (nx, ny) = (p.nx as usize, p.ny as usize);
    let Peak {
        best,
        index: (px, py),
        shift: (ix, iy),
        mean,
        std,
        ratio: peak_ratio,
    } = peak;
    // 3×3 neighbourhood of the peak, wrapping circularly.
    let mut nb = [[0.0f32; 3]; 3];
    for (j, row) in nb.iter_mut().enumerate() {
        for (i, v) in row.iter_mut().enumerate() {
            *v = at((px + nx + i - 1) % nx, (py + ny + j - 1) % ny);
        }
    }
    // A searched maximum with a higher neighbour sits on the edge of the search radius.
    if nb.iter().flatten().any(|&c| c > best) {
        return PeakResult::no_correlation();
    }
    let (wx, wy) = p.window();
    unbias(&mut nb, ix, iy, wx, wy);
    let (sx, sy) = match p.subpixel {
        SUBPIXEL_GAUSS2D => gauss2d(&nb).unwrap_or_else(|| gauss3(&nb)),
        SUBPIXEL_SMOOTH => {
            let mut wide = [[0.0f32; SMOOTH_N]; SMOOTH_N];
            let r = SMOOTH_RADIUS;
            for (j, row) in wide.iter_mut().enumerate() {
                let y = (py + (r + 1) * ny + j - r) % ny;
                let oy = overlap(iy + j as i32 - r as i32, wy);
                for (i, v) in row.iter_mut().enumerate() {
                    let x = (px + (r + 1) * nx + i - r) % nx;
                    *v = at(x, y) / (oy * overlap(ix + i as i32 - r as i32, wx));
                }
            }
            smoothed_peak(&wide, gauss3(&nb)).unwrap_or_else(|| gauss3(&nb))
        }
        _ => gauss3(&nb),
    };
    if !(sx.abs() < MAX_SUBPIXEL && sy.abs() < MAX_SUBPIXEL) {
        return PeakResult::no_correlation();
    }
    PeakResult {
        dx: ix as f32 + sx,
        dy: iy as f32 + sy,
        snr: ((best as f64 - mean) / std) as f32,
        peak_ratio,
        status: STATUS_VALID,
        peak: best,
        _pad: [0; 2],
    }
}

/// Copies the real (`odd` false) or imaginary parts of `plane` into `values` and returns their
/// lane sums and lane sums of squares (in `f64`), sample i in lane i mod 8.
#[inline(always)]
fn split_plane(plane: &[Complex32], odd: bool, values: &mut [f32], simd: bool) -> (Lanes, Lanes) {
    let values = &mut values[..plane.len()];
    let (mut sum, mut sum2) = (Lanes::default(), Lanes::default());
    #[cfg(target_arch = "x86_64")]
    let done = if simd {
        // SAFETY: the caller found AVX2; the function bounds its accesses.
        unsafe { avx2::split(plane, odd, values, [&mut sum, &mut sum2]) }
    } else {
        0
    };
    #[cfg(not(target_arch = "x86_64"))]
    let done = {
        let _ = simd;
        0
    };
    for (v, c) in values[done..].iter_mut().zip(&plane[done..]) {
        *v = if odd { c.im } else { c.re };
    }
    let mut chunks = values[done..].chunks_exact(LANES);
    for c in &mut chunks {
        let c: &[f32; LANES] = c.try_into().expect("a full chunk");
        sum.add8(c);
        sum2.add8_squares(c);
    }
    for (j, &c) in chunks.remainder().iter().enumerate() {
        sum.add_at(j, c as f64);
        sum2.add_at(j, (c as f64) * (c as f64));
    }
    (sum, sum2)
}

/// The highest of `found` and of `values` (whose first index is `first`), the first index on
/// ties; NaNs are never highest. Each of eight lanes keeps its own highest value, the lanes are
/// merged after: the same answer as one pass in index order.
#[inline(always)]
fn first_max(values: &[f32], first: usize, found: (f32, usize), simd: bool) -> (f32, usize) {
    let mut best = [f32::NEG_INFINITY; LANES];
    let mut at = [0u32; LANES];
    #[cfg(target_arch = "x86_64")]
    let done = if simd {
        // SAFETY: the caller found AVX2; the function bounds its loads.
        unsafe { avx2::lane_max(values, &mut best, &mut at) }
    } else {
        0
    };
    #[cfg(not(target_arch = "x86_64"))]
    let done = {
        let _ = simd;
        0
    };
    let mut chunks = values.chunks_exact(LANES);
    for (q, c) in (&mut chunks).enumerate().skip(done / LANES) {
        for j in 0..LANES {
            let higher = c[j] > best[j];
            best[j] = if higher { c[j] } else { best[j] };
            at[j] = if higher { q as u32 } else { at[j] };
        }
    }
    // Lanes in any order: the highest value, then the lowest index.
    let mut merged = (f32::NEG_INFINITY, usize::MAX);
    for j in 0..LANES {
        let i = at[j] as usize * LANES + j;
        if best[j] > merged.0 || (best[j] == merged.0 && i < merged.1) {
            merged = (best[j], i);
        }
    }
    let tail = values.len() - chunks.remainder().len();
    for (j, &c) in chunks.remainder().iter().enumerate() {
        if c > merged.0 {
            merged = (c, tail + j);
        }
    }
    // Everything here comes after `found` in index order.
    if merged.0 > found.0 {
        (merged.0, first + merged.1)
    } else {
        found
    }
}

/// The plane's split and its highest value eight samples to a vector: the same values compared
/// and summed in the same order, lane by lane, as the scalar loops (no fused multiply-adds).
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{Complex32, Lanes, LANES};
    use std::arch::x86_64::*;

    /// [`super::split_plane`] over the full chunks; returns the samples done.
    ///
    /// # Safety
    /// The CPU must have AVX2 and `values` must be as long as `plane`.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn split(
        plane: &[Complex32],
        odd: bool,
        values: &mut [f32],
        [sum, sum2]: [&mut Lanes; 2],
    ) -> usize {
        let full = plane.len() / LANES * LANES;
        assert!(values.len() >= full);
        let (src, dst) = (plane.as_ptr() as *const f32, values.as_mut_ptr());
        let (s, s2) = (sum.lanes_mut().as_mut_ptr(), sum2.lanes_mut().as_mut_ptr());
        let mut acc = [
            _mm256_loadu_pd(s),
            _mm256_loadu_pd(s.add(4)),
            _mm256_loadu_pd(s2),
            _mm256_loadu_pd(s2.add(4)),
        ];
        for q in (0..full).step_by(LANES) {
            let (v0, v1) = (
                _mm256_loadu_ps(src.add(2 * q)),
                _mm256_loadu_ps(src.add(2 * q + LANES)),
            );
            // Samples 0, 1, 4, 5 | 2, 3, 6, 7, then in order.
            let picked = if odd {
                _mm256_shuffle_ps::<0xDD>(v0, v1)
            } else {
                _mm256_shuffle_ps::<0x88>(v0, v1)
            };
            let v = _mm256_castpd_ps(_mm256_permute4x64_pd::<0xD8>(_mm256_castps_pd(picked)));
            _mm256_storeu_ps(dst.add(q), v);
            let lo = _mm256_cvtps_pd(_mm256_castps256_ps128(v));
            let hi = _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(v));
            acc[0] = _mm256_add_pd(acc[0], lo);
            acc[1] = _mm256_add_pd(acc[1], hi);
            acc[2] = _mm256_add_pd(acc[2], _mm256_mul_pd(lo, lo));
            acc[3] = _mm256_add_pd(acc[3], _mm256_mul_pd(hi, hi));
        }
        _mm256_storeu_pd(s, acc[0]);
        _mm256_storeu_pd(s.add(4), acc[1]);
        _mm256_storeu_pd(s2, acc[2]);
        _mm256_storeu_pd(s2.add(4), acc[3]);
        full
    }

    /// Each lane's highest value (`>`, so NaNs never and ties keep the first) and its chunk
    /// index over the full chunks of `values`, from `best` and `at`; returns the samples done.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn lane_max(
        values: &[f32],
        best: &mut [f32; LANES],
        at: &mut [u32; LANES],
    ) -> usize {
        let full = values.len() / LANES * LANES;
        let mut b = _mm256_loadu_ps(best.as_ptr());
        let mut i = _mm256_castsi256_ps(_mm256_loadu_si256(at.as_ptr() as *const __m256i));
        let mut q = _mm256_setzero_si256();
        let one = _mm256_set1_epi32(1);
        for k in (0..full).step_by(LANES) {
            let v = _mm256_loadu_ps(values.as_ptr().add(k));
            let higher = _mm256_cmp_ps::<_CMP_GT_OQ>(v, b);
            b = _mm256_blendv_ps(b, v, higher);
            i = _mm256_blendv_ps(i, _mm256_castsi256_ps(q), higher);
            q = _mm256_add_epi32(q, one);
        }
        _mm256_storeu_ps(best.as_mut_ptr(), b);
        _mm256_storeu_si256(at.as_mut_ptr() as *mut __m256i, _mm256_castps_si256(i));
        full
    }
}

/// Divides the peak neighbourhood by the expected overlap of the two `nx × ny` windows at each
/// shift, (1 − |sx|/nx)(1 − |sy|/ny), floored at one pixel (shifts of a whole window have no
/// overlap and a zero correlation): fewer pixel pairs overlap at larger shifts, which tilts the peak
/// toward zero and biases the sub-pixel estimate by about −σ²/(w − |d|) otherwise
/// (Raffel et al., Particle Image Velocimetry, §5.4).
pub fn unbias(nb: &mut [[f32; 3]; 3], sx: i32, sy: i32, nx: usize, ny: usize) {
    let weight = |s: i32, n: usize| overlap(s, n);
    for (j, row) in nb.iter_mut().enumerate() {
        let wy = weight(sy + j as i32 - 1, ny);
        for (i, v) in row.iter_mut().enumerate() {
            *v /= wy * weight(sx + i as i32 - 1, nx);
        }
    }
}

/// Fraction of an axis of `n` window pixels that overlaps at shift `s`, at least 1/n.
#[inline]
pub fn overlap(s: i32, n: usize) -> f32 {
    (1.0 - (s.unsigned_abs() as f32) / n as f32).max(1.0 / n as f32)
}

/// Three-point fit through (−1, l), (0, c), (+1, r) around a maximum: Gaussian when all three
/// are positive, parabolic otherwise (the logarithm needs positive values).
#[inline]
pub fn three_point(l: f32, c: f32, r: f32) -> f32 {
    if l > 0.0 && c > 0.0 && r > 0.0 {
        let (ll, lc, lr) = (l.ln(), c.ln(), r.ln());
        let den = ll - 2.0 * lc + lr;
        if den < 0.0 {
            return (ll - lr) / (2.0 * den);
        }
    }
    let den = l - 2.0 * c + r;
    if den < 0.0 {
        (l - r) / (2.0 * den)
    } else {
        0.0
    }
}

/// Separable three-point Gaussian on the 3×3 neighbourhood `nb[row][col]`.
pub fn gauss3(nb: &[[f32; 3]; 3]) -> (f32, f32) {
    (
        three_point(nb[1][0], nb[1][1], nb[1][2]),
        three_point(nb[0][1], nb[1][1], nb[2][1]),
    )
}

/// Least-squares fit of ln C = a0 + a1·x + a2·y + a3·x² + a4·xy + a5·y² over the 3×3
/// neighbourhood (Nobach & Honkanen 2005). On this stencil the basis (1, x, y, x² − ⅔, xy,
/// y² − ⅔) is orthogonal, so each coefficient is one weighted sum. `None` when a value is not
/// positive or the fitted surface has no maximum within one pixel.
pub fn gauss2d(nb: &[[f32; 3]; 3]) -> Option<(f32, f32)> {
    let (mut a1, mut a2, mut a3, mut a4, mut a5) = (0.0f32, 0.0f32, 0.0f32, 0.0f32, 0.0f32);
    for (j, row) in nb.iter().enumerate() {
        for (i, &c) in row.iter().enumerate() {
            if c <= 0.0 {
                return None;
            }
            let l = c.ln();
            let (x, y) = (i as f32 - 1.0, j as f32 - 1.0);
            a1 += x * l;
            a2 += y * l;
            a3 += (x * x - 2.0 / 3.0) * l;
            a4 += x * y * l;
            a5 += (y * y - 2.0 / 3.0) * l;
        }
    }
    let (a1, a2, a3, a4, a5) = (a1 / 6.0, a2 / 6.0, a3 / 2.0, a4 / 4.0, a5 / 2.0);
    let det = 4.0 * a3 * a5 - a4 * a4;
    if !(a3 < 0.0 && a5 < 0.0 && det > 0.0) {
        return None;
    }
    let dx = (a4 * a2 - 2.0 * a5 * a1) / det;
    let dy = (a4 * a1 - 2.0 * a3 * a2) / det;
    (dx.abs() <= 1.0 && dy.abs() <= 1.0).then_some((dx, dy))
}

/// Side of the smoothed fit's neighbourhood.
pub const SMOOTH_N: usize = 2 * SMOOTH_RADIUS + 1;

/// The maximum of the correlation plane convolved with a Gaussian of σ = [`SMOOTH_SIGMA`],
/// F(x, y) = Σ C(i, j)·g(x − i)·g(y − j) over the 7 × 7 neighbourhood `nb[row][col]` (centre
/// at index 3), by Newton steps from `start`. When frame B's window is frame A's moved by s,
/// C(k) samples A's auto-correlation at k − s, and F is that auto-correlation's (even, so
/// largest at zero) convolution with g, centred on s up to the aliasing of g (g's spectrum is
/// 0.7 % at the Nyquist frequency): whatever the peak's shape — narrow, tilted, not Gaussian, as
/// a real texture's is — the estimate is not drawn to whole pixels, which a three-point fit of
/// a non-Gaussian peak is. `None` when the smoothed plane has no maximum within one pixel.
pub fn smoothed_peak(nb: &[[f32; SMOOTH_N]; SMOOTH_N], start: (f32, f32)) -> Option<(f32, f32)> {
    let inv_s2 = 1.0 / (SMOOTH_SIGMA * SMOOTH_SIGMA);
    // g, g′ and g″ at x − k for the neighbourhood's offsets k = −3 … 3.
    let taps = |x: f32| {
        let mut t = [[0.0f32; 3]; SMOOTH_N];
        for (k, w) in t.iter_mut().enumerate() {
            let d = x - (k as f32 - SMOOTH_RADIUS as f32);
            let g = (-0.5 * d * d * inv_s2).exp();
            *w = [g, -d * inv_s2 * g, (d * d * inv_s2 - 1.0) * inv_s2 * g];
        }
        t
    };
    let (mut x, mut y) = (start.0.clamp(-0.5, 0.5), start.1.clamp(-0.5, 0.5));
    for _ in 0..SMOOTH_STEPS {
        let (tx, ty) = (taps(x), taps(y));
        // [Fx, Fy, Fxx, Fxy, Fyy]
        let mut f = [0.0f32; 5];
        for (row, wy) in nb.iter().zip(&ty) {
            let mut r = [0.0f32; 3];
            for (&c, wx) in row.iter().zip(&tx) {
                r[0] += c * wx[0];
                r[1] += c * wx[1];
                r[2] += c * wx[2];
            }
            f[0] += r[1] * wy[0];
            f[1] += r[0] * wy[1];
            f[2] += r[2] * wy[0];
            f[3] += r[1] * wy[1];
            f[4] += r[0] * wy[2];
        }
        let [fx, fy, fxx, fxy, fyy] = f;
        let det = fxx * fyy - fxy * fxy;
        if !(fxx < 0.0 && det > 0.0) {
            return None;
        }
        let step_x = ((fxy * fy - fyy * fx) / det).clamp(-0.5, 0.5);
        let step_y = ((fxy * fx - fxx * fy) / det).clamp(-0.5, 0.5);
        x += step_x;
        y += step_y;
        if step_x.abs().max(step_y.abs()) < 1e-5 {
            break;
        }
    }
    (x.abs() < MAX_SUBPIXEL && y.abs() < MAX_SUBPIXEL && x.is_finite() && y.is_finite())
        .then_some((x, y))
}

/// The whole dispatch.
pub fn run(
    p: &PeakParams,
    planes: &[Complex32],
    stats: &[WindowStats],
    results: &mut [PeakResult],
) {
    let size = (p.nx * p.ny) as usize;
    for (k, out) in results.iter_mut().take(p.n_windows as usize).enumerate() {
        let plane = &planes[(k / 2) * size..(k / 2 + 1) * size];
        *out = fit_window(p, plane, &stats[k], k);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gaussian_nb(x0: f32, y0: f32, s: f32, amp: f32) -> [[f32; 3]; 3] {
        let mut nb = [[0.0; 3]; 3];
        for (j, row) in nb.iter_mut().enumerate() {
            for (i, v) in row.iter_mut().enumerate() {
                let (x, y) = (i as f32 - 1.0 - x0, j as f32 - 1.0 - y0);
                *v = amp * (-(x * x + y * y) / (2.0 * s * s)).exp();
            }
        }
        nb
    }

    #[test]
    fn both_fits_recover_a_sampled_gaussian_exactly() {
        for &(x0, y0) in &[(0.31f32, -0.27f32), (-0.45, 0.12), (0.0, 0.49)] {
            let nb = gaussian_nb(x0, y0, 1.3, 50.0);
            let (gx, gy) = gauss3(&nb);
            assert!(
                (gx - x0).abs() < 1e-4 && (gy - y0).abs() < 1e-4,
                "{gx} {gy}"
            );
            let (hx, hy) = gauss2d(&nb).unwrap();
            assert!(
                (hx - x0).abs() < 1e-4 && (hy - y0).abs() < 1e-4,
                "{hx} {hy}"
            );
        }
    }

    #[test]
    fn gauss2d_handles_an_elliptic_tilted_peak() {
        // ln C = −(x'² / 2σ1² + y'² / 2σ2²) in axes rotated by 30°, centred at (0.2, −0.3).
        let (x0, y0, t) = (0.2f32, -0.3f32, std::f32::consts::FRAC_PI_6);
        let mut nb = [[0.0; 3]; 3];
        for (j, row) in nb.iter_mut().enumerate() {
            for (i, v) in row.iter_mut().enumerate() {
                let (x, y) = (i as f32 - 1.0 - x0, j as f32 - 1.0 - y0);
                let (xr, yr) = (x * t.cos() + y * t.sin(), -x * t.sin() + y * t.cos());
                *v = (-(xr * xr) / 2.0 - (yr * yr) / 0.8).exp();
            }
        }
        let (hx, hy) = gauss2d(&nb).unwrap();
        assert!(
            (hx - x0).abs() < 1e-4 && (hy - y0).abs() < 1e-4,
            "{hx} {hy}"
        );
    }

    #[test]
    fn non_positive_values_fall_back_without_nan() {
        let nb = [[-1.0, 0.0, -2.0], [-0.5, 4.0, 1.0], [0.0, 2.0, 0.0]];
        assert!(gauss2d(&nb).is_none());
        let (x, y) = gauss3(&nb);
        assert!(x.is_finite() && y.is_finite() && x.abs() <= 0.5 && y.abs() <= 0.5);
    }

    #[test]
    fn shifts_wrap_circularly() {
        assert_eq!(shift_of(0, 32), 0);
        assert_eq!(shift_of(15, 32), 15);
        assert_eq!(shift_of(16, 32), -16);
        assert_eq!(shift_of(31, 32), -1);
        assert_eq!(shift_of(2, 5), 2);
        assert_eq!(shift_of(3, 5), -2);
    }

    /// The search as it was written first, sample by sample from the packed plane.
    fn naive_fit(p: &PeakParams, plane: &[Complex32], stats: &WindowStats, k: usize) -> PeakResult {
        if stats.is_blank() {
            return PeakResult::no_correlation();
        }
        let (nx, ny) = (p.nx as usize, p.ny as usize);
        let value = |i: usize| {
            if k.is_multiple_of(2) {
                plane[i].re
            } else {
                plane[i].im
            }
        };
        let at = |x: usize, y: usize| value(y * nx + x);
        let max_shift = p.max_shift as i32;
        let searched = |x: usize, y: usize| {
            max_shift == 0
                || (shift_of(x, nx).abs() <= max_shift && shift_of(y, ny).abs() <= max_shift)
        };

        // Highest value (first index on ties), plane mean and variance.
        let (mut best, mut best_i) = (f32::NEG_INFINITY, 0usize);
        let (mut sum, mut sum2) = (Lanes::default(), Lanes::default());
        for i in 0..nx * ny {
            let c = value(i);
            sum.add_at(i, c as f64);
            sum2.add_at(i, (c as f64) * (c as f64));
            if c > best && searched(i % nx, i / nx) {
                best = c;
                best_i = i;
            }
        }
        let n = (nx * ny) as f64;
        let mean = sum.total() / n;
        let std = (sum2.total() / n - mean * mean).max(0.0).sqrt();
        if best <= 0.0 || !best.is_finite() || std <= 0.0 {
            return PeakResult::no_correlation();
        }
        let (px, py) = (best_i % nx, best_i / nx);
        let (ix, iy) = (shift_of(px, nx), shift_of(py, ny));
        if ix.abs() > measurable_shift(nx) || iy.abs() > measurable_shift(ny) {
            return PeakResult::no_correlation();
        }

        // Second peak: the highest 3×3 local maximum outside the exclusion square.
        let excl = p.exclusion as usize;
        let mut second = f32::NEG_INFINITY;
        // Neighbours on a circular axis without a division per pixel.
        let before = |i: usize, n: usize| if i == 0 { n - 1 } else { i - 1 };
        let after = |i: usize, n: usize| if i + 1 == n { 0 } else { i + 1 };
        for y in 0..ny {
            let row_excluded = circular_distance(y, py, ny) <= excl;
            let rows = [before(y, ny), y, after(y, ny)];
            for x in 0..nx {
                if row_excluded && circular_distance(x, px, nx) <= excl {
                    continue;
                }
                let c = at(x, y);
                if c <= second {
                    continue;
                }
                let cols = [before(x, nx), x, after(x, nx)];
                let is_local_max = rows.iter().all(|&r| cols.iter().all(|&q| at(q, r) <= c));
                if is_local_max {
                    second = c;
                }
            }
        }
        let peak_ratio = if second > 0.0 {
            best / second
        } else {
            f32::INFINITY
        };

        peak_result(
            p,
            at,
            Peak {
                best,
                index: (px, py),
                shift: (ix, iy),
                mean,
                std,
                ratio: peak_ratio,
            },
        )
    }

    #[test]
    fn searches_match_the_sample_by_sample_kernel_to_the_bit() {
        use crate::kernels_cpu::fft::tests::seeded;
        let stats = WindowStats {
            mean_a: 1.0,
            mean_b: 1.0,
            var_a: 1.0,
            var_b: 1.0,
        };
        let mut cases = 0;
        for (nx, ny) in [(8, 8), (20, 20), (13, 10), (32, 32), (64, 48), (128, 128)] {
            let n = nx * ny;
            for seed in 0..12u64 {
                let noise = seeded(n, seed * 31 + n as u64);
                // A peak somewhere (at the edge of the plane too), quantised noise with ties
                // (among the highest values as well), negatives, NaN and infinities.
                let mut plane: Vec<Complex32> = noise
                    .iter()
                    .map(|c| match seed % 4 {
                        0 => Complex32::new((c.re * 8.0).round(), (c.im * 8.0).round()),
                        1 => *c,
                        2 => Complex32::new(c.re - 1.0, c.im * c.im),
                        _ => Complex32::new((c.re * 3.0).round() + 2.0, c.im),
                    })
                    .collect();
                let peak = (seed as usize * 7919) % n;
                plane[peak] = Complex32::new(50.0, 60.0);
                plane[(peak + 1) % n].re = 40.0;
                plane[(peak + nx) % n].im = 30.0;
                if seed == 5 {
                    plane[n / 3] = Complex32::new(50.0, 60.0);
                }
                if seed == 7 {
                    plane[n / 2] = Complex32::new(f32::NAN, f32::INFINITY);
                }
                for max_shift in [0, 1, 3, 40] {
                    for exclusion in [0, 2, 5] {
                        for subpixel in [SUBPIXEL_GAUSS3, SUBPIXEL_GAUSS2D, SUBPIXEL_SMOOTH] {
                            let p = PeakParams {
                                nx: nx as u32,
                                ny: ny as u32,
                                n_windows: 2,
                                subpixel,
                                exclusion,
                                max_shift,
                                window_x: 0,
                                window_y: 0,
                            };
                            for k in 0..2 {
                                let got = fit_window(&p, &plane, &stats, k);
                                let want = naive_fit(&p, &plane, &stats, k);
                                // The loops without AVX2 too.
                                let scalar = fit(&p, &plane, k, &mut vec![0.0; n], false);
                                assert_eq!(bytemuck::bytes_of(&scalar), bytemuck::bytes_of(&want));
                                assert_eq!(
                                    bytemuck::bytes_of(&got),
                                    bytemuck::bytes_of(&want),
                                    "{nx}x{ny} seed {seed} max_shift {max_shift} k {k}"
                                );
                                cases += usize::from(got.status == STATUS_VALID);
                            }
                        }
                    }
                }
            }
        }
        assert!(cases > 1000, "{cases} valid fits");
    }
}
