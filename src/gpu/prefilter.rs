//! Host side of `shaders/bspline_prefilter.wgsl`: the B-spline coefficients of a frame on the
//! device, for multi-pass deformation with `--interp bspline` / `bspline5`. A frame beyond one
//! storage binding is filtered in strips of whole columns (gathered on the host), then in bands
//! of whole rows: each line is filtered whole, so the coefficients do not depend on the split.

use super::buffers;
use super::context::GpuContext;
use super::kernels::{Kernel, Pipeline};
use crate::error::{Error, Result};
use crate::kernels_cpu::bspline_prefilter::{PrefilterParams, AXIS_COLUMNS, AXIS_ROWS};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// The prefilter kernel on one device.
pub struct GpuPrefilter {
    ctx: Arc<GpuContext>,
    pipeline: Pipeline,
    /// Caps the bytes of one binding (to force strips and bands in tests).
    binding_limit: Option<u64>,
    /// Dispatches run so far.
    dispatches: AtomicUsize,
}

impl GpuPrefilter {
    pub fn new(ctx: Arc<GpuContext>) -> Result<Self> {
        Ok(GpuPrefilter {
            pipeline: Pipeline::new(&ctx, Kernel::BsplinePrefilter)?,
            ctx,
            binding_limit: None,
            dispatches: AtomicUsize::new(0),
        })
    }

    /// Filters as if the device could bind at most `bytes` per buffer.
    pub fn with_binding_limit(mut self, bytes: u64) -> Self {
        self.binding_limit = Some(bytes);
        self
    }

    /// Dispatches run so far (two per frame that fits a binding).
    pub fn dispatches(&self) -> usize {
        self.dispatches.load(Ordering::Relaxed)
    }

    /// The cubic (`degree` 3) or quintic (5) B-spline coefficients of a `width × height`
    /// frame; equal to [`crate::kernels_cpu::bspline_prefilter::bspline_coefficients`] (and
    /// `bspline5_coefficients`) up to f32 rounding.
    pub fn coefficients(
        &self,
        image: &[f32],
        width: usize,
        height: usize,
        degree: u32,
    ) -> Result<Vec<f32>> {
        if image.len() != width * height {
            return Err(Error::Mismatch(format!(
                "the prefilter of a {width}×{height} frame got {} pixels",
                image.len()
            )));
        }
        if image.is_empty() {
            return Ok(Vec::new());
        }
        let limit = self.ctx.binding_bytes(self.binding_limit);
        let values = (limit / 4) as usize;
        if values < width.max(height) {
            return Err(Error::Gpu(format!(
                "the B-spline prefilter of a {width}×{height} frame needs a whole row and a \
                 whole column in one binding ({} bytes), more than the {limit} bytes of {}",
                width.max(height) * 4,
                self.ctx.adapter
            )));
        }
        let ctx = &*self.ctx;
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let params = buffers::uniform(ctx, "prefilter params", &PrefilterParams::default());
        let buffer = buffers::storage(ctx, "prefilter lines", (values.min(image.len()) * 4) as u64);
        let result = if image.len() <= values {
            // One binding: both passes on the device, one upload and one download.
            buffers::write(ctx, &buffer, image);
            for axis in [AXIS_COLUMNS, AXIS_ROWS] {
                let p = PrefilterParams::new(width, height, axis, degree);
                self.dispatch(&params, &buffer, &p)?;
            }
            buffers::download(ctx, &buffer, image.len())?
        } else {
            // Strips of whole columns, then bands of whole rows.
            let mut out = image.to_vec();
            let strip = values / height;
            for x0 in (0..width).step_by(strip) {
                let sw = strip.min(width - x0);
                let gathered: Vec<f32> = out
                    .chunks_exact(width)
                    .flat_map(|row| &row[x0..x0 + sw])
                    .copied()
                    .collect();
                buffers::write(ctx, &buffer, &gathered);
                let p = PrefilterParams::new(sw, height, AXIS_COLUMNS, degree);
                self.dispatch(&params, &buffer, &p)?;
                let filtered = buffers::download::<f32>(ctx, &buffer, gathered.len())?;
                for (row, src) in out.chunks_exact_mut(width).zip(filtered.chunks_exact(sw)) {
                    row[x0..x0 + sw].copy_from_slice(src);
                }
            }
            let band = values / width;
            for rows in out.chunks_mut(band * width) {
                buffers::write(ctx, &buffer, rows);
                let p = PrefilterParams::new(width, rows.len() / width, AXIS_ROWS, degree);
                self.dispatch(&params, &buffer, &p)?;
                rows.copy_from_slice(&buffers::download::<f32>(ctx, &buffer, rows.len())?);
            }
            out
        };
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("prefilter on {}: {e}", ctx.adapter)));
        }
        Ok(result)
    }

    /// One pass of `p` over the lines in `buffer`.
    fn dispatch(
        &self,
        params: &wgpu::Buffer,
        buffer: &wgpu::Buffer,
        p: &PrefilterParams,
    ) -> Result<()> {
        buffers::write(&self.ctx, params, &[*p]);
        let lines = p.lines().1;
        self.pipeline
            .run_once(&self.ctx, &[params, buffer], lines.div_ceil(256))?;
        self.dispatches.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }
}
