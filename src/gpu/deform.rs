//! Host side of `shaders/deform.wgsl`: a frame resampled along a displacement predictor on the
//! device, for the window-deformation passes of multi-pass correlation.

use super::buffers;
use super::context::GpuContext;
use super::kernels::{Kernel, Pipeline};
use crate::error::{Error, Result};
use crate::kernels_cpu::deform::DeformParams;
use std::sync::Arc;

/// The deformation kernel on one device.
pub struct GpuDeformer {
    ctx: Arc<GpuContext>,
    pipeline: Pipeline,
}

impl GpuDeformer {
    pub fn new(ctx: Arc<GpuContext>) -> Result<Self> {
        Ok(GpuDeformer {
            pipeline: Pipeline::new(&ctx, Kernel::Deform)?,
            ctx,
        })
    }

    /// `image` (or its B-spline coefficients) resampled as `p` says; the same values as
    /// [`crate::kernels_cpu::deform::run`] up to f32 rounding. The frame is bound whole, so it
    /// must fit the device's storage-binding limit (a 50-Mpixel frame needs 200 MB).
    pub fn deform(
        &self,
        p: &DeformParams,
        image: &[f32],
        grid_u: &[f32],
        grid_v: &[f32],
    ) -> Result<Vec<f32>> {
        let ctx = &*self.ctx;
        let n = p.width as usize * p.height as usize;
        let cells = p.grid_nx as usize * p.grid_ny as usize;
        if image.len() != n || grid_u.len() != cells || grid_v.len() != cells || cells == 0 {
            return Err(Error::Mismatch(format!(
                "deformation of a {}×{} frame on a {}×{} grid got {} pixels and {}/{} vectors",
                p.width,
                p.height,
                p.grid_nx,
                p.grid_ny,
                image.len(),
                grid_u.len(),
                grid_v.len()
            )));
        }
        let bytes = n as u64 * 4;
        let limit = ctx
            .limits
            .max_storage_buffer_binding_size
            .min(ctx.limits.max_buffer_size);
        if bytes > limit {
            return Err(Error::Gpu(format!(
                "a {}×{} frame ({bytes} bytes) exceeds the storage-binding limit of {limit} \
                 bytes of {}",
                p.width, p.height, ctx.adapter
            )));
        }
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let params = buffers::uniform(ctx, "deform params", p);
        let img = buffers::storage_init(ctx, "deform image", image);
        let u = buffers::storage_init(ctx, "predictor u", grid_u);
        let v = buffers::storage_init(ctx, "predictor v", grid_v);
        let out = buffers::storage(ctx, "deformed", bytes);
        self.pipeline
            .run_once(ctx, &[&params, &img, &u, &v, &out], n.div_ceil(256))?;
        let result = buffers::download(ctx, &out, n)?;
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("deformation on {}: {e}", ctx.adapter)));
        }
        Ok(result)
    }
}
