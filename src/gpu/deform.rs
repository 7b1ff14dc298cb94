//! Host side of `shaders/deform.wgsl`: a frame resampled along a displacement predictor on the
//! device, for the window-deformation passes of multi-pass correlation.

use super::buffers;
use super::context::GpuContext;
use super::kernels::{Kernel, Pipeline};
use crate::error::{Error, Result};
use crate::kernels_cpu::deform::{self, DeformParams};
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

    /// The largest frame (bytes) the kernel can bind whole.
    fn frame_limit(&self) -> u64 {
        let l = &self.ctx.limits;
        l.max_storage_buffer_binding_size.min(l.max_buffer_size)
    }

    /// Whether a frame of `p`'s size fits the device's binding limit.
    pub fn fits(&self, p: &DeformParams) -> bool {
        self.fits_frame(p.width as usize, p.height as usize)
    }

    /// Whether a `width × height` frame fits the device's binding limit.
    pub fn fits_frame(&self, width: usize, height: usize) -> bool {
        width as u64 * height as u64 * 4 <= self.frame_limit()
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
        self.deform_from(p, image, None, grid_u, grid_v)
    }

    /// As [`GpuDeformer::deform`]; with `on_device`, a device buffer that already holds
    /// `image`, nothing of the frame goes up.
    pub fn deform_from(
        &self,
        p: &DeformParams,
        image: &[f32],
        on_device: Option<&wgpu::Buffer>,
        grid_u: &[f32],
        grid_v: &[f32],
    ) -> Result<Vec<f32>> {
        let ctx = &*self.ctx;
        let n = p.width as usize * p.height as usize;
        deform::check_sizes(p, image, grid_u, grid_v)?;
        let bytes = n as u64 * 4;
        if !self.fits(p) {
            let limit = self.frame_limit();
            return Err(Error::Gpu(format!(
                "a {}×{} frame ({bytes} bytes) exceeds the storage-binding limit of {limit} \
                 bytes of {}",
                p.width, p.height, ctx.adapter
            )));
        }
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let params = buffers::uniform(ctx, "deform params", p);
        let uploaded;
        let img = match on_device {
            Some(buffer) => buffer,
            None => {
                uploaded = buffers::storage_init(ctx, "deform image", image);
                &uploaded
            }
        };
        let u = buffers::storage_init(ctx, "predictor u", grid_u);
        let v = buffers::storage_init(ctx, "predictor v", grid_v);
        let out = buffers::storage(ctx, "deformed", bytes);
        self.pipeline
            .run_once(ctx, &[&params, img, &u, &v, &out], n.div_ceil(256))?;
        let result = buffers::download(ctx, &out, n)?;
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("deformation on {}: {e}", ctx.adapter)));
        }
        Ok(result)
    }
}
