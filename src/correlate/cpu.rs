//! The CPU engine: rayon over pairs of windows, rustfft for the transforms, the kernel twins for
//! everything else. Each thread owns its scratch buffers, so nothing is allocated per window and
//! the memory used beyond the two frames is a few window planes per thread.

use super::fft2d::Fft2dPlan;
use super::params::{extract_params_for, field_from_peaks, peak_params, plane_size};
use super::{Engine, EngineInfo, Job};
use crate::engine::Threads;
use crate::error::{Error, Result};
use crate::field::VectorField;
use crate::kernels_cpu::cross_spectrum::{self, SpectrumParams};
use crate::kernels_cpu::extract_windows::{self, ExtractParams, WindowStats};
use crate::kernels_cpu::peak_fit::{self, PeakParams, PeakResult};
use crate::kernels_cpu::Complex32;
use rayon::prelude::*;

/// FFT cross-correlation on the CPU.
#[derive(Clone, Debug, Default)]
pub struct CpuEngine {
    /// The pool to correlate in; `None` uses the pool of the caller (rayon's global pool
    /// outside any [`Threads::install`]). A pool that could not be started keeps its error.
    pool: Option<std::result::Result<Threads, String>>,
}

impl CpuEngine {
    pub fn new() -> Self {
        CpuEngine { pool: None }
    }

    /// An engine with a pool of its own, started once.
    pub fn with_threads(threads: usize) -> Self {
        // Kept as the bare reason: `correlate_checked` returns it as `Error::Settings` again.
        let pool = Threads::new(Some(threads.max(1))).map_err(|e| match e {
            Error::Settings(reason) => reason,
            other => other.to_string(),
        });
        CpuEngine { pool: Some(pool) }
    }

    /// An engine on a pool shared with the other stages of a run.
    pub fn in_pool(threads: Threads) -> Self {
        CpuEngine {
            pool: Some(Ok(threads)),
        }
    }

    fn thread_count(&self) -> usize {
        match &self.pool {
            Some(Ok(t)) => t.count(),
            _ => rayon::current_num_threads(),
        }
    }
}

impl Engine for CpuEngine {
    fn info(&self) -> EngineInfo {
        EngineInfo {
            engine: "cpu".into(),
            adapter: format!("rayon + rustfft, {} threads", self.thread_count()),
        }
    }

    fn correlate_checked(&self, job: &Job<'_>) -> Result<VectorField> {
        let peaks = match &self.pool {
            None => correlate_all(job),
            Some(Ok(t)) => t.install(|| correlate_all(job)),
            Some(Err(e)) => return Err(Error::Settings(e.clone())),
        };
        Ok(field_from_peaks(
            job.grid,
            &peaks,
            job.offsets,
            &self.info(),
        ))
    }
}

/// Per-thread buffers for one pair of windows. Square planes are transformed in place in
/// `spectra` and `packed` (384 KiB per thread at 128 px, inside a 512 KiB L2); other planes
/// go through `z` and `plane` as well.
struct Scratch {
    z: Vec<Complex32>,
    spectra: Vec<Complex32>,
    packed: Vec<Complex32>,
    plane: Vec<Complex32>,
    fft: Vec<Complex32>,
}

impl Scratch {
    fn new(plan: &Fft2dPlan) -> Self {
        let n = plan.nx * plan.ny;
        let zero = Complex32::new(0.0, 0.0);
        let extra = if plan.is_square() { 0 } else { n };
        Scratch {
            z: vec![zero; extra],
            spectra: vec![zero; 2 * n],
            packed: vec![zero; n],
            plane: vec![zero; extra],
            fft: vec![zero; plan.scratch_len()],
        }
    }

    /// Window `j`'s spectrum (transposed) from its extracted plane, written by `extract`.
    fn forward(
        &mut self,
        plan: &Fft2dPlan,
        j: usize,
        extract: impl FnOnce(&mut [Complex32]) -> extract_windows::WindowStats,
    ) -> extract_windows::WindowStats {
        let n = plan.nx * plan.ny;
        let spectrum = &mut self.spectra[j * n..(j + 1) * n];
        if plan.is_square() {
            let stats = extract(spectrum);
            plan.forward_in_place(spectrum, &mut self.fft);
            stats
        } else {
            let stats = extract(&mut self.z);
            plan.forward_transposed(&mut self.z, spectrum, &mut self.fft);
            stats
        }
    }

    /// The correlation plane (row-major) from the packed cross spectrum.
    fn inverse(&mut self, plan: &Fft2dPlan) {
        if plan.is_square() {
            plan.inverse_in_place(&mut self.packed, &mut self.fft);
        } else {
            plan.inverse_from_transposed(&mut self.packed, &mut self.plane, &mut self.fft);
        }
    }

    /// The packed correlation planes [`Scratch::inverse`] left (in place for square planes).
    fn planes(&self, plan: &Fft2dPlan) -> &[Complex32] {
        if plan.is_square() {
            &self.packed
        } else {
            &self.plane
        }
    }
}

fn correlate_all(job: &Job<'_>) -> Vec<PeakResult> {
    let Job {
        a,
        b,
        grid,
        settings,
        offsets,
    } = *job;
    let n = grid.len();
    let (px, py) = plane_size(grid, settings);
    let plan = Fft2dPlan::new(px, py);
    let mut ep = extract_params_for(grid, settings, 0, n, 0);
    ep.use_offsets = u32::from(!offsets.is_empty());
    let pp = peak_params(grid, settings, n);
    let mut peaks: Vec<PeakResult> = (0..n.div_ceil(2))
        .into_par_iter()
        .with_min_len(4)
        .map_init(
            || Scratch::new(&plan),
            |s, pair| correlate_pair(&plan, &ep, &pp, (&a.data, &b.data), offsets, pair, s),
        )
        .flat_map_iter(|r| r.into_iter())
        .collect();
    peaks.truncate(n);
    peaks
}

/// Windows 2·pair and 2·pair + 1 (the second may be past the end of the chunk).
fn correlate_pair(
    plan: &Fft2dPlan,
    ep: &ExtractParams,
    pp: &PeakParams,
    images: (&[f32], &[f32]),
    offsets: &[[i32; 2]],
    pair: usize,
    s: &mut Scratch,
) -> [PeakResult; 2] {
    let (stats, count) = planes_of_pair(plan, ep, images, offsets, pair, s);
    let mut out = [PeakResult::default(); 2];
    for j in 0..count {
        out[j] = peak_fit::fit_window(pp, s.planes(plan), &stats[j], j);
    }
    out
}

/// The correlation planes of every window of `job` (plane size [`plane_size`], unnormalised,
/// row-major) with the windows' statistics, computed as the engine computes them: for the
/// corrections that combine the planes of neighbouring windows before the peak fit
/// ([`super::hart`]).
pub(super) fn window_planes(job: &Job<'_>) -> Vec<(Vec<f32>, WindowStats)> {
    let n = job.grid.len();
    let (px, py) = plane_size(job.grid, job.settings);
    let plan = Fft2dPlan::new(px, py);
    let mut ep = extract_params_for(job.grid, job.settings, 0, n, 0);
    ep.use_offsets = u32::from(!job.offsets.is_empty());
    let images = (&job.a.data[..], &job.b.data[..]);
    let mut planes: Vec<(Vec<f32>, WindowStats)> = (0..n.div_ceil(2))
        .into_par_iter()
        .with_min_len(4)
        .map_init(
            || Scratch::new(&plan),
            |s, pair| {
                let (stats, count) = planes_of_pair(&plan, &ep, images, job.offsets, pair, s);
                let plane = s.planes(&plan);
                let re = plane.iter().map(|c| c.re).collect();
                let im = (count == 2).then(|| (plane.iter().map(|c| c.im).collect(), stats[1]));
                std::iter::once((re, stats[0])).chain(im)
            },
        )
        .flat_map_iter(|w| w)
        .collect();
    planes.truncate(n);
    planes
}

/// Extraction, transforms and cross spectrum of windows 2·pair and 2·pair + 1: their planes
/// are left packed in `s.plane` (the first real, the second imaginary); returns their
/// statistics and how many of the two exist.
fn planes_of_pair(
    plan: &Fft2dPlan,
    ep: &ExtractParams,
    (image_a, image_b): (&[f32], &[f32]),
    offsets: &[[i32; 2]],
    pair: usize,
    s: &mut Scratch,
) -> ([WindowStats; 2], usize) {
    let n = plan.nx * plan.ny;
    let first = 2 * pair;
    let count = (ep.n_windows as usize - first).min(2);
    let mut stats = [WindowStats::default(); 2];
    for (j, st) in stats.iter_mut().enumerate().take(count) {
        let offset = extract_windows::offset_of(ep, offsets, first + j);
        *st = s.forward(plan, j, |out| {
            extract_windows::extract_window(ep, image_a, image_b, first + j, offset, out)
        });
    }
    // Transposed spectra: the cross spectrum sees an nx × ny plane with the axes swapped.
    let sp = SpectrumParams {
        nx: plan.ny as u32,
        ny: plan.nx as u32,
        n_windows: count as u32,
        _pad: 0,
    };
    let (s0, s1) = s.spectra.split_at(n);
    cross_spectrum::pack_pair(&sp, s0, (count == 2).then_some(&s1[..n]), &mut s.packed);
    s.inverse(plan);
    (stats, count)
}

/// Circular cross-correlation plane of one window pair (row-major, zero shift at index 0) as the
/// engine computes it: mean-subtracted, packed complex FFT, cross spectrum, inverse FFT. The
/// engine leaves the plane scaled by nx·ny (unnormalised inverse); this divides it out.
pub fn correlation_plane(a: &[f32], b: &[f32], nx: usize, ny: usize) -> Vec<f32> {
    plane_of(a, b, (nx, ny), (nx, ny))
}

/// As [`correlation_plane`] for linear correlation: the windows zero-padded to 2nx × 2ny, so
/// the plane (2nx × 2ny) holds shift s at index s mod 2n for |s| < n.
pub fn linear_correlation_plane(a: &[f32], b: &[f32], nx: usize, ny: usize) -> Vec<f32> {
    plane_of(a, b, (nx, ny), (2 * nx, 2 * ny))
}

fn plane_of(a: &[f32], b: &[f32], (nx, ny): (usize, usize), (px, py): (usize, usize)) -> Vec<f32> {
    let plan = Fft2dPlan::new(px, py);
    let mut s = Scratch::new(&plan);
    let ep = ExtractParams {
        image_width: nx as u32,
        window_x: nx as u32,
        window_y: ny as u32,
        step_x: 1,
        step_y: 1,
        grid_nx: 1,
        n_windows: 1,
        plane_x: px as u32,
        plane_y: py as u32,
        ..ExtractParams::default()
    };
    let n = px * py;
    s.forward(&plan, 0, |out| {
        extract_windows::extract_window(&ep, a, b, 0, [0, 0], out)
    });
    let sp = SpectrumParams {
        nx: py as u32,
        ny: px as u32,
        n_windows: 1,
        _pad: 0,
    };
    cross_spectrum::pack_pair(&sp, &s.spectra[..n], None, &mut s.packed);
    let scale = 1.0 / n as f32;
    s.inverse(&plan);
    s.planes(&plan).iter().map(|c| c.re * scale).collect()
}
