//! The pre-processing chain on the GPU ([`crate::enhance::apply`], any order of steps), band by
//! band so that a 50-Mpixel frame fits any storage-binding limit.
//!
//! Each step is one or more sweeps over the frame's bands: a band is the step's output rows
//! plus a halo as wide as the step's support, so that banded and whole frames give the same
//! result. Steps that depend on the whole frame (range, quantiles, mean local variance, CLAHE's
//! tile histograms) first sweep to accumulate their statistics (on the device where they
//! combine with atomics, otherwise as small per-workgroup partial sums added on the host in
//! f64), then sweep to apply them. A frame that fits one band goes up once and stays on the
//! device for the whole chain (and, through [`GpuEnhancer::apply_on_device`], for the
//! correlation after it); a larger one returns to the host between steps.

use super::buffers;
use super::context::GpuContext;
use super::kernels::{Kernel, Pipeline};
use crate::enhance::EnhanceSettings;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::kernels_cpu::enhance_minmax::THREADS;
use bytemuck::Pod;
use std::sync::Arc;

/// The enhancement kernels on one device.
pub struct GpuEnhancer {
    ctx: Arc<GpuContext>,
    pub(super) k: Kernels,
    binding_limit: Option<u64>,
}

pub(super) struct Kernels {
    pub minmax: Pipeline,
    pub affine: Pipeline,
    pub blur: Pipeline,
    pub pointwise: Pipeline,
    pub moments: Pipeline,
    pub histogram: Pipeline,
    pub wiener: Pipeline,
    pub clahe: Pipeline,
}

/// Output rows `y0 .. y1` of the frame, computed from frame rows `in0 .. in1` (with the halo).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Band {
    pub y0: usize,
    pub y1: usize,
    pub in0: usize,
    pub in1: usize,
}

impl Band {
    pub fn in_rows(&self) -> usize {
        self.in1 - self.in0
    }

    pub fn out_rows(&self) -> usize {
        self.y1 - self.y0
    }
}

/// The band buffers: `src` holds the band's input, `dst` a step's output rows, `t1`–`t3` the
/// intermediate results of the steps with several kernels.
pub(super) struct BandBuffers {
    pub src: wgpu::Buffer,
    pub t1: wgpu::Buffer,
    pub t2: wgpu::Buffer,
    pub t3: wgpu::Buffer,
    pub dst: wgpu::Buffer,
}

/// The frame being enhanced, with its band buffers.
pub(super) struct Frame<'a> {
    pub ctx: &'a GpuContext,
    pub k: &'a Kernels,
    pub width: usize,
    pub height: usize,
    /// The frame between steps; stale while `resident`.
    img: Image,
    /// Frame rows one band may hold.
    limit_rows: usize,
    limit: u64,
    /// The whole frame is one band: it stays in `bufs.src` between steps.
    single: bool,
    resident: bool,
    pub bufs: BandBuffers,
}

/// Commands of one band, submitted together; the uniforms and bind groups they use live until
/// the submission.
pub(super) struct Batch<'a> {
    ctx: &'a GpuContext,
    enc: wgpu::CommandEncoder,
    keep: Vec<(wgpu::Buffer, wgpu::BindGroup)>,
}

impl<'a> Batch<'a> {
    pub fn new(ctx: &'a GpuContext) -> Self {
        let enc = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("enhance"),
            });
        Batch {
            ctx,
            enc,
            keep: Vec::new(),
        }
    }

    /// One dispatch of `kernel` with `params` at binding 0 and `bufs` at bindings 1, 2, ….
    pub fn run<T: Pod>(
        &mut self,
        kernel: &Pipeline,
        params: &T,
        bufs: &[&wgpu::Buffer],
        groups: usize,
    ) {
        let uniform = buffers::uniform(self.ctx, kernel.kernel.name(), params);
        let mut all = vec![&uniform];
        all.extend_from_slice(bufs);
        let bind = kernel.bind(self.ctx, &all);
        {
            let mut pass = self.enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(kernel.kernel.name()),
                timestamp_writes: None,
            });
            kernel.dispatch(
                &mut pass,
                &bind,
                groups,
                self.ctx.limits.max_compute_workgroups_per_dimension,
            );
        }
        self.keep.push((uniform, bind));
    }

    /// Copies `values` f32 from `src` (from value `from`) to the start of `dst`.
    pub fn copy(&mut self, src: &wgpu::Buffer, from: usize, dst: &wgpu::Buffer, values: usize) {
        if values > 0 {
            self.enc
                .copy_buffer_to_buffer(src, (from * 4) as u64, dst, 0, (values * 4) as u64);
        }
    }

    pub fn clear(&mut self, buffer: &wgpu::Buffer) {
        self.enc.clear_buffer(buffer, 0, None);
    }

    pub fn submit(self) {
        self.ctx.queue.submit([self.enc.finish()]);
    }
}

/// Workgroups of [`THREADS`] invocations covering `len` values.
pub(super) fn groups(len: usize) -> usize {
    len.div_ceil(THREADS)
}

impl<'a> Frame<'a> {
    fn new(ctx: &'a GpuContext, k: &'a Kernels, img: &Image, limit: u64) -> Result<Self> {
        let width = img.width;
        let limit_rows = (limit / (width as u64 * 4)) as usize;
        if limit_rows == 0 {
            return Err(Error::Gpu(format!(
                "one row of {width} px exceeds the device's binding limit of {limit} bytes"
            )));
        }
        let rows = limit_rows.min(img.height);
        let bytes = (rows * width * 4) as u64;
        let buffer = |label| buffers::storage(ctx, label, bytes);
        Ok(Frame {
            ctx,
            k,
            width,
            height: img.height,
            img: img.clone(),
            limit_rows,
            limit,
            single: img.height <= limit_rows,
            resident: false,
            bufs: BandBuffers {
                src: buffer("enhance band"),
                t1: buffer("enhance t1"),
                t2: buffer("enhance t2"),
                t3: buffer("enhance t3"),
                dst: buffer("enhance out"),
            },
        })
    }

    pub fn limit_rows(&self) -> usize {
        self.limit_rows
    }

    pub fn pixels(&self) -> usize {
        self.width * self.height
    }

    /// The bands of a step whose output row depends on `halo` rows either side.
    pub fn bands(&self, halo: usize) -> Result<Vec<Band>> {
        if self.single {
            return Ok(vec![Band {
                y0: 0,
                y1: self.height,
                in0: 0,
                in1: self.height,
            }]);
        }
        if self.limit_rows < 2 * halo + 1 {
            return Err(Error::Gpu(format!(
                "a band of {} rows of {} px (halo {halo}) exceeds the device's binding limit of \
                 {} bytes",
                2 * halo + 1,
                self.width,
                self.limit
            )));
        }
        let out_rows = self.limit_rows - 2 * halo;
        Ok((0..self.height)
            .step_by(out_rows)
            .map(|y0| {
                let y1 = (y0 + out_rows).min(self.height);
                Band {
                    y0,
                    y1,
                    in0: y0.saturating_sub(halo),
                    in1: (y1 + halo).min(self.height),
                }
            })
            .collect())
    }

    /// Runs `record` on each band of `halo` with the band's input in `bufs.src`. When `writes`,
    /// `record` leaves the band's output rows in `bufs.dst` and they become the frame.
    pub fn sweep(
        &mut self,
        halo: usize,
        writes: bool,
        mut record: impl FnMut(&BandBuffers, &Band) -> Result<()>,
    ) -> Result<()> {
        let w = self.width;
        let mut next = if writes && !self.single {
            vec![0.0f32; self.pixels()]
        } else {
            Vec::new()
        };
        for band in self.bands(halo)? {
            if !self.resident {
                let rows = &self.img.data[band.in0 * w..band.in1 * w];
                buffers::write(self.ctx, &self.bufs.src, rows);
                self.resident = self.single;
            }
            record(&self.bufs, &band)?;
            if writes {
                let len = band.out_rows() * w;
                if self.single {
                    let mut batch = Batch::new(self.ctx);
                    batch.copy(&self.bufs.dst, 0, &self.bufs.src, len);
                    batch.submit();
                } else {
                    let rows: Vec<f32> = buffers::download(self.ctx, &self.bufs.dst, len)?;
                    next[band.y0 * w..band.y1 * w].copy_from_slice(&rows);
                }
            }
        }
        if writes && !self.single {
            self.img.data = next;
        }
        Ok(())
    }

    /// The enhanced frame and, when it stayed on the device, the buffer holding it.
    fn finish(mut self) -> Result<(Image, Option<wgpu::Buffer>)> {
        if !self.resident {
            return Ok((self.img, None));
        }
        self.img.data = buffers::download(self.ctx, &self.bufs.src, self.pixels())?;
        Ok((self.img, Some(self.bufs.src)))
    }
}

impl GpuEnhancer {
    pub fn new(ctx: Arc<GpuContext>) -> Result<Self> {
        let k = Kernels {
            minmax: Pipeline::new(&ctx, Kernel::EnhanceMinMax)?,
            affine: Pipeline::new(&ctx, Kernel::EnhanceAffine)?,
            blur: Pipeline::new(&ctx, Kernel::EnhanceBlur)?,
            pointwise: Pipeline::new(&ctx, Kernel::EnhancePointwise)?,
            moments: Pipeline::new(&ctx, Kernel::EnhanceMoments)?,
            histogram: Pipeline::new(&ctx, Kernel::EnhanceHistogram)?,
            wiener: Pipeline::new(&ctx, Kernel::EnhanceWiener)?,
            clahe: Pipeline::new(&ctx, Kernel::EnhanceClahe)?,
        };
        Ok(GpuEnhancer {
            ctx,
            k,
            binding_limit: None,
        })
    }

    /// Works as if the device could bind at most `bytes` per buffer (forces bands in tests).
    pub fn with_binding_limit(mut self, bytes: u64) -> Self {
        self.binding_limit = Some(bytes);
        self
    }

    pub fn context(&self) -> &Arc<GpuContext> {
        &self.ctx
    }

    /// The enhanced copy of `img`; equals [`crate::enhance::apply`] up to f32 rounding.
    pub fn apply(&self, img: &Image, settings: &EnhanceSettings) -> Result<Image> {
        Ok(self.apply_on_device(img, settings)?.0)
    }

    /// As [`GpuEnhancer::apply`], with the device buffer that holds the enhanced frame whole
    /// (row-major, `width × height` f32) when the frame fitted one band; `None` when it went
    /// through the host band by band, or when there was nothing to do.
    pub fn apply_on_device(
        &self,
        img: &Image,
        settings: &EnhanceSettings,
    ) -> Result<(Image, Option<wgpu::Buffer>)> {
        settings.check()?;
        if settings.is_identity() || img.data.is_empty() {
            return Ok((img.clone(), None));
        }
        let ctx = &*self.ctx;
        let limit = ctx.binding_bytes(self.binding_limit);
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut frame = Frame::new(ctx, &self.k, img, limit)?;
        for step in settings.chain() {
            frame.step(&step)?;
        }
        let out = frame.finish()?;
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("enhancement on {}: {e}", ctx.adapter)));
        }
        Ok(out)
    }
}
