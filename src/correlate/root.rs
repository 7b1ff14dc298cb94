//! The m-th root of the correlation-based correction's plane products, element by element.
//! `f32::powf` is not vectorised: over 5 × 5 planes at 32/16 it is a root per element of
//! every window's plane. The root here is exp2(log2(p) / m) from a short series
//! in plain arithmetic that the compiler vectorises (eight lanes with AVX2), within 1e-6 of
//! `powf` relative, subnormal products included; the Gaussian fit reads logarithms, so such
//! differences move a peak by about 1e-7 px.

use crate::kernels_cpu::Complex32;

/// `out[i] = p^(1/m)` (real part; 0 where p ≤ 0) for each product `p` in `[0, 1]`.
pub fn roots_into(products: &mut [f32], m: usize, out: &mut [Complex32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2.
        unsafe { roots_avx2(products, m) };
    } else {
        roots_in(products, m);
    }
    #[cfg(not(target_arch = "x86_64"))]
    roots_in(products, m);
    for (c, &v) in out.iter_mut().zip(products.iter()) {
        *c = Complex32::new(v, 0.0);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn roots_avx2(values: &mut [f32], m: usize) {
    roots_in(values, m)
}

#[inline(always)]
fn roots_in(values: &mut [f32], m: usize) {
    let (mi, r) = (m as i32, 1.0 / m as f32);
    for v in values.iter_mut() {
        *v = root(*v, mi, r);
    }
}

/// p^(1/m) for p in [0, 1] (`r` = 1/m as f32): branch-free so that a loop of it vectorises.
#[inline(always)]
fn root(p: f32, m: i32, r: f32) -> f32 {
    // Subnormal products are scaled into the normal range first (2^64), and the exponent
    // corrected after.
    let tiny = p < f32::MIN_POSITIVE;
    let q = if tiny {
        p * 18_446_744_073_709_551_616.0
    } else {
        p
    };
    let bits = q.to_bits() as i32;
    let e = ((bits >> 23) & 0xff) - 127 - if tiny { 64 } else { 0 };
    // q = 2^e · x with x in [√½, √2), so that the series below converges fast.
    let x = f32::from_bits(((bits & 0x007f_ffff) | 0x3f80_0000) as u32);
    let high = x > std::f32::consts::SQRT_2;
    let x = if high { x * 0.5 } else { x };
    let e = e + high as i32;
    // ln x = 2 atanh(s), s = (x − 1)/(x + 1), |s| ≤ 0.172: five terms leave 4e-10.
    let s = (x - 1.0) / (x + 1.0);
    let s2 = s * s;
    let series = 1.0 + s2 * (1.0 / 3.0 + s2 * (0.2 + s2 * (1.0 / 7.0 + s2 * (1.0 / 9.0))));
    let log2x = 2.0 * s * series * std::f32::consts::LOG2_E;
    // log2(p)/m = k + (rest + log2 x)/m with whole k and rest = e − k·m exact in integers, so
    // f32 keeps the small part to full precision whatever e is (down to −213).
    // SAFETY (both casts): |e·r| ≤ 213 and |t ± ½| < 2 for any bits of p, far inside i32; the unchecked cast
    // vectorises where `as` (saturating, NaN to 0) does not.
    let k: i32 = unsafe { (e as f32 * r).to_int_unchecked() };
    let t = (e - k * m) as f32 * r + log2x * r;
    // 2^t = 2^n · e^(f ln 2), n the whole number nearest t, |f ln 2| ≤ 0.347: the Taylor
    // series to the 7th power leaves 6e-9.
    let j: i32 = unsafe { (t + if t < 0.0 { -0.5 } else { 0.5 }).to_int_unchecked() };
    let g = (t - j as f32) * std::f32::consts::LN_2;
    let exp = 1.0
        + g * (1.0
            + g * (0.5
                + g * (1.0 / 6.0
                    + g * (1.0 / 24.0
                        + g * (1.0 / 120.0 + g * (1.0 / 720.0 + g * (1.0 / 5040.0)))))));
    let scale = f32::from_bits((((k + j) + 127).max(1) as u32) << 23);
    if p > 0.0 {
        exp * scale
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_match_powf_over_the_whole_range_of_products() {
        // Every exponent of f32 from the smallest subnormal to 1, with pseudo-random mantissas,
        // and each member count of the 3 × 3 and 5 × 5 blocks.
        let mut products = vec![0.0f32, -0.5, 1.0, f32::MIN_POSITIVE, 1e-45];
        let mut state = 0x9e37_79b9u32;
        for bits in (1u32..0x3f80_0000).step_by(4099) {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            products.push(f32::from_bits(bits ^ (state & 0x7f)));
        }
        for m in 2..=25 {
            let mut out = vec![Complex32::new(0.0, 0.0); products.len()];
            roots_into(&mut products.clone(), m, &mut out);
            for (&p, c) in products.iter().zip(&out) {
                let want = if p > 0.0 {
                    (p as f64).powf(1.0 / m as f64)
                } else {
                    0.0
                };
                let err = (c.re as f64 - want).abs();
                assert!(err <= 1e-6 * want, "{p:e}^(1/{m}): {} against {want}", c.re);
                assert_eq!(c.im, 0.0);
            }
        }
    }
}
