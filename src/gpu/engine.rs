//! The GPU correlation engine: per chunk of windows one chain of dispatches, extract → FFT →
//! cross spectrum → inverse FFT → peak fit, with no host round trip between stages; only the
//! per-window results travel back, once per pair.

use super::buffers;
use super::context::{AdapterRequest, AdapterSummary, GpuContext};
use super::deform::GpuDeformer;
use super::enhance::GpuEnhancer;
use super::fft::{Fft2dPasses, Twiddles};
use super::kernels::Pipelines;
use crate::correlate::params::{extract_params_for, field_from_peaks, peak_params, plane_size};
use crate::correlate::{CorrelationSettings, Engine, EngineInfo, Job};
use crate::enhance::EnhanceSettings;
use crate::error::{Error, Result};
use crate::field::VectorField;
use crate::grid::Grid;
use crate::image::Image;
use crate::kernels_cpu::cross_spectrum::SpectrumParams;
use crate::kernels_cpu::deform::{self, DeformParams};
use crate::kernels_cpu::extract_windows::ExtractParams;
use crate::kernels_cpu::fft;
use crate::kernels_cpu::peak_fit::{PeakParams, PeakResult};
use crate::plan::{ChunkPlan, DeviceLimits, DEFAULT_WINDOW_BUDGET};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// FFT cross-correlation on a wgpu device.
pub struct GpuEngine {
    ctx: Arc<GpuContext>,
    pipelines: Pipelines,
    /// Window deformation of multi-pass correlation, on the same device.
    deformer: GpuDeformer,
    /// Frames deformed on the device / by the CPU twin (frames beyond the binding limit).
    deformed_on_device: AtomicUsize,
    deformed_on_host: AtomicUsize,
    /// The pre-processing chain on the same device, compiled at the first frame that needs it.
    enhancer: Mutex<Option<Arc<GpuEnhancer>>>,
    enhanced_on_device: AtomicUsize,
    /// Caps the storage binding size the plan may use (to force chunking in tests).
    binding_limit: Option<u64>,
    /// Caps the window buffer (`None`: the plan's default budget).
    window_budget: Option<u64>,
    /// Buffers of the last plan, reused while the next pair needs no larger ones.
    resources: Mutex<Option<Resources>>,
}

impl GpuEngine {
    /// Opens a device on the adapter `request` selects and compiles the kernels.
    pub fn new(request: &AdapterRequest) -> Result<Self> {
        GpuEngine::from_context(Arc::new(GpuContext::new(request)?))
    }

    /// An engine on an already opened device.
    pub fn from_context(ctx: Arc<GpuContext>) -> Result<Self> {
        let pipelines = Pipelines::new(&ctx)?;
        let deformer = GpuDeformer::new(ctx.clone())?;
        Ok(GpuEngine {
            ctx,
            pipelines,
            deformer,
            deformed_on_device: AtomicUsize::new(0),
            deformed_on_host: AtomicUsize::new(0),
            enhancer: Mutex::new(None),
            enhanced_on_device: AtomicUsize::new(0),
            binding_limit: None,
            window_budget: None,
            resources: Mutex::new(None),
        })
    }

    /// Plans as if the device could bind at most `bytes` per buffer.
    pub fn with_binding_limit(mut self, bytes: u64) -> Self {
        self.binding_limit = Some(bytes);
        self
    }

    /// Caps the window buffer of a chunk at `bytes`.
    pub fn with_window_budget(mut self, bytes: u64) -> Self {
        self.window_budget = Some(bytes);
        self
    }

    pub fn context(&self) -> &Arc<GpuContext> {
        &self.ctx
    }

    pub fn adapter(&self) -> &AdapterSummary {
        &self.ctx.adapter
    }

    /// Frames deformed so far on the device and, for frames too large to bind, on the host.
    pub fn deformations(&self) -> (usize, usize) {
        (
            self.deformed_on_device.load(Ordering::Relaxed),
            self.deformed_on_host.load(Ordering::Relaxed),
        )
    }

    /// Frames pre-processed so far on the device.
    pub fn enhancements(&self) -> usize {
        self.enhanced_on_device.load(Ordering::Relaxed)
    }

    fn enhancer(&self) -> Result<Arc<GpuEnhancer>> {
        let mut slot = self.enhancer.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(e) = slot.as_ref() {
            return Ok(e.clone());
        }
        let mut e = GpuEnhancer::new(self.ctx.clone())?;
        if let Some(cap) = self.binding_limit {
            e = e.with_binding_limit(cap);
        }
        let e = Arc::new(e);
        *slot = Some(e.clone());
        Ok(e)
    }

    /// The limits the plan works with: the device's, lowered by a forced binding limit.
    pub fn limits(&self) -> DeviceLimits {
        let mut l = self.ctx.limits;
        if let Some(cap) = self.binding_limit {
            l.max_storage_buffer_binding_size = l.max_storage_buffer_binding_size.min(cap);
        }
        l
    }

    /// The chunk plan this engine would use for `grid` (circular correlation).
    pub fn plan(&self, grid: &Grid) -> Result<ChunkPlan> {
        self.plan_for(grid, &CorrelationSettings::default())
    }

    /// The chunk plan for `grid` with `settings`: with linear correlation each window's
    /// buffers hold its zero-padded plane, four times the window, so a chunk holds a quarter
    /// of the windows.
    pub fn plan_for(&self, grid: &Grid, settings: &CorrelationSettings) -> Result<ChunkPlan> {
        let (px, py) = plane_size(grid, settings);
        check_plane(grid, px, py)?;
        let factor = ((px * py) / (grid.window_x * grid.window_y)) as u64;
        let limits = self.limits();
        let budget = self
            .window_budget
            .unwrap_or(DEFAULT_WINDOW_BUDGET)
            .min(limits.max_bound_buffer())
            / factor;
        let mut plan = ChunkPlan::new(grid, &limits, Some(budget))?;
        plan.windows_bytes *= factor;
        plan.packed_bytes *= factor;
        Ok(plan)
    }
}

fn check_plane(grid: &Grid, px: usize, py: usize) -> Result<()> {
    if fft::supported(px) && fft::supported(py) {
        Ok(())
    } else {
        let linear = if (px, py) != (grid.window_x, grid.window_y) {
            format!(" (a linear correlation plane of {px}×{py})")
        } else {
            String::new()
        };
        Err(Error::Settings(format!(
            "the GPU engine needs power-of-two correlation planes from {} to {} px, not {}×{} \
             windows{linear} (use --backend cpu for other sizes)",
            fft::MIN_SIZE,
            fft::MAX_SIZE,
            grid.window_x,
            grid.window_y
        )))
    }
}

impl Engine for GpuEngine {
    fn info(&self) -> EngineInfo {
        EngineInfo {
            engine: "gpu".into(),
            adapter: self.ctx.describe(),
        }
    }

    fn correlate_checked(&self, job: &Job<'_>) -> Result<VectorField> {
        let (grid, settings) = (job.grid, job.settings);
        let plan = self
            .plan_for(grid, settings)?
            .shifted(grid, job.offsets, &self.limits())?;
        let (px, py) = plane_size(grid, settings);
        let mut guard = self
            .resources
            .lock()
            .map_err(|_| Error::Gpu("an earlier GPU run panicked".into()))?;
        let fits = guard.as_ref().is_some_and(|r| r.fits(&plan, px, py));
        if !fits {
            // Free the old buffers before allocating new ones.
            *guard = None;
            *guard = Some(Resources::new(&self.ctx, &self.pipelines, &plan, (px, py))?);
        }
        let res = guard.as_mut().expect("resources were just created");
        let scope = self
            .ctx
            .device
            .push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = self
            .ctx
            .device
            .push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let run = res.run(&self.ctx, &self.pipelines, &plan, job);
        let oom = pollster::block_on(oom.pop());
        let invalid = pollster::block_on(scope.pop());
        if let Some(e) = oom.or(invalid) {
            *guard = None;
            return Err(Error::Gpu(format!(
                "correlation on {}: {e}",
                self.ctx.adapter
            )));
        }
        let peaks = run?;
        Ok(field_from_peaks(grid, &peaks, job.offsets, &self.info()))
    }

    /// The whole chain on the device, band by band. The enhanced frame comes back to the host
    /// and goes up again for correlation (the engine's frames are host images).
    fn enhance(&self, image: &Image, settings: &EnhanceSettings) -> Result<Image> {
        if settings.is_identity() {
            return Ok(image.clone());
        }
        let out = self.enhancer()?.apply(image, settings)?;
        self.enhanced_on_device.fetch_add(1, Ordering::Relaxed);
        Ok(out)
    }

    /// On the device; a frame larger than the device can bind whole falls back to the twin.
    fn deform(
        &self,
        p: &DeformParams,
        image: &[f32],
        grid_u: &[f32],
        grid_v: &[f32],
    ) -> Result<Vec<f32>> {
        if self.deformer.fits(p) {
            let out = self.deformer.deform(p, image, grid_u, grid_v)?;
            self.deformed_on_device.fetch_add(1, Ordering::Relaxed);
            Ok(out)
        } else {
            let out = deform::run_checked(p, image, grid_u, grid_v)?;
            self.deformed_on_host.fetch_add(1, Ordering::Relaxed);
            Ok(out)
        }
    }
}

/// Device buffers and bind groups of one plan's largest chunk.
struct Resources {
    /// Correlation plane (the window, or twice it for linear correlation).
    plane: (usize, usize),
    max_windows: usize,
    band_bytes: u64,
    readback_bytes: u64,
    band_a: wgpu::Buffer,
    band_b: wgpu::Buffer,
    results: wgpu::Buffer,
    offsets: wgpu::Buffer,
    readback: wgpu::Buffer,
    extract_params: wgpu::Buffer,
    spectrum_params: wgpu::Buffer,
    peak_params: wgpu::Buffer,
    extract_bind: wgpu::BindGroup,
    spectrum_bind: wgpu::BindGroup,
    peak_bind: wgpu::BindGroup,
    forward: Fft2dPasses,
    inverse: Fft2dPasses,
}

impl Resources {
    fn new(
        ctx: &GpuContext,
        p: &Pipelines,
        plan: &ChunkPlan,
        (nx, ny): (usize, usize),
    ) -> Result<Self> {
        let twiddles = Twiddles::new(ctx, nx, ny)?;
        let band_a = buffers::storage(ctx, "band a", plan.band_bytes);
        let band_b = buffers::storage(ctx, "band b", plan.band_bytes);
        let windows = buffers::storage(ctx, "windows", plan.windows_bytes);
        let packed = buffers::storage(ctx, "packed planes", plan.packed_bytes);
        let stats = buffers::storage(ctx, "window stats", plan.stats_bytes);
        let results = buffers::storage(ctx, "peak results", plan.results_bytes);
        let offsets = buffers::storage(ctx, "window offsets", plan.offsets_bytes);
        let readback = buffers::readback(ctx, "results read-back", plan.readback_bytes);
        let extract_params = buffers::uniform(ctx, "extract params", &ExtractParams::default());
        let spectrum_params = buffers::uniform(ctx, "spectrum params", &SpectrumParams::default());
        let peak_params = buffers::uniform(ctx, "peak params", &PeakParams::default());
        let extract_bind = p.extract_windows.bind(
            ctx,
            &[
                &extract_params,
                &band_a,
                &band_b,
                &windows,
                &stats,
                &offsets,
            ],
        );
        let spectrum_bind = p
            .cross_spectrum
            .bind(ctx, &[&spectrum_params, &windows, &packed]);
        let peak_bind = p
            .peak_fit
            .bind(ctx, &[&peak_params, &packed, &stats, &results]);
        let forward = Fft2dPasses::new(ctx, &p.fft, &twiddles, &windows, false);
        let inverse = Fft2dPasses::new(ctx, &p.fft, &twiddles, &packed, true);
        Ok(Resources {
            plane: (nx, ny),
            max_windows: plan.max_windows,
            band_bytes: plan.band_bytes,
            readback_bytes: plan.readback_bytes,
            band_a,
            band_b,
            results,
            offsets,
            readback,
            extract_params,
            spectrum_params,
            peak_params,
            extract_bind,
            spectrum_bind,
            peak_bind,
            forward,
            inverse,
        })
    }

    fn fits(&self, plan: &ChunkPlan, nx: usize, ny: usize) -> bool {
        self.plane == (nx, ny)
            && self.max_windows >= plan.max_windows
            && self.band_bytes >= plan.band_bytes
            && self.readback_bytes >= plan.readback_bytes
    }

    fn run(
        &mut self,
        ctx: &GpuContext,
        p: &Pipelines,
        plan: &ChunkPlan,
        job: &Job<'_>,
    ) -> Result<Vec<PeakResult>> {
        let Job {
            a,
            b,
            grid,
            settings,
            offsets,
        } = *job;
        let max_dim = ctx.limits.max_compute_workgroups_per_dimension;
        let (nx, ny) = self.plane;
        let width = grid.image_width;
        let mut previous: Option<wgpu::SubmissionIndex> = None;
        for chunk in &plan.chunks {
            let n = chunk.count;
            let rows = chunk.band_row0 * width..(chunk.band_row0 + chunk.band_rows) * width;
            buffers::write(ctx, &self.band_a, &a.data[rows.clone()]);
            buffers::write(ctx, &self.band_b, &b.data[rows]);
            let mut ep = extract_params_for(grid, settings, chunk.first, n, chunk.band_row0);
            if !offsets.is_empty() {
                ep.use_offsets = 1;
                buffers::write(ctx, &self.offsets, &offsets[chunk.first..chunk.first + n]);
            }
            buffers::write(ctx, &self.extract_params, &[ep]);
            let sp = SpectrumParams {
                nx: nx as u32,
                ny: ny as u32,
                n_windows: n as u32,
                _pad: 0,
            };
            buffers::write(ctx, &self.spectrum_params, &[sp]);
            buffers::write(ctx, &self.peak_params, &[peak_params(grid, settings, n)]);
            self.forward.set_windows(ctx, n);
            self.inverse.set_windows(ctx, n.div_ceil(2));

            let mut enc = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("correlate chunk"),
                });
            {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("correlate chunk"),
                    timestamp_writes: None,
                });
                p.extract_windows
                    .dispatch(&mut pass, &self.extract_bind, n, max_dim);
                self.forward.record(&mut pass, &p.fft, max_dim);
                let pairs = n.div_ceil(2);
                p.cross_spectrum.dispatch(
                    &mut pass,
                    &self.spectrum_bind,
                    (pairs * nx * ny).div_ceil(256),
                    max_dim,
                );
                self.inverse.record(&mut pass, &p.fft, max_dim);
                p.peak_fit.dispatch(&mut pass, &self.peak_bind, n, max_dim);
            }
            let size = std::mem::size_of::<PeakResult>() as u64;
            enc.copy_buffer_to_buffer(
                &self.results,
                0,
                &self.readback,
                chunk.first as u64 * size,
                n as u64 * size,
            );
            let index = ctx.queue.submit([enc.finish()]);
            // At most two chunks in flight: the next chunk's uploads are staged while this one
            // runs, without queuing the bands of the whole pair.
            if let Some(prev) = previous.replace(index) {
                ctx.device
                    .poll(wgpu::PollType::Wait {
                        submission_index: Some(prev),
                        timeout: None,
                    })
                    .map_err(|e| Error::Gpu(format!("waiting for {}: {e}", ctx.adapter)))?;
            }
        }
        buffers::read(ctx, &self.readback, grid.len())
    }
}
