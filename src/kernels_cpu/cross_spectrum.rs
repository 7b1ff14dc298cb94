//! Twin of `shaders/cross_spectrum.wgsl`: separates the spectra of windows A and B from the
//! spectrum Z of z = a + i·b by conjugate symmetry, forms the cross spectrum S = conj(FA)·FB
//! (whose inverse is the circular correlation Σ a(x)·b(x + s)), and packs the cross spectra of
//! two windows into one plane P = S₀ + i·S₁: both correlations are real, so one inverse FFT
//! returns window 2p in the real part and window 2p + 1 in the imaginary part.
//!
//! Bindings: 0 `params` (uniform [`SpectrumParams`]), 1 `spectra` (storage, `n_windows`
//! planes), 2 `packed` (storage, `ceil(n_windows / 2)` planes). Planes are `ny × nx`, row-major.

use super::Complex32;
use bytemuck::{Pod, Zeroable};

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct SpectrumParams {
    pub nx: u32,
    pub ny: u32,
    pub n_windows: u32,
    pub _pad: u32,
}

/// S[k] = conj(FA[k])·FB[k] with FA = (Z[k] + conj Z[−k]) / 2 and FB = (Z[k] − conj Z[−k]) / 2i.
#[inline]
pub fn cross_term(zk: Complex32, zneg: Complex32) -> Complex32 {
    let zc = zneg.conj();
    let fa = (zk + zc) * 0.5;
    let d = zk - zc;
    // d / 2i = −i·d / 2
    let fb = Complex32::new(d.im * 0.5, -d.re * 0.5);
    fa.conj() * fb
}

/// One invocation per frequency of pair `pair`: writes packed plane `out` from the spectra of
/// windows 2·pair and 2·pair + 1 (`second` is `None` when the chunk has an odd window count).
pub fn pack_pair(
    p: &SpectrumParams,
    first: &[Complex32],
    second: Option<&[Complex32]>,
    out: &mut [Complex32],
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2.
        return unsafe { pack_avx2(p, first, second, out) };
    }
    pack(p, first, second, out)
}

/// [`pack`] compiled for AVX2: the same operations in the same order, in wider registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn pack_avx2(
    p: &SpectrumParams,
    first: &[Complex32],
    second: Option<&[Complex32]>,
    out: &mut [Complex32],
) {
    pack(p, first, second, out)
}

#[inline(always)]
fn pack(
    p: &SpectrumParams,
    first: &[Complex32],
    second: Option<&[Complex32]>,
    out: &mut [Complex32],
) {
    let (nx, ny) = (p.nx as usize, p.ny as usize);
    // −k mod n without a division per frequency.
    let negate = |k: usize, n: usize| if k == 0 { 0 } else { n - k };
    for ky in 0..ny {
        let nky = negate(ky, ny);
        let (row, neg_row) = (&first[ky * nx..][..nx], &first[nky * nx..][..nx]);
        let out = &mut out[ky * nx..][..nx];
        // Frequency kx pairs with nx − kx: after kx = 0, a row read forwards against one read
        // backwards, which vectorises.
        let (out0, out_rest) = out.split_at_mut(1);
        match second {
            Some(z) => {
                let (row1, neg_row1) = (&z[ky * nx..][..nx], &z[nky * nx..][..nx]);
                let term = |a: Complex32, an: Complex32, b: Complex32, bn: Complex32| {
                    let s0 = cross_term(a, an);
                    let s1 = cross_term(b, bn);
                    // s0 + i·s1
                    Complex32::new(s0.re - s1.im, s0.im + s1.re)
                };
                out0[0] = term(row[0], neg_row[0], row1[0], neg_row1[0]);
                for ((o, (&a, &an)), (&b, &bn)) in out_rest
                    .iter_mut()
                    .zip(row[1..].iter().zip(neg_row[1..].iter().rev()))
                    .zip(row1[1..].iter().zip(neg_row1[1..].iter().rev()))
                {
                    *o = term(a, an, b, bn);
                }
            }
            None => {
                // s0 + i·0: the same operations as with a zero second spectrum.
                let term = |a: Complex32, an: Complex32| {
                    let s0 = cross_term(a, an);
                    Complex32::new(s0.re - 0.0, s0.im + 0.0)
                };
                out0[0] = term(row[0], neg_row[0]);
                for (o, (&a, &an)) in out_rest
                    .iter_mut()
                    .zip(row[1..].iter().zip(neg_row[1..].iter().rev()))
                {
                    *o = term(a, an);
                }
            }
        }
    }
}

/// The whole dispatch.
pub fn run(p: &SpectrumParams, spectra: &[Complex32], packed: &mut [Complex32]) {
    let size = (p.nx * p.ny) as usize;
    let n = p.n_windows as usize;
    for (pair, out) in packed
        .chunks_exact_mut(size)
        .take(n.div_ceil(2))
        .enumerate()
    {
        let first = &spectra[2 * pair * size..(2 * pair + 1) * size];
        let second =
            (2 * pair + 1 < n).then(|| &spectra[(2 * pair + 1) * size..(2 * pair + 2) * size]);
        pack_pair(p, first, second, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels_cpu::fft::tests::seeded;

    /// The kernel one frequency at a time, −k mod n per frequency.
    fn naive(
        p: &SpectrumParams,
        first: &[Complex32],
        second: Option<&[Complex32]>,
        out: &mut [Complex32],
    ) {
        let (nx, ny) = (p.nx as usize, p.ny as usize);
        let negate = |k: usize, n: usize| if k == 0 { 0 } else { n - k };
        for ky in 0..ny {
            let nky = negate(ky, ny);
            let (row, neg_row) = (&first[ky * nx..][..nx], &first[nky * nx..][..nx]);
            let out = &mut out[ky * nx..][..nx];
            match second {
                Some(z) => {
                    let (row1, neg_row1) = (&z[ky * nx..][..nx], &z[nky * nx..][..nx]);
                    for kx in 0..nx {
                        let nkx = negate(kx, nx);
                        let s0 = cross_term(row[kx], neg_row[nkx]);
                        let s1 = cross_term(row1[kx], neg_row1[nkx]);
                        // s0 + i·s1
                        out[kx] = Complex32::new(s0.re - s1.im, s0.im + s1.re);
                    }
                }
                None => {
                    for kx in 0..nx {
                        let s0 = cross_term(row[kx], neg_row[negate(kx, nx)]);
                        // s0 + i·0: the same operations as with a zero second spectrum.
                        out[kx] = Complex32::new(s0.re - 0.0, s0.im + 0.0);
                    }
                }
            }
        }
    }

    #[test]
    fn matches_the_frequency_by_frequency_kernel_to_the_bit() {
        for (nx, ny) in [(1, 1), (5, 3), (16, 16), (24, 40), (128, 128)] {
            let p = SpectrumParams {
                nx,
                ny,
                n_windows: 2,
                _pad: 0,
            };
            let n = (nx * ny) as usize;
            let (first, second) = (seeded(n, 5), seeded(n, 6));
            for second in [Some(&second[..]), None] {
                let mut got = vec![Complex32::new(0.0, 0.0); n];
                let mut want = got.clone();
                pack_pair(&p, &first, second, &mut got);
                naive(&p, &first, second, &mut want);
                // The loop without AVX2 too.
                let mut scalar = want.clone();
                pack(&p, &first, second, &mut scalar);
                let bits = |v: &[Complex32]| -> Vec<(u32, u32)> {
                    v.iter().map(|c| (c.re.to_bits(), c.im.to_bits())).collect()
                };
                assert_eq!(bits(&got), bits(&want), "{nx}x{ny}");
                assert_eq!(bits(&scalar), bits(&want), "{nx}x{ny}");
            }
        }
    }
}
