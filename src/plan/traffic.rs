//! The traffic model of a GPU correlation, from the same [`ChunkPlan`] the engine runs: per
//! stage the dispatches, the bytes read and written in device memory, the bytes moved between
//! host and device, and the flops; `tecpiv plan` prints it with the time each stage takes when
//! bound by memory bandwidth.
//!
//! A dispatch counts every buffer range it uses once: what a workgroup reads again (a band's
//! rows shared by overlapping windows, a plane's neighbourhood) stays in its caches. So the
//! numbers are the least traffic each stage can cause, the bound a kernel at full bandwidth
//! meets. Flops count 5·N·log₂N per complex FFT of N points and a handful per value elsewhere.

use super::{ChunkPlan, COMPLEX_BYTES, OFFSET_BYTES, RESULT_BYTES, STATS_BYTES};
use crate::grid::Grid;
use crate::kernels_cpu::correlate_fused::FusedParams;
use crate::kernels_cpu::cross_spectrum::SpectrumParams;
use crate::kernels_cpu::extract_windows::ExtractParams;
use crate::kernels_cpu::fft::FftParams;
use crate::kernels_cpu::peak_fit::PeakParams;
use serde::Serialize;
use std::mem::size_of;

/// Which correlation kernels run a chunk.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kernels {
    /// extract_windows → fft (rows) → column_spectrum → fft (rows, inverse) → peak_fit,
    /// planes in device memory.
    Unfused,
    /// correlate_fused: one dispatch, planes in workgroup memory.
    Fused,
}

/// One buffer bound to one binding of a kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct BoundBuffer {
    pub kernel: &'static str,
    pub binding: u32,
    pub bytes: u64,
}

/// The traffic of one stage over a whole pair.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Stage {
    pub name: String,
    pub dispatches: u64,
    pub read_bytes: u64,
    pub write_bytes: u64,
    /// Bytes between host and device (uploads and read-backs), over the bus.
    pub host_bytes: u64,
    pub flops: f64,
}

impl Stage {
    fn new(name: &str) -> Self {
        Stage {
            name: name.into(),
            ..Stage::default()
        }
    }

    /// Bytes read and written in device memory.
    pub fn device_bytes(&self) -> u64 {
        self.read_bytes + self.write_bytes
    }

    fn add(&mut self, dispatches: u64, read: u64, write: u64, flops: f64) {
        self.dispatches += dispatches;
        self.read_bytes += read;
        self.write_bytes += write;
        self.flops += flops;
    }
}

/// Size of a storage buffer of `bytes` as `gpu::buffers::storage` allocates it.
fn storage(bytes: u64) -> u64 {
    bytes.max(16).next_multiple_of(16)
}

fn uniform<T>() -> u64 {
    size_of::<T>() as u64
}

/// Twiddle table of an axis of `n` samples (`n / 2` complex values).
fn twiddles(n: usize) -> u64 {
    (n / 2) as u64 * COMPLEX_BYTES
}

/// The buffers each kernel of a chunk binds, at the sizes `plan` gives them, for `plane`
/// (`nx × ny`) correlation planes: what the engine must bind, to be checked against it.
pub fn bindings(plan: &ChunkPlan, (nx, ny): (usize, usize), kernels: Kernels) -> Vec<BoundBuffer> {
    let b = |kernel, binding, bytes| BoundBuffer {
        kernel,
        binding,
        bytes,
    };
    let band = storage(plan.band_bytes);
    let (offsets, results) = (storage(plan.offsets_bytes), storage(plan.results_bytes));
    let mut out = match kernels {
        Kernels::Fused => vec![
            b("correlate_fused", 0, uniform::<FusedParams>()),
            b("correlate_fused", 1, band),
            b("correlate_fused", 2, band),
            b("correlate_fused", 3, offsets),
            b("correlate_fused", 4, twiddles(nx)),
            b("correlate_fused", 5, twiddles(ny)),
            b("correlate_fused", 6, results),
        ],
        Kernels::Unfused => {
            let (windows, packed) = (storage(plan.windows_bytes), storage(plan.packed_bytes));
            let stats = storage(plan.stats_bytes);
            vec![
                b("extract_windows", 0, uniform::<ExtractParams>()),
                b("extract_windows", 1, band),
                b("extract_windows", 2, band),
                b("extract_windows", 3, windows),
                b("extract_windows", 4, stats),
                b("extract_windows", 5, offsets),
                b("fft", 0, uniform::<FftParams>()),
                b("fft", 1, windows),
                b("fft", 1, packed),
                b("fft", 2, twiddles(nx)),
                b("column_spectrum", 0, uniform::<SpectrumParams>()),
                b("column_spectrum", 1, windows),
                b("column_spectrum", 2, packed),
                b("column_spectrum", 3, twiddles(ny)),
                b("peak_fit", 0, uniform::<PeakParams>()),
                b("peak_fit", 1, packed),
                b("peak_fit", 2, stats),
                b("peak_fit", 3, results),
            ]
        }
    };
    out.sort();
    out.dedup();
    out
}

/// 5·N·log₂N for one complex 2-D FFT of `nx × ny`.
fn fft_flops(nx: usize, ny: usize) -> f64 {
    let n = (nx * ny) as f64;
    5.0 * n * n.log2()
}

/// The share of [`fft_flops`] along one axis of `n` samples: 5·N·log₂n.
fn axis_flops(nx: usize, ny: usize, n: usize) -> f64 {
    5.0 * (nx * ny) as f64 * (n as f64).log2()
}

/// The stages of one correlation of `grid` run as `plan` chunks it (circular correlation:
/// the plane is the window). `shifted`: frame B's windows carry offsets (uploaded per chunk).
pub fn correlation(grid: &Grid, plan: &ChunkPlan, kernels: Kernels, shifted: bool) -> Vec<Stage> {
    let (nx, ny) = (grid.window_x, grid.window_y);
    let plane = (nx * ny) as u64 * COMPLEX_BYTES;
    let values = (nx * ny) as f64;
    let row_bytes = grid.image_width as u64 * 4;
    let mut upload = Stage::new("upload");
    let mut stages: Vec<Stage> = match kernels {
        Kernels::Fused => vec![Stage::new("correlate_fused")],
        Kernels::Unfused => [
            "extract_windows",
            "fft",
            "column_spectrum",
            "fft inverse",
            "peak_fit",
        ]
        .iter()
        .map(|n| Stage::new(n))
        .collect(),
    };
    let mut readback = Stage::new("read-back");
    for c in &plan.chunks {
        let n = c.count as u64;
        let pairs = n.div_ceil(2);
        let bands = 2 * c.band_rows as u64 * row_bytes;
        let offsets = if shifted { n * OFFSET_BYTES } else { 0 };
        upload.add(0, 0, bands + offsets, 0.0);
        upload.host_bytes += bands + offsets;
        let extract_flops = 8.0 * values * n as f64;
        let peak_flops = 16.0 * values * n as f64;
        match kernels {
            Kernels::Fused => {
                let tw = twiddles(nx) + twiddles(ny);
                let flops = extract_flops
                    + 2.0 * fft_flops(nx, ny) * n as f64
                    + 16.0 * values * n as f64
                    + peak_flops;
                stages[0].add(1, bands + offsets + tw, n * RESULT_BYTES, flops);
            }
            Kernels::Unfused => {
                let windows = n * plane;
                let packed = pairs * plane;
                stages[0].add(1, bands + offsets, windows + n * STATS_BYTES, extract_flops);
                // Each window's plane read and written once along the rows; the column
                // transforms, the cross spectrum and the inverse column transforms read the
                // planes once and write the packed planes once; the rows' inverse reads and
                // writes those.
                let (rows, columns) = (axis_flops(nx, ny, nx), axis_flops(nx, ny, ny));
                stages[1].add(1, windows, windows, rows * n as f64);
                let spectrum = columns * (n + pairs) as f64 + 16.0 * values * n as f64;
                stages[2].add(1, windows, packed, spectrum);
                stages[3].add(1, packed, packed, rows * pairs as f64);
                // Both windows of a plane read it whole.
                let read = n * plane + n * STATS_BYTES;
                stages[4].add(1, read, n * RESULT_BYTES, peak_flops);
            }
        }
        readback.add(0, n * RESULT_BYTES, n * RESULT_BYTES, 0.0);
    }
    readback.host_bytes = grid.len() as u64 * RESULT_BYTES;
    let mut all = vec![upload];
    all.append(&mut stages);
    all.push(readback);
    all
}

/// The deformation of `frames` frames of `width × height` along a predictor of `vectors`
/// vectors on the device: each frame and the predictor go up, the deformed frame comes back
/// (the engine's frames are host images). A frame beyond `binding_limit` bytes goes in row
/// bands, one dispatch each; the rows a band reads beyond its own (the predictor's
/// displacement and the interpolation's taps) depend on the predictor and are not counted.
pub fn deformation(
    width: usize,
    height: usize,
    vectors: usize,
    frames: usize,
    binding_limit: u64,
) -> Stage {
    let frame = (width * height) as u64 * 4;
    let predictor = 2 * vectors as u64 * 4;
    let f = frames as u64;
    let mut s = Stage::new("deform");
    // 16 taps of a cubic kernel, two multiply-adds each, plus the bilinear predictor.
    let flops = 40.0 * (width * height) as f64 * frames as f64;
    // Up: frame and predictor written. Kernel: both read, the frame written. Down: the frame
    // copied to a read-back buffer.
    let bands = frame.div_ceil(binding_limit.max(1)).max(1);
    s.add(
        f * bands,
        f * (2 * frame + predictor),
        f * (3 * frame + predictor),
        flops,
    );
    s.host_bytes = f * (2 * frame + predictor);
    s
}

/// Seconds a stage takes when bound by `bandwidth` bytes/s of device memory.
pub fn bound_seconds(stage: &Stage, bandwidth: f64) -> f64 {
    stage.device_bytes() as f64 / bandwidth
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridSpec;
    use crate::plan::DeviceLimits;

    fn kernel_bytes(stages: &[Stage]) -> u64 {
        stages
            .iter()
            .filter(|s| s.name != "upload" && s.name != "read-back")
            .map(Stage::device_bytes)
            .sum()
    }

    #[test]
    fn fused_traffic_per_vector_is_at_most_twice_its_two_windows() {
        let limits = DeviceLimits::webgpu_default();
        for &(size, s) in &[(1024, 16), (1024, 32), (4000, 8)] {
            let grid = Grid::new(&GridSpec::square(32, s), size, size).unwrap();
            let plan = ChunkPlan::new(&grid, &limits, None).unwrap();
            let windows = 2 * 32 * 32 * 4;
            let fused = correlation(&grid, &plan, Kernels::Fused, false);
            let per_vector = kernel_bytes(&fused) as f64 / grid.len() as f64;
            assert!(per_vector <= 2.0 * windows as f64, "s={s}: {per_vector} B");
            // The chain writes and reads every plane several times over: the extraction writes
            // it (1 plane per window, here the size of its two windows), the rows' FFT reads
            // and writes it (2), column_spectrum reads it and writes half a packed plane (1.5),
            // the rows' inverse reads and writes that (1), the peak fit reads it (1).
            let unfused = correlation(&grid, &plan, Kernels::Unfused, false);
            let chain = kernel_bytes(&unfused) as f64 / grid.len() as f64;
            assert!(chain >= 6.5 * windows as f64, "s={s}: {chain} B");
            // Both upload the same bands and read back the same results.
            assert_eq!(fused[0], unfused[0]);
            assert_eq!(fused.last(), unfused.last());
        }
    }

    #[test]
    fn chain_counts_follow_the_plan() {
        let grid = Grid::new(&GridSpec::square(64, 32), 512, 384).unwrap();
        let limits = DeviceLimits {
            max_storage_buffer_binding_size: 1 << 20,
            ..DeviceLimits::webgpu_default()
        };
        let plan = ChunkPlan::new(&grid, &limits, None).unwrap();
        let chunks = plan.chunks.len() as u64;
        assert!(chunks > 1);
        let st = correlation(&grid, &plan, Kernels::Unfused, false);
        let names: Vec<_> = st.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "upload",
                "extract_windows",
                "fft",
                "column_spectrum",
                "fft inverse",
                "peak_fit",
                "read-back"
            ]
        );
        let dispatches: Vec<_> = st.iter().map(|s| s.dispatches).collect();
        assert_eq!(dispatches, [0, chunks, chunks, chunks, chunks, chunks, 0]);
        // Every window's plane written once by the extraction.
        let plane = 64 * 64 * 8;
        assert_eq!(st[1].write_bytes, grid.len() as u64 * (plane + 16));
        // Results read back once per vector.
        assert_eq!(st[6].host_bytes, grid.len() as u64 * 32);
        // Rows of every plane: 5·N·log₂ 64 each.
        let rows = 5.0 * 4096.0 * 6.0;
        assert!((st[2].flops - rows * grid.len() as f64).abs() < 1.0);
        // Every plane read once and written once by each of the three passes between the
        // extraction and the peak fit (packed planes: half as many).
        let planes = grid.len() as u64 * plane;
        let packed = grid.len().div_ceil(2) as u64 * plane;
        assert!(st[2].read_bytes == planes && st[2].write_bytes == planes);
        assert!(st[3].read_bytes == planes && st[3].write_bytes >= packed);
        assert!(st[4].read_bytes >= packed && st[4].write_bytes >= packed);
    }

    #[test]
    fn deformation_moves_the_frame_up_and_down() {
        let frame = 1000 * 800 * 4;
        let s = deformation(1000, 800, 100, 1, frame);
        assert_eq!(s.host_bytes, 2 * frame + 800);
        assert_eq!(s.dispatches, 1);
        // Beyond one binding: the same bytes in three bands.
        let banded = deformation(1000, 800, 100, 1, frame / 3 + 1);
        assert_eq!(banded.dispatches, 3);
        assert_eq!(banded.host_bytes, s.host_bytes);
    }
}
