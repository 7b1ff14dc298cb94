//! Twin of `shaders/correlate_fused.wgsl`: the whole correlation of small windows, one window at
//! a time, written from the twins of the unfused kernels in the kernel's order: extraction as
//! z = a + i·b, the 2-D FFT (rows, then columns, the radix-2 Stockham butterflies of
//! [`fft::radix2_lines`]), the window's cross spectrum in place, the inverse FFT of that plane
//! alone (the correlation in its real part) and the peak fit.
//!
//! Bindings: 0 `params` (uniform [`FusedParams`]), 1 `image_a` and 2 `image_b` (storage, the
//! chunk's bands, as for `extract_windows`), 3 `offsets` (storage, one `vec2<i32>` per window,
//! read when `use_offsets` is 1), 4 `twiddles_x` and 5 `twiddles_y` (storage, [`fft::twiddles`]
//! of each axis), 6 `results` (storage, one [`PeakResult`] per window). Circular correlation
//! only: the plane is the window.

use super::cross_spectrum::cross_term;
use super::extract_windows::{extract_window, offset_of, ExtractParams};
use super::fft::{self, FftParams};
use super::peak_fit::{fit_window, PeakParams, PeakResult};
use super::Complex32;
use bytemuck::{Pod, Zeroable};

/// Largest plane (complex values) the kernel holds in workgroup memory: 64 × 64.
pub const MAX_PLANE_VALUES: usize = 4096;
/// Plane values one invocation holds across a barrier (`MAX_PLANE_VALUES / 256`).
pub const PER_THREAD: usize = 16;
/// Workgroup memory of the peak search's reductions (three arrays of 256 four-byte values).
pub const REDUCTION_BYTES: u64 = 3 * 256 * 4;
/// The pipeline-overridable constant that sizes the kernel's plane.
pub const PLANE_VALUES_OVERRIDE: &str = "PLANE_VALUES";

/// Uniform parameters; the WGSL struct nests the two kernels' parameter structs.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct FusedParams {
    pub extract: ExtractParams,
    pub peak: PeakParams,
}

/// Workgroup memory the kernel needs for an `nx × ny` plane.
pub fn workgroup_bytes(nx: usize, ny: usize) -> u64 {
    (nx * ny * std::mem::size_of::<Complex32>()) as u64 + REDUCTION_BYTES
}

/// Whether the kernel can correlate `nx × ny` windows at all (any device).
pub fn supports(nx: usize, ny: usize) -> bool {
    fft::supported(nx) && fft::supported(ny) && nx * ny <= MAX_PLANE_VALUES
}

/// One workgroup's work: window `local` of the chunk, with `plane` as its workgroup memory.
pub fn correlate_window(
    p: &FusedParams,
    (image_a, image_b): (&[f32], &[f32]),
    offsets: &[[i32; 2]],
    (twiddles_x, twiddles_y): (&[Complex32], &[Complex32]),
    local: usize,
    plane: &mut [Complex32],
) -> PeakResult {
    let (nx, ny) = (p.peak.nx as usize, p.peak.ny as usize);
    let offset = offset_of(&p.extract, offsets, local);
    let stats = extract_window(&p.extract, image_a, image_b, local, offset, plane);
    let transform = |plane: &mut [Complex32], inverse: bool| {
        fft::radix2_lines(plane, &FftParams::rows(nx, ny, 1, inverse), twiddles_x);
        fft::radix2_lines(plane, &FftParams::columns(nx, ny, 1, inverse), twiddles_y);
    };
    transform(plane, false);
    let spectrum = plane.to_vec();
    for (i, s) in plane.iter_mut().enumerate() {
        let (ky, kx) = (i / nx, i % nx);
        let neg = ((ny - ky) % ny) * nx + (nx - kx) % nx;
        *s = cross_term(spectrum[i], spectrum[neg]);
    }
    transform(plane, true);
    fit_window(&p.peak, plane, &stats, 0)
}

/// The whole dispatch: every window of the chunk.
pub fn run(
    p: &FusedParams,
    images: (&[f32], &[f32]),
    offsets: &[[i32; 2]],
    twiddles: (&[Complex32], &[Complex32]),
    results: &mut [PeakResult],
) {
    let mut plane = vec![Complex32::new(0.0, 0.0); (p.peak.nx * p.peak.ny) as usize];
    for (local, out) in results
        .iter_mut()
        .take(p.extract.n_windows as usize)
        .enumerate()
    {
        *out = correlate_window(p, images, offsets, twiddles, local, &mut plane);
    }
}
