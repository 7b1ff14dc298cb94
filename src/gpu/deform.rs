//! Host side of `shaders/deform.wgsl`: a frame resampled along a displacement predictor on the
//! device, for the window-deformation passes of multi-pass correlation. A frame larger than one
//! storage binding is deformed in row bands, each read from the frame rows its samples reach.

use super::buffers;
use super::context::GpuContext;
use super::kernels::{Kernel, Pipeline};
use crate::error::{Error, Result};
use crate::kernels_cpu::deform::{self, DeformParams};
use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// The deformation kernel on one device.
pub struct GpuDeformer {
    ctx: Arc<GpuContext>,
    pipeline: Pipeline,
    /// Caps the bytes of one binding (to force bands in tests).
    binding_limit: Option<u64>,
    /// Dispatches (bands) run so far.
    bands: AtomicUsize,
}

/// One band: the output rows and the frame rows its samples read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Band {
    pub out: Range<usize>,
    pub image: Range<usize>,
}

impl GpuDeformer {
    pub fn new(ctx: Arc<GpuContext>) -> Result<Self> {
        Ok(GpuDeformer {
            pipeline: Pipeline::new(&ctx, Kernel::Deform)?,
            ctx,
            binding_limit: None,
            bands: AtomicUsize::new(0),
        })
    }

    /// Deforms as if the device could bind at most `bytes` per buffer.
    pub fn with_binding_limit(mut self, bytes: u64) -> Self {
        self.binding_limit = Some(bytes);
        self
    }

    /// Bands dispatched so far (one per frame that fits a binding).
    pub fn bands_run(&self) -> usize {
        self.bands.load(Ordering::Relaxed)
    }

    /// The bands of `p`'s frame: as many output rows per band as fit one binding while the
    /// frame rows they read (which grow with the predictor's vertical displacement) fit one
    /// too. An error where a single output row reads more rows than a binding holds: the
    /// displacement would otherwise reach pixels the band does not hold.
    pub fn bands(&self, p: &DeformParams, grid_u: &[f32], grid_v: &[f32]) -> Result<Vec<Band>> {
        let (w, h) = (p.width as usize, p.height as usize);
        let limit = self.ctx.binding_bytes(self.binding_limit);
        let cap = (limit / (w as u64 * 4).max(1)).min(h as u64) as usize;
        if cap == 0 {
            return Err(Error::Gpu(format!(
                "one {w}-pixel row of a frame exceeds the {limit}-byte storage binding of {}",
                self.ctx.adapter
            )));
        }
        let mut out = Vec::new();
        let mut row0 = 0;
        while row0 < h {
            let mut rows = cap.min(h - row0);
            loop {
                let reads = deform::rows_read(&p.band(row0..row0 + rows, 0..0), grid_u, grid_v);
                if reads.len() <= cap {
                    out.push(Band {
                        out: row0..row0 + rows,
                        image: reads,
                    });
                    break;
                }
                if rows == 1 {
                    return Err(Error::Gpu(format!(
                        "deforming row {row0} of a {w}×{h} frame reads frame rows {}..{} ({} \
                         bytes), more than the {limit}-byte storage binding of {} holds: the \
                         predictor's vertical displacement is too large (or not finite) there",
                        reads.start,
                        reads.end,
                        reads.len() as u64 * w as u64 * 4,
                        self.ctx.adapter
                    )));
                }
                rows -= (reads.len() - cap).min(rows - 1);
            }
            row0 += rows;
        }
        Ok(out)
    }

    /// `image` (or its B-spline coefficients) resampled as `p` (the whole frame) says; the
    /// same values as [`crate::kernels_cpu::deform::run`] up to f32 rounding, for any frame
    /// size ([`GpuDeformer::bands`]).
    pub fn deform(
        &self,
        p: &DeformParams,
        image: &[f32],
        grid_u: &[f32],
        grid_v: &[f32],
    ) -> Result<Vec<f32>> {
        self.deform_from(p, image, None, grid_u, grid_v, Vec::new())
    }

    /// As [`GpuDeformer::deform`], into `result` (any length; its allocation reused); with
    /// `on_device`, a device buffer that already holds `image`, nothing of the frame goes up
    /// (bands are copied from it on the device).
    pub fn deform_from(
        &self,
        p: &DeformParams,
        image: &[f32],
        on_device: Option<&wgpu::Buffer>,
        grid_u: &[f32],
        grid_v: &[f32],
        mut result: Vec<f32>,
    ) -> Result<Vec<f32>> {
        let ctx = &*self.ctx;
        let whole = p.band(0..p.height as usize, 0..p.height as usize);
        deform::check_sizes(&whole, image, grid_u, grid_v)?;
        let w = p.width as usize;
        let bands = self.bands(p, grid_u, grid_v)?;
        let widest = |r: fn(&Band) -> usize| bands.iter().map(r).max().unwrap_or(0) * w * 4;
        let in_bytes = widest(|b| b.image.len()) as u64;
        let out_bytes = widest(|b| b.out.len()) as u64;
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let params = buffers::uniform(ctx, "deform params", &whole);
        // A device copy that one binding holds is read in place; otherwise each band's rows
        // are copied (on the device) or uploaded into one band buffer.
        let one_band = bands.len() == 1 && bands[0].image == (0..p.height as usize);
        let direct = on_device.filter(|_| one_band);
        let staged = buffers::storage(
            ctx,
            "deform image band",
            if direct.is_some() { 0 } else { in_bytes },
        );
        let img = direct.unwrap_or(&staged);
        let u = buffers::storage_init(ctx, "predictor u", grid_u);
        let v = buffers::storage_init(ctx, "predictor v", grid_v);
        let out = buffers::storage(ctx, "deformed", out_bytes);
        result.clear();
        result.reserve(w * p.height as usize);
        for band in &bands {
            if direct.is_none() {
                let rows = band.image.start * w..band.image.end * w;
                match on_device {
                    Some(frame) => copy(ctx, frame, &staged, rows),
                    None => buffers::write(ctx, &staged, &image[rows]),
                }
            }
            buffers::write(
                ctx,
                &params,
                &[p.band(band.out.clone(), band.image.clone())],
            );
            let n = band.out.len() * w;
            self.pipeline
                .run_once(ctx, &[&params, img, &u, &v, &out], n.div_ceil(256))?;
            result.extend_from_slice(&buffers::download::<f32>(ctx, &out, n)?);
            self.bands.fetch_add(1, Ordering::Relaxed);
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("deformation on {}: {e}", ctx.adapter)));
        }
        Ok(result)
    }
}

/// Copies the f32 values `values` of `from` to the start of `to` on the device.
fn copy(ctx: &GpuContext, from: &wgpu::Buffer, to: &wgpu::Buffer, values: Range<usize>) {
    let bytes = |i: usize| (i * std::mem::size_of::<f32>()) as u64;
    let mut enc = ctx
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("deform band"),
        });
    enc.copy_buffer_to_buffer(from, bytes(values.start), to, 0, bytes(values.len()));
    ctx.queue.submit([enc.finish()]);
}
