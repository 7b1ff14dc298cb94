//! Host side of `shaders/fft.wgsl`: twiddle tables (f64 on the host) and the two passes (rows,
//! then columns) of a batched 2-D transform, recorded into a compute pass.

use super::buffers;
use super::context::GpuContext;
use super::kernels::Pipeline;
use super::BoundBuffer;
use crate::error::{Error, Result};
use crate::kernels_cpu::fft::{self, FftParams};
use crate::kernels_cpu::Complex32;

/// Twiddle tables for the two axes of one window size.
pub struct Twiddles {
    pub nx: usize,
    pub ny: usize,
    x: wgpu::Buffer,
    y: wgpu::Buffer,
}

impl Twiddles {
    pub fn new(ctx: &GpuContext, nx: usize, ny: usize) -> Result<Self> {
        if !fft::supported(nx) || !fft::supported(ny) {
            return Err(Error::Settings(format!(
                "the GPU FFT needs power-of-two sizes from {} to {} px, not {nx}×{ny}",
                fft::MIN_SIZE,
                fft::MAX_SIZE
            )));
        }
        Ok(Twiddles {
            nx,
            ny,
            x: buffers::storage_init(ctx, "twiddles x", &fft::twiddles(nx)),
            y: buffers::storage_init(ctx, "twiddles y", &fft::twiddles(ny)),
        })
    }

    /// The table of the x axis (rows).
    pub fn x(&self) -> &wgpu::Buffer {
        &self.x
    }

    /// The table of the y axis (columns).
    pub fn y(&self) -> &wgpu::Buffer {
        &self.y
    }
}

/// One pass of the kernel along one axis of a buffer of windows, in one direction.
pub struct FftPass {
    params: FftParams,
    uniform: wgpu::Buffer,
    bind: wgpu::BindGroup,
}

impl FftPass {
    /// The pass along the rows of `data`'s `nx × ny` windows.
    pub fn rows(
        ctx: &GpuContext,
        pipeline: &Pipeline,
        twiddles: &Twiddles,
        data: &wgpu::Buffer,
        inverse: bool,
        bound: &mut Vec<BoundBuffer>,
    ) -> Self {
        let params = FftParams::rows(twiddles.nx, twiddles.ny, 0, inverse);
        FftPass::new(ctx, pipeline, params, data, &twiddles.x, bound)
    }

    /// The pass along the columns.
    pub fn columns(
        ctx: &GpuContext,
        pipeline: &Pipeline,
        twiddles: &Twiddles,
        data: &wgpu::Buffer,
        inverse: bool,
        bound: &mut Vec<BoundBuffer>,
    ) -> Self {
        let params = FftParams::columns(twiddles.nx, twiddles.ny, 0, inverse);
        FftPass::new(ctx, pipeline, params, data, &twiddles.y, bound)
    }

    fn new(
        ctx: &GpuContext,
        pipeline: &Pipeline,
        params: FftParams,
        data: &wgpu::Buffer,
        tw: &wgpu::Buffer,
        bound: &mut Vec<BoundBuffer>,
    ) -> Self {
        let uniform = buffers::uniform(ctx, "fft params", &params);
        let bind = pipeline.bind_recorded(ctx, &[&uniform, data, tw], bound);
        FftPass {
            params,
            uniform,
            bind,
        }
    }

    /// Sets the number of windows the next recorded pass covers (queued write: takes effect
    /// at the next submission).
    pub fn set_windows(&mut self, ctx: &GpuContext, n_windows: usize) {
        self.params.lines = n_windows as u32 * self.params.lines_per_window;
        buffers::write(ctx, &self.uniform, &[self.params]);
    }

    /// Records the pass.
    pub fn record(&self, pass: &mut wgpu::ComputePass<'_>, pipeline: &Pipeline, max_per_dim: u32) {
        pipeline.dispatch(pass, &self.bind, self.params.workgroups(), max_per_dim);
    }
}

/// Rows-then-columns passes over one buffer of `ny × nx` windows, in one direction.
pub struct Fft2dPasses {
    rows: FftPass,
    columns: FftPass,
    /// The buffers both passes bind.
    pub bound: Vec<BoundBuffer>,
}

impl Fft2dPasses {
    pub fn new(
        ctx: &GpuContext,
        pipeline: &Pipeline,
        twiddles: &Twiddles,
        data: &wgpu::Buffer,
        inverse: bool,
    ) -> Self {
        let mut bound = Vec::new();
        let rows = FftPass::rows(ctx, pipeline, twiddles, data, inverse, &mut bound);
        let columns = FftPass::columns(ctx, pipeline, twiddles, data, inverse, &mut bound);
        Fft2dPasses {
            rows,
            columns,
            bound,
        }
    }

    /// Sets the number of windows the next recorded transform covers.
    pub fn set_windows(&mut self, ctx: &GpuContext, n_windows: usize) {
        self.rows.set_windows(ctx, n_windows);
        self.columns.set_windows(ctx, n_windows);
    }

    /// Records both passes.
    pub fn record(&self, pass: &mut wgpu::ComputePass<'_>, pipeline: &Pipeline, max_per_dim: u32) {
        self.rows.record(pass, pipeline, max_per_dim);
        self.columns.record(pass, pipeline, max_per_dim);
    }
}

/// Transforms `data` (`n_windows × ny × nx`, row-major) on the GPU and returns the result:
/// the kernel on its own, for tests and benchmarks.
pub fn fft2d(
    ctx: &GpuContext,
    pipeline: &Pipeline,
    data: &[Complex32],
    nx: usize,
    ny: usize,
    inverse: bool,
) -> Result<Vec<Complex32>> {
    let twiddles = Twiddles::new(ctx, nx, ny)?;
    if !data.len().is_multiple_of(nx * ny) {
        return Err(Error::Mismatch(format!(
            "{} values are not a whole number of {nx}×{ny} windows",
            data.len()
        )));
    }
    let n_windows = data.len() / (nx * ny);
    let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
    let buffer = buffers::storage_init(ctx, "fft data", data);
    let mut passes = Fft2dPasses::new(ctx, pipeline, &twiddles, &buffer, inverse);
    passes.set_windows(ctx, n_windows);
    let mut enc = ctx
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("fft") });
    {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("fft"),
            timestamp_writes: None,
        });
        passes.record(
            &mut pass,
            pipeline,
            ctx.limits.max_compute_workgroups_per_dimension,
        );
    }
    ctx.queue.submit([enc.finish()]);
    let out = buffers::download(ctx, &buffer, data.len())?;
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(Error::Gpu(format!("FFT on {}: {e}", ctx.adapter)));
    }
    Ok(out)
}
