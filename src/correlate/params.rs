//! Kernel parameters derived from a grid and settings, shared by the CPU and GPU engines so that
//! both cut the same windows and fit peaks the same way.

use super::{CorrelationSettings, EngineInfo, SubPixel};
use crate::field::{Provenance, Status, VectorField};
use crate::grid::Grid;
use crate::kernels_cpu::extract_windows::ExtractParams;
use crate::kernels_cpu::peak_fit::{self, PeakParams, PeakResult};

/// Extraction of `n_windows` windows starting at grid index `first`, from image buffers that
/// hold frame rows from `band_row0` on.
pub fn extract_params(
    grid: &Grid,
    first: usize,
    n_windows: usize,
    band_row0: usize,
) -> ExtractParams {
    ExtractParams {
        image_width: grid.image_width as u32,
        band_row0: band_row0 as u32,
        window_x: grid.window_x as u32,
        window_y: grid.window_y as u32,
        step_x: grid.step_x as u32,
        step_y: grid.step_y as u32,
        origin_x: grid.origin_x as u32,
        origin_y: grid.origin_y as u32,
        grid_nx: grid.nx as u32,
        first_window: first as u32,
        n_windows: n_windows as u32,
        use_offsets: 0,
        ..ExtractParams::default()
    }
}

/// The correlation plane of the grid's windows: the window itself (circular correlation), or
/// twice it with `linear`, so that zero-padding leaves no wrapped-around pixel pairs.
pub fn plane_size(grid: &Grid, settings: &CorrelationSettings) -> (usize, usize) {
    let k = if settings.linear { 2 } else { 1 };
    (k * grid.window_x, k * grid.window_y)
}

/// [`extract_params`] writing each window into its correlation plane ([`plane_size`]).
pub fn extract_params_for(
    grid: &Grid,
    settings: &CorrelationSettings,
    first: usize,
    n_windows: usize,
    band_row0: usize,
) -> ExtractParams {
    let (px, py) = plane_size(grid, settings);
    ExtractParams {
        plane_x: px as u32,
        plane_y: py as u32,
        weight: settings.window_weight.code(),
        ..extract_params(grid, first, n_windows, band_row0)
    }
}

/// Peak fitting of `n_windows` correlation planes ([`plane_size`]) of the grid's windows.
pub fn peak_params(grid: &Grid, settings: &CorrelationSettings, n_windows: usize) -> PeakParams {
    let (px, py) = plane_size(grid, settings);
    PeakParams {
        nx: px as u32,
        ny: py as u32,
        n_windows: n_windows as u32,
        subpixel: match settings.subpixel {
            SubPixel::Gauss3 => peak_fit::SUBPIXEL_GAUSS3,
            SubPixel::Gauss2d => peak_fit::SUBPIXEL_GAUSS2D,
            SubPixel::Smooth => peak_fit::SUBPIXEL_SMOOTH,
        },
        exclusion: settings.peak_exclusion as u32,
        max_shift: settings.max_shift as u32,
        window_x: grid.window_x as u32,
        window_y: grid.window_y as u32,
    }
}

/// Assembles the field from one peak result per grid window, adding back the window offsets
/// (`offsets` empty or one per window).
pub fn field_from_peaks(
    grid: &Grid,
    peaks: &[PeakResult],
    offsets: &[[i32; 2]],
    info: &EngineInfo,
) -> VectorField {
    assert_eq!(peaks.len(), grid.len());
    let mut field = VectorField::zeros(*grid);
    for (k, r) in peaks.iter().enumerate() {
        let o = offsets.get(k).copied().unwrap_or([0, 0]);
        field.u[k] = r.dx + o[0] as f32;
        field.v[k] = r.dy + o[1] as f32;
        field.snr[k] = r.snr;
        field.peak_ratio[k] = r.peak_ratio;
        field.status[k] = Status::from_code(r.status as u8).unwrap_or(Status::NoCorrelation);
    }
    field.provenance = Provenance {
        tool_version: crate::VERSION.to_string(),
        engine: info.engine.clone(),
        adapter: info.adapter.clone(),
        ..Provenance::default()
    };
    field
}
