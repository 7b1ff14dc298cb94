//! Host side of `shaders/correlate_fused.wgsl`: which devices and windows it serves, its
//! pipelines (one per plane size, which a pipeline constant sets), and the buffers of one plan.

use super::chunks::ChunkBuffers;
use super::context::GpuContext;
use super::fft::Twiddles;
use super::kernels::{Kernel, Pipeline};
use super::{buffers, BoundBuffer};
use crate::correlate::params::peak_params;
use crate::correlate::Job;
use crate::error::Result;
use crate::kernels_cpu::correlate_fused::{self, FusedParams, PLANE_VALUES_OVERRIDE};
use crate::kernels_cpu::peak_fit::PeakResult;
use crate::plan::{ChunkPlan, DeviceLimits};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// Which correlation kernels the engine runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum KernelChoice {
    /// The fused kernel where the windows and the device allow it, else the chain.
    #[default]
    Auto,
    /// Always the fused kernel (an error where it cannot run).
    Fused,
    /// Always the unfused chain of kernels.
    Unfused,
}

/// Whether a device with `limits` can run the fused kernel on `nx × ny` planes.
pub fn fits_device(limits: &DeviceLimits, nx: usize, ny: usize) -> bool {
    correlate_fused::supports(nx, ny)
        && correlate_fused::workgroup_bytes(nx, ny)
            <= limits.max_compute_workgroup_storage_size as u64
}

/// The fused kernel compiled for each plane size asked for so far.
#[derive(Default)]
pub struct FusedPipelines {
    by_values: Mutex<HashMap<usize, Arc<Pipeline>>>,
}

impl FusedPipelines {
    pub fn get(&self, ctx: &GpuContext, values: usize) -> Result<Arc<Pipeline>> {
        let mut map = self.by_values.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(p) = map.get(&values) {
            return Ok(p.clone());
        }
        let p = Arc::new(Pipeline::with_constants(
            ctx,
            Kernel::CorrelateFused,
            &[(PLANE_VALUES_OVERRIDE, values as f64)],
        )?);
        map.insert(values, p.clone());
        Ok(p)
    }
}

/// Buffers and bind group of one plan's largest chunk.
pub struct FusedResources {
    plane: (usize, usize),
    chunk: ChunkBuffers,
    params: wgpu::Buffer,
    _twiddles: Twiddles,
    pipeline: Arc<Pipeline>,
    bind: wgpu::BindGroup,
    pub bound: Vec<BoundBuffer>,
}

impl FusedResources {
    pub fn new(
        ctx: &GpuContext,
        pipeline: Arc<Pipeline>,
        plan: &ChunkPlan,
        (nx, ny): (usize, usize),
    ) -> Result<Self> {
        let twiddles = Twiddles::new(ctx, nx, ny)?;
        let chunk = ChunkBuffers::new(ctx, plan);
        let params = buffers::uniform(ctx, "fused params", &FusedParams::default());
        let mut bound = Vec::new();
        let bind = pipeline.bind_recorded(
            ctx,
            &[
                &params,
                &chunk.band_a,
                &chunk.band_b,
                &chunk.offsets,
                twiddles.x(),
                twiddles.y(),
                &chunk.results,
            ],
            &mut bound,
        );
        Ok(FusedResources {
            plane: (nx, ny),
            chunk,
            params,
            _twiddles: twiddles,
            pipeline,
            bind,
            bound,
        })
    }

    pub fn fits(&self, plan: &ChunkPlan, nx: usize, ny: usize) -> bool {
        self.plane == (nx, ny) && self.chunk.fit(plan)
    }

    pub fn run(
        &self,
        ctx: &GpuContext,
        plan: &ChunkPlan,
        job: &Job<'_>,
        frames: [Option<&wgpu::Buffer>; 2],
    ) -> Result<Vec<PeakResult>> {
        let max_dim = ctx.limits.max_compute_workgroups_per_dimension;
        self.chunk.run(ctx, plan, job, frames, |ep, pass| {
            let n = ep.n_windows as usize;
            let p = FusedParams {
                extract: *ep,
                peak: peak_params(job.grid, job.settings, n),
            };
            buffers::write(ctx, &self.params, &[p]);
            self.pipeline.dispatch(pass, &self.bind, n, max_dim);
        })
    }
}
