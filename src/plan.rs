//! The chunk plan of a GPU correlation, as plain data: which windows go together, which rows of
//! the frames each chunk needs, and how large every buffer is. Testable without a GPU.
//!
//! A 50-Mpixel f32 frame (200 MB) exceeds a 128 MiB storage binding, and the stack of all
//! windows of such a pair is gigabytes, so windows are processed in chunks of consecutive grid
//! indices, and each chunk uploads only the band of frame rows its windows cover. Chunks hold
//! whole grid rows when a grid row fits (the band then covers exactly those rows), otherwise
//! equal pieces of one grid row.

pub mod traffic;

use crate::error::{Error, Result};
use crate::grid::Grid;
use std::mem::size_of;

/// Bytes of one complex f32 value.
pub const COMPLEX_BYTES: u64 = size_of::<crate::kernels_cpu::Complex32>() as u64;
/// Bytes of one per-window statistics record.
pub const STATS_BYTES: u64 = size_of::<crate::kernels_cpu::extract_windows::WindowStats>() as u64;
/// Bytes of one per-window result record.
pub const RESULT_BYTES: u64 = size_of::<crate::kernels_cpu::peak_fit::PeakResult>() as u64;
/// Bytes of one window offset of frame B (`vec2<i32>`).
pub const OFFSET_BYTES: u64 = size_of::<[i32; 2]>() as u64;
/// Largest window buffer a chunk uses even where the device would allow more: beyond a few
/// thousand windows a chunk is no faster, only larger.
pub const DEFAULT_WINDOW_BUDGET: u64 = 512 << 20;

/// The device limits the plan depends on (read from the opened device, not the adapter).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DeviceLimits {
    pub max_storage_buffer_binding_size: u64,
    pub max_buffer_size: u64,
    pub max_compute_workgroup_storage_size: u32,
    pub max_compute_invocations_per_workgroup: u32,
    pub max_compute_workgroups_per_dimension: u32,
    pub max_storage_buffers_per_shader_stage: u32,
}

impl DeviceLimits {
    /// wgpu's default limits (what any WebGPU-class device offers).
    pub fn webgpu_default() -> Self {
        DeviceLimits {
            max_storage_buffer_binding_size: 128 << 20,
            max_buffer_size: 256 << 20,
            max_compute_workgroup_storage_size: 16 << 10,
            max_compute_invocations_per_workgroup: 256,
            max_compute_workgroups_per_dimension: 65535,
            max_storage_buffers_per_shader_stage: 8,
        }
    }

    /// The largest buffer that can also be bound whole.
    pub fn max_bound_buffer(&self) -> u64 {
        self.max_storage_buffer_binding_size
            .min(self.max_buffer_size)
    }
}

/// Consecutive windows `first .. first + count` and the frame rows they read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Chunk {
    pub first: usize,
    pub count: usize,
    /// First frame row of the band uploaded for this chunk.
    pub band_row0: usize,
    pub band_rows: usize,
}

/// The whole plan for one grid on one device.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChunkPlan {
    pub chunks: Vec<Chunk>,
    /// Largest chunk, in windows.
    pub max_windows: usize,
    /// Largest band, in frame rows.
    pub max_band_rows: usize,
    /// Buffer sizes in bytes (each allocated once, for the largest chunk).
    pub windows_bytes: u64,
    pub packed_bytes: u64,
    pub band_bytes: u64,
    pub stats_bytes: u64,
    pub results_bytes: u64,
    /// Frame B's window offsets of a chunk (multi-pass correlation).
    pub offsets_bytes: u64,
    /// Read-back buffer for the results of all windows of the pair.
    pub readback_bytes: u64,
}

impl ChunkPlan {
    /// Plans `grid` on a device with `limits`; `window_budget` caps the window buffer
    /// (`None`: [`DEFAULT_WINDOW_BUDGET`]).
    pub fn new(grid: &Grid, limits: &DeviceLimits, window_budget: Option<u64>) -> Result<Self> {
        let window_bytes = (grid.window_x * grid.window_y) as u64 * COMPLEX_BYTES;
        let bound = limits.max_bound_buffer();
        let budget = window_budget.unwrap_or(DEFAULT_WINDOW_BUDGET).min(bound);
        let row_bytes = grid.image_width as u64 * 4;
        let by_windows = (budget / window_bytes) as usize;
        // u32 indices address every element of the window buffer.
        let by_index = (u32::MAX as u64 / (grid.window_x * grid.window_y) as u64) as usize;
        let max_windows = by_windows.min(by_index).min(grid.len());
        let one_row_band = grid.window_y as u64 * row_bytes;
        if max_windows == 0 || one_row_band > bound {
            return Err(Error::Gpu(format!(
                "a {}×{} window or a band of {} rows of {} px does not fit the device's storage \
                 binding limit of {} bytes",
                grid.window_x, grid.window_y, grid.window_y, grid.image_width, bound
            )));
        }

        let mut chunks = Vec::new();
        if max_windows >= grid.nx {
            // Whole grid rows, as many as both the window buffer and the band allow.
            let by_band = ((bound / row_bytes) as usize - grid.window_y) / grid.step_y + 1;
            let rows_per_chunk = (max_windows / grid.nx).min(by_band).max(1);
            let mut iy = 0;
            while iy < grid.ny {
                let rows = rows_per_chunk.min(grid.ny - iy);
                chunks.push(Chunk {
                    first: iy * grid.nx,
                    count: rows * grid.nx,
                    band_row0: grid.origin_y + iy * grid.step_y,
                    band_rows: (rows - 1) * grid.step_y + grid.window_y,
                });
                iy += rows;
            }
        } else {
            // Several chunks per grid row, of equal size.
            let pieces = grid.nx.div_ceil(max_windows);
            for iy in 0..grid.ny {
                for p in 0..pieces {
                    let start = p * grid.nx / pieces;
                    let end = (p + 1) * grid.nx / pieces;
                    chunks.push(Chunk {
                        first: iy * grid.nx + start,
                        count: end - start,
                        band_row0: grid.origin_y + iy * grid.step_y,
                        band_rows: grid.window_y,
                    });
                }
            }
        }
        let max_windows = chunks.iter().map(|c| c.count).max().unwrap_or(0);
        let max_band_rows = chunks.iter().map(|c| c.band_rows).max().unwrap_or(0);
        Ok(ChunkPlan {
            max_windows,
            max_band_rows,
            windows_bytes: max_windows as u64 * window_bytes,
            packed_bytes: max_windows.div_ceil(2) as u64 * window_bytes,
            band_bytes: max_band_rows as u64 * row_bytes,
            stats_bytes: max_windows as u64 * STATS_BYTES,
            results_bytes: max_windows as u64 * RESULT_BYTES,
            offsets_bytes: max_windows as u64 * OFFSET_BYTES,
            readback_bytes: grid.len() as u64 * RESULT_BYTES,
            chunks,
        })
    }

    /// The same chunks with each band grown to hold frame B's windows shifted by `offsets`
    /// (one per window, each keeping its window inside the frame). Both frames' bands start at
    /// the same row, as the extraction kernel indexes them alike.
    pub fn shifted(
        &self,
        grid: &Grid,
        offsets: &[[i32; 2]],
        limits: &DeviceLimits,
    ) -> Result<Self> {
        if offsets.is_empty() {
            return Ok(self.clone());
        }
        let mut plan = self.clone();
        for c in &mut plan.chunks {
            let (mut lo, mut hi) = (c.band_row0 as i64, (c.band_row0 + c.band_rows) as i64);
            for (k, o) in offsets.iter().enumerate().skip(c.first).take(c.count) {
                let (_, r0) = grid.window_origin(k);
                let r = r0 as i64 + o[1] as i64;
                lo = lo.min(r);
                hi = hi.max(r + grid.window_y as i64);
            }
            if lo < 0 || hi > grid.image_height as i64 {
                return Err(Error::Mismatch(format!(
                    "window offsets reach rows {lo}..{hi} outside the {}-row frame",
                    grid.image_height
                )));
            }
            c.band_row0 = lo as usize;
            c.band_rows = (hi - lo) as usize;
        }
        plan.max_band_rows = plan.chunks.iter().map(|c| c.band_rows).max().unwrap_or(0);
        plan.band_bytes = plan.max_band_rows as u64 * grid.image_width as u64 * 4;
        if plan.band_bytes > limits.max_bound_buffer() {
            return Err(Error::Gpu(format!(
                "window offsets need a band of {} rows ({} bytes), more than the device's \
                 binding limit of {} bytes",
                plan.max_band_rows,
                plan.band_bytes,
                limits.max_bound_buffer()
            )));
        }
        Ok(plan)
    }

    /// Device memory the plan allocates: window and packed planes, two bands, stats, results
    /// and the read-back buffer.
    pub fn device_bytes(&self) -> u64 {
        self.windows_bytes
            + self.packed_bytes
            + 2 * self.band_bytes
            + self.stats_bytes
            + self.results_bytes
            + self.offsets_bytes
            + self.readback_bytes
    }

    /// The largest single binding of the plan.
    pub fn largest_binding(&self) -> u64 {
        self.windows_bytes
            .max(self.packed_bytes)
            .max(self.band_bytes)
            .max(self.stats_bytes)
            .max(self.results_bytes)
    }
}

/// Workgroup counts (x, y) covering `groups` workgroups when one dimension allows at most
/// `max_per_dim`; kernels linearise them as `x + y · num_workgroups.x` and skip the surplus.
pub fn dispatch_dims(groups: usize, max_per_dim: u32) -> (u32, u32) {
    if groups == 0 {
        return (0, 0);
    }
    let x = groups.min(max_per_dim as usize);
    (x as u32, groups.div_ceil(x) as u32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridSpec;

    fn limits(binding: u64) -> DeviceLimits {
        DeviceLimits {
            max_storage_buffer_binding_size: binding,
            ..DeviceLimits::webgpu_default()
        }
    }

    /// Every window exactly once, in order, and each chunk's band covers its windows.
    fn check_cover(plan: &ChunkPlan, grid: &Grid) {
        let mut next = 0;
        for c in &plan.chunks {
            assert_eq!(c.first, next);
            assert!(c.count > 0);
            next += c.count;
            for k in [c.first, c.first + c.count - 1] {
                let (_, r0) = grid.window_origin(k);
                assert!(r0 >= c.band_row0 && r0 + grid.window_y <= c.band_row0 + c.band_rows);
            }
            assert!(c.band_row0 + c.band_rows <= grid.image_height);
        }
        assert_eq!(next, grid.len());
    }

    #[test]
    fn very_large_pair_fits_a_128_mib_binding() {
        let grid = Grid::new(&GridSpec::square(128, 32), 8000, 8000).unwrap();
        assert_eq!(grid.len(), 61_009);
        let plan = ChunkPlan::new(&grid, &limits(128 << 20), None).unwrap();
        check_cover(&plan, &grid);
        assert!(plan.largest_binding() <= 128 << 20, "{plan:?}");
        // 1024 windows of 128 KiB fit; chunks are 4 whole grid rows of 247 windows.
        assert_eq!(plan.max_windows, 4 * 247);
        assert_eq!(plan.chunks.len(), 62);
        assert_eq!(plan.max_band_rows, 3 * 32 + 128);
        // Bounded: the frames alone are 2 × 256 MB; the plan needs far less.
        assert!(plan.device_bytes() < 220 << 20, "{}", plan.device_bytes());
    }

    #[test]
    fn fifty_megapixel_pair_fits_a_128_mib_binding() {
        let grid = Grid::new(&GridSpec::square(128, 32), 8688, 5792).unwrap();
        assert_eq!(grid.len(), 47_704);
        let plan = ChunkPlan::new(&grid, &limits(128 << 20), None).unwrap();
        check_cover(&plan, &grid);
        assert!(plan.largest_binding() <= 128 << 20);
        assert_eq!(plan.max_windows, 3 * 268);
        assert!(plan.device_bytes() < 220 << 20, "{}", plan.device_bytes());
        // A device with a 2 GiB binding still stops at the default window budget.
        let big = DeviceLimits {
            max_storage_buffer_binding_size: 2 << 30,
            max_buffer_size: 4 << 30,
            ..DeviceLimits::webgpu_default()
        };
        let plan = ChunkPlan::new(&grid, &big, None).unwrap();
        check_cover(&plan, &grid);
        assert!(plan.windows_bytes <= DEFAULT_WINDOW_BUDGET);
        assert!(plan.chunks.len() >= 12);
    }

    #[test]
    fn forced_small_limit_gives_many_chunks() {
        let grid = Grid::new(&GridSpec::square(32, 16), 200, 152).unwrap();
        assert_eq!((grid.nx, grid.ny), (11, 8));
        // 8 KiB per window; 64 KiB holds 8 windows: less than a grid row of 11.
        let plan = ChunkPlan::new(&grid, &limits(64 << 10), None).unwrap();
        check_cover(&plan, &grid);
        assert!(plan.chunks.len() >= 4);
        assert_eq!(plan.chunks.len(), 2 * 8);
        assert_eq!(plan.chunks[0].count + plan.chunks[1].count, 11);
        assert!(plan.largest_binding() <= 64 << 10);
        // 200 KiB holds 25 windows: two grid rows per chunk.
        let plan = ChunkPlan::new(&grid, &limits(200 << 10), None).unwrap();
        check_cover(&plan, &grid);
        assert_eq!(plan.chunks.len(), 4);
        assert_eq!(plan.chunks[0].band_rows, 16 + 32);
    }

    #[test]
    fn band_limit_splits_tall_chunks() {
        // Small windows far apart: the band, not the window buffer, limits the chunk. Eight
        // grid rows of windows (128 KiB each) would fit 1 MiB, but a band of 1 MiB holds only
        // 64 frame rows, one grid row.
        let grid = Grid::new(&GridSpec::square(16, 64), 4096, 4096).unwrap();
        assert_eq!((grid.nx, grid.ny), (64, 64));
        let plan = ChunkPlan::new(&grid, &limits(1 << 20), None).unwrap();
        check_cover(&plan, &grid);
        assert_eq!(plan.chunks.len(), 64);
        assert!(plan.band_bytes <= 1 << 20);
        assert!(plan.windows_bytes <= 1 << 20);
    }

    #[test]
    fn offsets_grow_the_bands() {
        let grid = Grid::new(&GridSpec::square(32, 16), 200, 152).unwrap();
        let limits = limits(200 << 10);
        let plan = ChunkPlan::new(&grid, &limits, None).unwrap();
        // B windows 3 px up and 5 px left, except in the first grid row (which cannot go up)
        // and the last (3 px down).
        let last_row = grid.len() - grid.nx;
        let offsets: Vec<[i32; 2]> = (0..grid.len())
            .map(|k| match k {
                k if k < grid.nx => [0, 2],
                k if k >= last_row => [1, 3],
                _ => [-5, -3],
            })
            .collect();
        let shifted = plan.shifted(&grid, &offsets, &limits).unwrap();
        for (c, s) in plan.chunks.iter().zip(&shifted.chunks) {
            assert_eq!((c.first, c.count), (s.first, s.count));
            for (k, o) in offsets.iter().enumerate().skip(c.first).take(c.count) {
                let (_, r0) = grid.window_origin(k);
                for r in [r0 as i64, r0 as i64 + o[1] as i64] {
                    assert!(r >= s.band_row0 as i64);
                    assert!(r + 32 <= (s.band_row0 + s.band_rows) as i64);
                }
            }
        }
        assert_eq!(shifted.chunks[0], plan.chunks[0]);
        assert_eq!(shifted.chunks[1].band_row0, plan.chunks[1].band_row0 - 3);
        assert_eq!(shifted.chunks[3].band_row0, plan.chunks[3].band_row0 - 3);
        assert_eq!(shifted.chunks[3].band_rows, plan.chunks[3].band_rows + 6);
        let outside = vec![[0, -10]; grid.len()];
        assert!(plan.shifted(&grid, &outside, &limits).is_err());
    }

    #[test]
    fn impossible_limit_is_an_error() {
        let grid = Grid::new(&GridSpec::square(64, 32), 256, 256).unwrap();
        let e = ChunkPlan::new(&grid, &limits(16 << 10), None).unwrap_err();
        assert!(e.to_string().contains("storage binding limit"), "{e}");
    }

    #[test]
    fn dispatch_dims_cover_the_groups() {
        assert_eq!(dispatch_dims(10, 65535), (10, 1));
        assert_eq!(dispatch_dims(70000, 65535), (65535, 2));
        assert_eq!(dispatch_dims(0, 65535), (0, 0));
        let (x, y) = dispatch_dims(1 << 20, 1000);
        assert!(x as usize * y as usize >= 1 << 20 && x == 1000);
    }
}
