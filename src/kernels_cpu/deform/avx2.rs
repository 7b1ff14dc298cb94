//! The row loop eight pixels at a time. A block is done in registers when the taps of its
//! pixels are inside the image buffer's rows and their integer sample positions span at most two columns
//! (relative to the pixels) and two rows — a smooth predictor, almost everywhere; then each
//! lane loads its taps from five shifted rows and columns picked per lane, and sums them in
//! the order of [`sample_as`] without fused multiply-adds, so the result is the same to the
//! bit. Where all lanes share their column offset (row), the extra column (row) and the picks
//! between neighbours are skipped: a smooth predictor's blocks mostly do. Other blocks and the
//! row's tail go pixel by pixel.

use super::*;
use std::arch::x86_64::*;

const LANES: usize = 8;

/// # Safety
/// The CPU must have AVX2 and `image` must hold `p.width × p.image_rows` samples.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn deform_row<const INTERP: u32>(
    p: &DeformParams,
    image: &[f32],
    pu: &[f32],
    pv: &[f32],
    y: f32,
    row: &mut [f32],
) {
    let w = row.len();
    let full = w / LANES * LANES;
    for x0 in (0..full).step_by(LANES) {
        let out = &mut row[x0..x0 + LANES];
        if !block::<INTERP>(
            p,
            image,
            &pu[x0..x0 + LANES],
            &pv[x0..x0 + LANES],
            x0,
            y,
            out,
        ) {
            deform_pixels::<INTERP>(p, image, pu, pv, y, x0, out);
        }
    }
    deform_pixels::<INTERP>(p, image, pu, pv, y, full, &mut row[full..]);
}

#[target_feature(enable = "avx2")]
unsafe fn hmin(v: __m256i) -> i32 {
    let m = _mm256_min_epi32(v, _mm256_permute2x128_si256(v, v, 1));
    let m = _mm256_min_epi32(m, _mm256_shuffle_epi32(m, 0b01_00_11_10));
    _mm256_cvtsi256_si32(_mm256_min_epi32(m, _mm256_shuffle_epi32(m, 0b10_11_00_01)))
}

#[target_feature(enable = "avx2")]
unsafe fn hmax(v: __m256i) -> i32 {
    let m = _mm256_max_epi32(v, _mm256_permute2x128_si256(v, v, 1));
    let m = _mm256_max_epi32(m, _mm256_shuffle_epi32(m, 0b01_00_11_10));
    _mm256_cvtsi256_si32(_mm256_max_epi32(m, _mm256_shuffle_epi32(m, 0b10_11_00_01)))
}

/// Weights of every lane, tap-major, from the scalar weight function.
#[target_feature(enable = "avx2")]
unsafe fn weights_of<const N: usize>(t: __m256, f: impl Fn(f32) -> [f32; N]) -> [__m256; N] {
    let mut ts = [0.0f32; LANES];
    _mm256_storeu_ps(ts.as_mut_ptr(), t);
    let w: [[f32; N]; LANES] = std::array::from_fn(|k| f(ts[k]));
    std::array::from_fn(|a| {
        let lane: [f32; LANES] = std::array::from_fn(|k| w[k][a]);
        _mm256_loadu_ps(lane.as_ptr())
    })
}

/// [`bspline_weights`] with the same operations, eight lanes at once.
#[target_feature(enable = "avx2")]
unsafe fn bspline_weights8(t: __m256) -> [__m256; 4] {
    let sixth = _mm256_set1_ps(1.0 / 6.0);
    let half = _mm256_set1_ps(0.5);
    let t2 = _mm256_mul_ps(t, t);
    let t3 = _mm256_mul_ps(t2, t);
    let w3 = _mm256_mul_ps(sixth, t3);
    let w0 = _mm256_sub_ps(
        _mm256_add_ps(sixth, _mm256_mul_ps(half, _mm256_sub_ps(t2, t))),
        w3,
    );
    let w1 = _mm256_add_ps(
        _mm256_sub_ps(_mm256_set1_ps(2.0 / 3.0), t2),
        _mm256_mul_ps(half, t3),
    );
    let w2 = _mm256_sub_ps(
        _mm256_sub_ps(_mm256_sub_ps(_mm256_set1_ps(1.0), w0), w1),
        w3,
    );
    [w0, w1, w2, w3]
}

/// One block (see the module); false, with `out` untouched, when it cannot be done here.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn block<const INTERP: u32>(
    p: &DeformParams,
    image: &[f32],
    pu: &[f32],
    pv: &[f32],
    x0: usize,
    y: f32,
    out: &mut [f32],
) -> bool {
    let w = p.width as i32;
    let (lo, hi) = p.image_band();
    let f = _mm256_set1_ps(p.factor);
    let iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let xs = _mm256_add_epi32(_mm256_set1_epi32(x0 as i32), iota);
    let sx = _mm256_add_ps(
        _mm256_cvtepi32_ps(xs),
        _mm256_mul_ps(f, _mm256_loadu_ps(pu.as_ptr())),
    );
    let sy = _mm256_add_ps(
        _mm256_set1_ps(y),
        _mm256_mul_ps(f, _mm256_loadu_ps(pv.as_ptr())),
    );
    let (fx, fy) = (_mm256_floor_ps(sx), _mm256_floor_ps(sy));
    let (tx, ty) = (_mm256_sub_ps(sx, fx), _mm256_sub_ps(sy, fy));
    // Integer columns relative to the lanes' pixels, and rows. Positions beyond i32 (or
    // NaN) convert to i32::MIN and fail the bounds test below.
    let ox = _mm256_sub_epi32(_mm256_cvttps_epi32(fx), xs);
    let iy = _mm256_cvttps_epi32(fy);
    let (ox_lo, ox_hi, iy_lo, iy_hi) = (hmin(ox), hmax(ox), hmin(iy), hmax(iy));
    // Taps before the sample position, and taps in all.
    let (taps, before) = match INTERP {
        INTERP_BILINEAR => (2, 0),
        INTERP_BSPLINE5 => (6, 2),
        _ => (4, 1),
    };
    let c0 = (x0 as i32).wrapping_add(ox_lo).wrapping_sub(before);
    let r0 = iy_lo.wrapping_sub(before);
    let spans_ok = (ox_hi as i64 - ox_lo as i64) <= 1 && (iy_hi as i64 - iy_lo as i64) <= 1;
    if !spans_ok
        || c0 < 0
        || (r0 as i64) < lo
        || c0 as i64 + taps as i64 + LANES as i64 > w as i64
        || r0 as i64 + taps as i64 + 1 > hi
    {
        return false;
    }
    // Lanes one column (row) further than the block's lowest.
    let selx = _mm256_castsi256_ps(_mm256_cmpgt_epi32(ox, _mm256_set1_epi32(ox_lo)));
    let sely = _mm256_castsi256_ps(_mm256_cmpgt_epi32(iy, _mm256_set1_epi32(iy_lo)));
    let (c0, r0, w) = (c0 as usize, (r0 as i64 - lo) as usize, w as usize);
    let base = image.as_ptr().add(r0 * w + c0);
    // The pixel `c` columns right of each lane's first tap column, in row r0 + r of the
    // image buffer; inside the band by the test above.
    let load = |r: usize, c: usize| _mm256_loadu_ps(base.add(r * w + c));
    let pick = |sel: __m256, lo: __m256, hi: __m256| _mm256_blendv_ps(lo, hi, sel);
    let one = _mm256_set1_ps(1.0);
    let spread = (ox_hi != ox_lo, iy_hi != iy_lo);
    let result = if INTERP == INTERP_BILINEAR {
        let rows: [__m256; 3] = std::array::from_fn(|r| {
            let (l0, l1, l2) = (load(r, 0), load(r, 1), load(r, 2));
            let (a, b) = (pick(selx, l0, l1), pick(selx, l1, l2));
            _mm256_add_ps(
                _mm256_mul_ps(a, _mm256_sub_ps(one, tx)),
                _mm256_mul_ps(b, tx),
            )
        });
        let top = pick(sely, rows[0], rows[1]);
        let bottom = pick(sely, rows[1], rows[2]);
        _mm256_add_ps(
            _mm256_mul_ps(top, _mm256_sub_ps(one, ty)),
            _mm256_mul_ps(bottom, ty),
        )
    } else if INTERP == INTERP_BSPLINE5 {
        let (wx, wy) = (
            weights_of(tx, bspline5_weights),
            weights_of(ty, bspline5_weights),
        );
        taps_by_spread(spread, &wx, &wy, selx, sely, load)
    } else {
        let (wx, wy) = if INTERP == INTERP_BICUBIC {
            (weights_of(tx, keys_weights), weights_of(ty, keys_weights))
        } else {
            (bspline_weights8(tx), bspline_weights8(ty))
        };
        taps_by_spread(spread, &wx, &wy, selx, sely, load)
    };
    _mm256_storeu_ps(out.as_mut_ptr(), result);
    true
}

/// [`spline_taps`] for a block whose lanes span two columns (rows) where `spread` says so.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn taps_by_spread<const N: usize>(
    spread: (bool, bool),
    wx: &[__m256; N],
    wy: &[__m256; N],
    selx: __m256,
    sely: __m256,
    load: impl Fn(usize, usize) -> __m256 + Copy,
) -> __m256 {
    match spread {
        (false, false) => spline_taps::<N, false, false>(wx, wy, selx, sely, load),
        (false, true) => spline_taps::<N, false, true>(wx, wy, selx, sely, load),
        (true, false) => spline_taps::<N, true, false>(wx, wy, selx, sely, load),
        (true, true) => spline_taps::<N, true, true>(wx, wy, selx, sely, load),
    }
}

/// The N × N taps of every lane: per column the N taps across y (rows picked by `sely` where
/// `SPREAD_Y`, else the block's first), then the N columns across x (picked by `selx` where
/// `SPREAD_X`), summed in the order of the scalar code. A pick whose lanes all take the lower
/// neighbour is that neighbour, so skipping it changes no bit.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn spline_taps<const N: usize, const SPREAD_X: bool, const SPREAD_Y: bool>(
    wx: &[__m256; N],
    wy: &[__m256; N],
    selx: __m256,
    sely: __m256,
    load: impl Fn(usize, usize) -> __m256,
) -> __m256 {
    let pick = |sel: __m256, lo: __m256, hi: __m256| _mm256_blendv_ps(lo, hi, sel);
    let mut cols = [_mm256_setzero_ps(); 7];
    let columns = if SPREAD_X { N + 1 } else { N };
    for (c, acc) in cols.iter_mut().enumerate().take(columns) {
        if SPREAD_Y {
            let mut lo = load(0, c);
            for (b, &w) in wy.iter().enumerate() {
                let hi = load(b + 1, c);
                *acc = _mm256_add_ps(*acc, _mm256_mul_ps(w, pick(sely, lo, hi)));
                lo = hi;
            }
        } else {
            for (b, &w) in wy.iter().enumerate() {
                *acc = _mm256_add_ps(*acc, _mm256_mul_ps(w, load(b, c)));
            }
        }
    }
    let col = |a: usize| {
        if SPREAD_X {
            pick(selx, cols[a], cols[a + 1])
        } else {
            cols[a]
        }
    };
    let mut sum = _mm256_mul_ps(wx[0], col(0));
    for (a, &w) in wx.iter().enumerate().skip(1) {
        sum = _mm256_add_ps(sum, _mm256_mul_ps(w, col(a)));
    }
    sum
}
