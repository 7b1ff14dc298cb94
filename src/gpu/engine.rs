//! The GPU correlation engine: per chunk of windows one chain of dispatches, extract → FFT
//! along rows → column FFTs, cross spectrum and inverse column FFTs in one dispatch → inverse
//! FFT along rows → peak fit, with no host round trip between stages; only the per-window
//! results travel back, once per pair.

use super::buffers;
use super::chunks::ChunkBuffers;
use super::context::{AdapterRequest, AdapterSummary, GpuContext};
use super::deform::GpuDeformer;
use super::enhance::GpuEnhancer;
use super::fft::{FftPass, Twiddles};
use super::fused::{self, FusedPipelines, FusedResources, KernelChoice};
use super::kernels::Pipelines;
use super::prefilter::GpuPrefilter;
use super::resident::ResidentFrames;
use super::BoundBuffer;
use crate::correlate::params::{field_from_peaks, peak_params, plane_size};
use crate::correlate::{CorrelationSettings, Engine, EngineInfo, Job};
use crate::enhance::EnhanceSettings;
use crate::error::{Error, Result};
use crate::field::VectorField;
use crate::grid::Grid;
use crate::image::Image;
use crate::kernels_cpu::column_spectrum;
use crate::kernels_cpu::cross_spectrum::SpectrumParams;
use crate::kernels_cpu::deform::DeformParams;
use crate::kernels_cpu::extract_windows::ExtractParams;
use crate::kernels_cpu::fft;
use crate::kernels_cpu::peak_fit::{PeakParams, PeakResult};
use crate::plan::traffic::Kernels;
use crate::plan::{ChunkPlan, DeviceLimits, DEFAULT_WINDOW_BUDGET};
use crate::stages::{Place, Placement};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// FFT cross-correlation on a wgpu device.
pub struct GpuEngine {
    ctx: Arc<GpuContext>,
    pipelines: Pipelines,
    /// Window deformation of multi-pass correlation, on the same device.
    deformer: GpuDeformer,
    /// The B-spline prefilter of the frames it deforms, on the same device.
    prefilter: GpuPrefilter,
    /// Frames deformed (all on the device, in bands where a frame exceeds one binding).
    deformed_on_device: AtomicUsize,
    /// The pre-processing chain on the same device, compiled at the first frame that needs it.
    enhancer: Mutex<Option<Arc<GpuEnhancer>>>,
    enhanced_on_device: AtomicUsize,
    /// The pre-processed frames of the pairs being correlated, left on the device.
    resident: ResidentFrames,
    /// Caps the storage binding size the plan may use (to force chunking in tests).
    binding_limit: Option<u64>,
    /// Caps the window buffer (`None`: the plan's default budget).
    window_budget: Option<u64>,
    /// Fused or chained kernels.
    kernels: KernelChoice,
    fused: FusedPipelines,
    /// Buffers of the last plan of each path, reused while the next pair needs no larger ones.
    resources: Mutex<Option<Resources>>,
    fused_resources: Mutex<Option<FusedResources>>,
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
        let prefilter = GpuPrefilter::new(ctx.clone())?;
        Ok(GpuEngine {
            prefilter,
            ctx,
            pipelines,
            deformer,
            deformed_on_device: AtomicUsize::new(0),
            enhancer: Mutex::new(None),
            enhanced_on_device: AtomicUsize::new(0),
            resident: ResidentFrames::default(),
            binding_limit: None,
            window_budget: None,
            kernels: KernelChoice::Auto,
            fused: FusedPipelines::default(),
            resources: Mutex::new(None),
            fused_resources: Mutex::new(None),
        })
    }

    /// Plans, pre-processes and deforms as if the device could bind at most `bytes` per
    /// buffer (to force chunks and bands in tests).
    pub fn with_binding_limit(mut self, bytes: u64) -> Self {
        self.binding_limit = Some(bytes);
        self.deformer = self.deformer.with_binding_limit(bytes);
        self.prefilter = self.prefilter.with_binding_limit(bytes);
        self
    }

    /// Caps the window buffer of a chunk at `bytes`.
    pub fn with_window_budget(mut self, bytes: u64) -> Self {
        self.window_budget = Some(bytes);
        self
    }

    /// Forces the fused kernel or the unfused chain (for tests and benchmarks).
    pub fn with_kernels(mut self, kernels: KernelChoice) -> Self {
        self.kernels = kernels;
        self
    }

    /// The kernels this engine runs for `grid` with `settings`: the fused kernel for circular
    /// correlation of planes up to 64 × 64 where the device has the workgroup memory, unless
    /// forced either way.
    pub fn kernels_for(&self, grid: &Grid, settings: &CorrelationSettings) -> Result<Kernels> {
        let (px, py) = plane_size(grid, settings);
        let possible = !settings.linear && fused::fits_device(&self.ctx.limits, px, py);
        match (self.kernels, possible) {
            (KernelChoice::Unfused, _) | (KernelChoice::Auto, false) => Ok(Kernels::Unfused),
            (_, true) => Ok(Kernels::Fused),
            (KernelChoice::Fused, false) => Err(Error::Settings(format!(
                "the fused kernel cannot correlate {px}×{py} planes{} on {} (it needs \
                 circular correlation, planes of at most {} values and {} bytes of workgroup \
                 memory; the device has {})",
                if settings.linear {
                    " (linear correlation)"
                } else {
                    ""
                },
                self.ctx.adapter,
                crate::kernels_cpu::correlate_fused::MAX_PLANE_VALUES,
                crate::kernels_cpu::correlate_fused::workgroup_bytes(px, py),
                self.ctx.limits.max_compute_workgroup_storage_size
            ))),
        }
    }

    /// The buffers the last correlation bound, kernel by kernel (for the traffic model's test).
    pub fn bound_buffers(&self, kernels: Kernels) -> Vec<BoundBuffer> {
        let mut out = match kernels {
            Kernels::Unfused => lock(&self.resources).as_ref().map(|r| r.bound.clone()),
            Kernels::Fused => lock(&self.fused_resources)
                .as_ref()
                .map(|r| r.bound.clone()),
        }
        .unwrap_or_default();
        out.sort();
        out.dedup();
        out
    }

    pub fn context(&self) -> &Arc<GpuContext> {
        &self.ctx
    }

    pub fn adapter(&self) -> &AdapterSummary {
        &self.ctx.adapter
    }

    /// Frames deformed so far (on the device), and the bands their dispatches covered (one
    /// per frame that fits a binding).
    pub fn deformations(&self) -> (usize, usize) {
        (
            self.deformed_on_device.load(Ordering::Relaxed),
            self.deformer.bands_run(),
        )
    }

    /// Prefilter dispatches so far (two per frame that fits a binding).
    pub fn prefilter_dispatches(&self) -> usize {
        self.prefilter.dispatches()
    }

    /// Frames pre-processed so far on the device.
    pub fn enhancements(&self) -> usize {
        self.enhanced_on_device.load(Ordering::Relaxed)
    }

    /// Frames the correlation and deformation read so far: (from the device, where the
    /// pre-processing left them; uploaded from the host).
    pub fn frame_reads(&self) -> (usize, usize) {
        self.resident.reads()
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

impl GpuEngine {
    /// Runs `f` on the buffers in `slot` inside validation and out-of-memory scopes; an error
    /// of either drops the buffers, so the next pair starts afresh.
    fn scoped<R, T>(
        &self,
        slot: &Mutex<Option<R>>,
        f: impl FnOnce(&mut Option<R>) -> Result<T>,
    ) -> Result<T> {
        let mut guard = slot
            .lock()
            .map_err(|_| Error::Gpu("an earlier GPU run panicked".into()))?;
        let device = &self.ctx.device;
        let invalid = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let run = f(&mut guard);
        let oom = pollster::block_on(oom.pop());
        let invalid = pollster::block_on(invalid.pop());
        if let Some(e) = oom.or(invalid) {
            *guard = None;
            return Err(Error::Gpu(format!(
                "correlation on {}: {e}",
                self.ctx.adapter
            )));
        }
        run
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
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
        let plane = plane_size(grid, settings);
        let frames = [
            self.resident.buffer_of(&job.a.data),
            self.resident.buffer_of(&job.b.data),
        ];
        let frames = [frames[0].as_ref(), frames[1].as_ref()];
        let peaks = match self.kernels_for(grid, settings)? {
            Kernels::Unfused => self.scoped(&self.resources, |slot| {
                if !slot
                    .as_ref()
                    .is_some_and(|r| r.fits(&plan, plane.0, plane.1))
                {
                    // Free the old buffers before allocating new ones.
                    *slot = None;
                    *slot = Some(Resources::new(&self.ctx, &self.pipelines, &plan, plane)?);
                }
                let res = slot.as_mut().expect("resources were just created");
                res.run(&self.ctx, &self.pipelines, &plan, job, frames)
            })?,
            Kernels::Fused => self.scoped(&self.fused_resources, |slot| {
                if !slot
                    .as_ref()
                    .is_some_and(|r| r.fits(&plan, plane.0, plane.1))
                {
                    *slot = None;
                    let pipeline = self.fused.get(&self.ctx, plane.0 * plane.1)?;
                    *slot = Some(FusedResources::new(&self.ctx, pipeline, &plan, plane)?);
                }
                let res = slot.as_ref().expect("resources were just created");
                res.run(&self.ctx, &plan, job, frames)
            })?,
        };
        Ok(field_from_peaks(grid, &peaks, job.offsets, &self.info()))
    }

    /// Frames of any size are pre-processed, prefiltered, deformed and correlated on the
    /// device (in bands and chunks where they exceed one binding).
    fn placement(&self, _width: usize, _height: usize) -> Placement {
        Placement {
            pre: Place::Gpu,
            prefilter: Place::Gpu,
            deform: Place::Gpu,
            correlate: Place::Gpu,
        }
    }

    /// The whole chain on the device, band by band; the enhanced frame comes back to the host.
    fn enhance(&self, image: &Image, settings: &EnhanceSettings) -> Result<Image> {
        if settings.is_identity() {
            return Ok(image.clone());
        }
        let out = self.enhancer()?.apply(image, settings)?;
        self.enhanced_on_device.fetch_add(1, Ordering::Relaxed);
        Ok(out)
    }

    /// Both frames pre-processed on the device and, where each fitted one band, left there
    /// while `f` correlates them; their host copies still come back for the stages that run
    /// on the host.
    fn with_enhanced(
        &self,
        (a, b): (&Image, &Image),
        settings: &EnhanceSettings,
        f: &mut dyn FnMut(&Image, &Image) -> Result<VectorField>,
    ) -> Result<VectorField> {
        if settings.is_identity() {
            return f(a, b);
        }
        let enhancer = self.enhancer()?;
        let (ea, da) = enhancer.apply_on_device(a, settings)?;
        let (eb, db) = enhancer.apply_on_device(b, settings)?;
        self.enhanced_on_device.fetch_add(2, Ordering::Relaxed);
        let on_device: Vec<(&Image, wgpu::Buffer)> = [(&ea, da), (&eb, db)]
            .into_iter()
            .filter_map(|(img, buffer)| Some((img, buffer?)))
            .collect();
        let _held = self.resident.hold(&on_device);
        f(&ea, &eb)
    }

    /// On the device, in column strips and row bands where the frame exceeds one binding.
    fn prefilter(&self, image: &Image, degree: u32) -> Result<Vec<f32>> {
        self.prefilter
            .coefficients(&image.data, image.width, image.height, degree)
    }

    /// On the device, in row bands where the frame exceeds one binding.
    fn deform(
        &self,
        p: &DeformParams,
        image: &[f32],
        grid_u: &[f32],
        grid_v: &[f32],
        out: Vec<f32>,
    ) -> Result<Vec<f32>> {
        let on_device = self.resident.buffer_of(image);
        let out = self
            .deformer
            .deform_from(p, image, on_device.as_ref(), grid_u, grid_v, out)?;
        self.deformed_on_device.fetch_add(1, Ordering::Relaxed);
        Ok(out)
    }
}

/// Device buffers and bind groups of the chain of kernels for one plan's largest chunk.
struct Resources {
    /// Correlation plane (the window, or twice it for linear correlation).
    plane: (usize, usize),
    max_windows: usize,
    chunk: ChunkBuffers,
    extract_params: wgpu::Buffer,
    spectrum_params: wgpu::Buffer,
    peak_params: wgpu::Buffer,
    extract_bind: wgpu::BindGroup,
    spectrum_bind: wgpu::BindGroup,
    peak_bind: wgpu::BindGroup,
    /// The forward transform along the rows of the windows, the inverse along the rows of
    /// the packed planes (`column_spectrum` does the columns in between).
    forward_rows: FftPass,
    inverse_rows: FftPass,
    bound: Vec<BoundBuffer>,
}

impl Resources {
    fn new(
        ctx: &GpuContext,
        p: &Pipelines,
        plan: &ChunkPlan,
        (nx, ny): (usize, usize),
    ) -> Result<Self> {
        let twiddles = Twiddles::new(ctx, nx, ny)?;
        let chunk = ChunkBuffers::new(ctx, plan);
        let windows = buffers::storage(ctx, "windows", plan.windows_bytes);
        let packed = buffers::storage(ctx, "packed planes", plan.packed_bytes);
        let stats = buffers::storage(ctx, "window stats", plan.stats_bytes);
        let extract_params = buffers::uniform(ctx, "extract params", &ExtractParams::default());
        let spectrum_params = buffers::uniform(ctx, "spectrum params", &SpectrumParams::default());
        let peak_params = buffers::uniform(ctx, "peak params", &PeakParams::default());
        let mut bound = Vec::new();
        let extract_bind = p.extract_windows.bind_recorded(
            ctx,
            &[
                &extract_params,
                &chunk.band_a,
                &chunk.band_b,
                &windows,
                &stats,
                &chunk.offsets,
            ],
            &mut bound,
        );
        let spectrum_bind = p.column_spectrum.bind_recorded(
            ctx,
            &[&spectrum_params, &windows, &packed, twiddles.y()],
            &mut bound,
        );
        let peak_bind = p.peak_fit.bind_recorded(
            ctx,
            &[&peak_params, &packed, &stats, &chunk.results],
            &mut bound,
        );
        let forward_rows = FftPass::rows(ctx, &p.fft, &twiddles, &windows, false, &mut bound);
        let inverse_rows = FftPass::rows(ctx, &p.fft, &twiddles, &packed, true, &mut bound);
        Ok(Resources {
            plane: (nx, ny),
            max_windows: plan.max_windows,
            chunk,
            extract_params,
            spectrum_params,
            peak_params,
            extract_bind,
            spectrum_bind,
            peak_bind,
            forward_rows,
            inverse_rows,
            bound,
        })
    }

    fn fits(&self, plan: &ChunkPlan, nx: usize, ny: usize) -> bool {
        self.plane == (nx, ny) && self.max_windows >= plan.max_windows && self.chunk.fit(plan)
    }

    fn run(
        &mut self,
        ctx: &GpuContext,
        p: &Pipelines,
        plan: &ChunkPlan,
        job: &Job<'_>,
        frames: [Option<&wgpu::Buffer>; 2],
    ) -> Result<Vec<PeakResult>> {
        let (grid, settings) = (job.grid, job.settings);
        let max_dim = ctx.limits.max_compute_workgroups_per_dimension;
        let (nx, ny) = self.plane;
        self.chunk.run(ctx, plan, job, frames, |ep, pass| {
            let n = ep.n_windows as usize;
            buffers::write(ctx, &self.extract_params, &[*ep]);
            let sp = SpectrumParams {
                nx: nx as u32,
                ny: ny as u32,
                n_windows: n as u32,
                _pad: 0,
            };
            buffers::write(ctx, &self.spectrum_params, &[sp]);
            buffers::write(ctx, &self.peak_params, &[peak_params(grid, settings, n)]);
            self.forward_rows.set_windows(ctx, n);
            self.inverse_rows.set_windows(ctx, n.div_ceil(2));
            p.extract_windows
                .dispatch(pass, &self.extract_bind, n, max_dim);
            self.forward_rows.record(pass, &p.fft, max_dim);
            p.column_spectrum.dispatch(
                pass,
                &self.spectrum_bind,
                column_spectrum::workgroups(&sp),
                max_dim,
            );
            self.inverse_rows.record(pass, &p.fft, max_dim);
            p.peak_fit.dispatch(pass, &self.peak_bind, n, max_dim);
        })
    }
}
