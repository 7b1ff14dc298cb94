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
    }
}

/// Peak fitting of `n_windows` planes of the grid's window size.
pub fn peak_params(grid: &Grid, settings: &CorrelationSettings, n_windows: usize) -> PeakParams {
    PeakParams {
        nx: grid.window_x as u32,
        ny: grid.window_y as u32,
        n_windows: n_windows as u32,
        subpixel: match settings.subpixel {
            SubPixel::Gauss3 => peak_fit::SUBPIXEL_GAUSS3,
            SubPixel::Gauss2d => peak_fit::SUBPIXEL_GAUSS2D,
        },
        exclusion: settings.peak_exclusion as u32,
        max_shift: settings.max_shift as u32,
        _pad: [0; 2],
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
    debug_assert_eq!(peaks.len(), grid.len());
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
