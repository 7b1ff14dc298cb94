//! Twin of `shaders/column_spectrum.wgsl`: from the row-transformed planes z = a + i·b of a
//! chunk's windows, the column FFTs, the packed cross spectrum P = S₀ + i·S₁ of each pair of
//! windows ([`cross_term`], as `cross_spectrum`) and the column half of its inverse, one unit
//! (a pair of columns {c, nx − c} of both windows of a pair; column 0 with column nx/2) at a
//! time, with the kernel's transforms ([`fft::transform_line`]) and operations.
//!
//! Bindings: 0 `params` (uniform [`SpectrumParams`]), 1 `spectra` (storage, `n_windows`
//! planes), 2 `packed` (storage, `ceil(n_windows / 2)` planes), 3 `twiddles` (storage,
//! [`fft::twiddles`] of ny). Planes are `ny × nx`, row-major. The rows' inverse transform of
//! `packed` follows (the fft kernel along rows).

use super::cross_spectrum::{cross_term, SpectrumParams};
use super::fft;
use super::Complex32;

/// Values one workgroup transforms at a time: two columns of `512 / (2 ny)` units.
pub const GROUP_VALUES: usize = fft::GROUP_VALUES;

/// Units (column pairs of a pair of windows) of one dispatch.
pub fn units(p: &SpectrumParams) -> usize {
    (p.n_windows as usize).div_ceil(2) * p.nx as usize / 2
}

/// Workgroups the kernel needs.
pub fn workgroups(p: &SpectrumParams) -> usize {
    units(p).div_ceil(GROUP_VALUES / (2 * p.ny as usize))
}

/// Column of side 0 or 1 of column pair `c`.
fn unit_column(nx: usize, c: usize, side: usize) -> usize {
    match (c, side) {
        (0, s) => s * nx / 2,
        (c, 0) => c,
        (c, _) => nx - c,
    }
}

/// The kernel's work on unit `u`: its two packed columns, transformed back along y, written
/// to `packed`.
pub fn unit(
    p: &SpectrumParams,
    spectra: &[Complex32],
    twiddles: &[Complex32],
    u: usize,
    packed: &mut [Complex32],
) {
    let (nx, ny, n) = (p.nx as usize, p.ny as usize, p.n_windows as usize);
    let size = nx * ny;
    let per_pair = nx / 2;
    let (pair, c) = (u / per_pair, u % per_pair);
    let zero = Complex32::new(0.0, 0.0);
    let mut scratch = vec![zero; ny];
    // Lines 2·window + side, forward along y.
    let lines: Vec<Vec<Complex32>> = (0..4)
        .map(|l| {
            let w = 2 * pair + l / 2;
            let col = unit_column(nx, c, l % 2);
            let mut line: Vec<Complex32> = (0..ny)
                .map(|r| {
                    if w < n {
                        spectra[w * size + r * nx + col]
                    } else {
                        zero
                    }
                })
                .collect();
            fft::transform_line(&mut line, &mut scratch, twiddles, false);
            line
        })
        .collect();
    for side in 0..2 {
        let partner = if c == 0 { side } else { 1 - side };
        let mut out: Vec<Complex32> = (0..ny)
            .map(|ky| {
                let nky = (ny - ky) % ny;
                let s0 = cross_term(lines[side][ky], lines[partner][nky]);
                let s1 = if 2 * pair + 1 < n {
                    cross_term(lines[2 + side][ky], lines[2 + partner][nky])
                } else {
                    zero
                };
                Complex32::new(s0.re - s1.im, s0.im + s1.re)
            })
            .collect();
        fft::transform_line(&mut out, &mut scratch, twiddles, true);
        let col = unit_column(nx, c, side);
        for (r, v) in out.into_iter().enumerate() {
            packed[pair * size + r * nx + col] = v;
        }
    }
}

/// The whole dispatch.
pub fn run(
    p: &SpectrumParams,
    spectra: &[Complex32],
    twiddles: &[Complex32],
    packed: &mut [Complex32],
) {
    for u in 0..units(p) {
        unit(p, spectra, twiddles, u, packed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels_cpu::cross_spectrum;
    use crate::kernels_cpu::fft::tests::seeded;
    use crate::kernels_cpu::fft::{fft_lines, FftParams};

    /// Columns, cross spectrum and inverse columns as three separate passes (the fft and
    /// cross_spectrum twins) give what the fused pass gives.
    #[test]
    fn equals_the_column_passes_around_the_cross_spectrum() {
        for (nx, ny, n) in [(16, 16, 3), (32, 128, 2), (128, 64, 1), (64, 256, 2)] {
            let p = SpectrumParams {
                nx: nx as u32,
                ny: ny as u32,
                n_windows: n as u32,
                _pad: 0,
            };
            let size = nx * ny;
            let rows = seeded(n * size, (nx + ny + n) as u64);
            let tw = fft::twiddles(ny);
            let mut got = vec![Complex32::new(0.0, 0.0); n.div_ceil(2) * size];
            run(&p, &rows, &tw, &mut got);
            let mut spectra = rows.clone();
            fft_lines(&mut spectra, &FftParams::columns(nx, ny, n, false), &tw);
            let mut want = got.clone();
            cross_spectrum::run(&p, &spectra, &mut want);
            fft_lines(
                &mut want,
                &FftParams::columns(nx, ny, n.div_ceil(2), true),
                &tw,
            );
            let scale = want.iter().map(|c| c.norm()).fold(0.0, f32::max);
            for (i, (a, b)) in got.iter().zip(&want).enumerate() {
                assert!(
                    (a - b).norm() <= 1e-6 * scale,
                    "{nx}×{ny}×{n} at {i}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn workgroups_cover_every_unit() {
        let p = |nx: u32, ny: u32, n_windows: u32| SpectrumParams {
            nx,
            ny,
            n_windows,
            _pad: 0,
        };
        // 128 × 128: 64 units per pair, 2 per group; 256: one.
        assert_eq!(workgroups(&p(128, 128, 3)), 64);
        assert_eq!(workgroups(&p(256, 256, 2)), 128);
        assert_eq!(workgroups(&p(16, 16, 1)), 1);
    }
}
