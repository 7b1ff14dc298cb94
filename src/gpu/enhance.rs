//! Image enhancement on the GPU: inversion, Gaussian background subtraction and normalisation
//! (the order of [`crate::enhance::apply`]), band by band so that a 50-Mpixel frame fits any
//! storage-binding limit. Within a band every step runs on the device; the frame's range for
//! inversion and normalisation is accumulated on the device across bands.

use super::buffers;
use super::context::GpuContext;
use super::kernels::{Kernel, Pipeline};
use crate::enhance::{gaussian_kernel, EnhanceSettings};
use crate::error::{Error, Result};
use crate::image::Image;
use crate::kernels_cpu::enhance_affine::{AffineParams, MODE_INVERT, MODE_NORMALIZE};
use crate::kernels_cpu::enhance_blur::{BlurParams, AXIS_COLUMNS_SUBTRACT, AXIS_ROWS};
use crate::kernels_cpu::enhance_minmax::{self, MinMaxParams, EMPTY};
use std::sync::Arc;

/// The enhancement kernels on one device.
pub struct GpuEnhancer {
    ctx: Arc<GpuContext>,
    minmax: Pipeline,
    affine: Pipeline,
    blur: Pipeline,
    binding_limit: Option<u64>,
}

/// Rows `y0 .. y1` of the output, computed from frame rows `in0 .. in1` (with the blur's halo).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Band {
    y0: usize,
    y1: usize,
    in0: usize,
    in1: usize,
}

impl GpuEnhancer {
    pub fn new(ctx: Arc<GpuContext>) -> Result<Self> {
        Ok(GpuEnhancer {
            minmax: Pipeline::new(&ctx, Kernel::EnhanceMinMax)?,
            affine: Pipeline::new(&ctx, Kernel::EnhanceAffine)?,
            blur: Pipeline::new(&ctx, Kernel::EnhanceBlur)?,
            ctx,
            binding_limit: None,
        })
    }

    /// Works as if the device could bind at most `bytes` per buffer (forces bands in tests).
    pub fn with_binding_limit(mut self, bytes: u64) -> Self {
        self.binding_limit = Some(bytes);
        self
    }

    fn bands(&self, img: &Image, halo: usize) -> Result<Vec<Band>> {
        let mut limit = self
            .ctx
            .limits
            .max_storage_buffer_binding_size
            .min(self.ctx.limits.max_buffer_size);
        if let Some(cap) = self.binding_limit {
            limit = limit.min(cap);
        }
        let rows = (limit / (img.width as u64 * 4)) as usize;
        if rows < 2 * halo + 1 {
            return Err(Error::Gpu(format!(
                "a band of {} rows of {} px (blur radius {halo}) exceeds the device's binding \
                 limit of {limit} bytes",
                2 * halo + 1,
                img.width
            )));
        }
        let out_rows = rows - 2 * halo;
        Ok((0..img.height)
            .step_by(out_rows)
            .map(|y0| {
                let y1 = (y0 + out_rows).min(img.height);
                Band {
                    y0,
                    y1,
                    in0: y0.saturating_sub(halo),
                    in1: (y1 + halo).min(img.height),
                }
            })
            .collect())
    }

    /// The enhanced copy of `img`; equals [`crate::enhance::apply`] up to f32 rounding.
    pub fn apply(&self, img: &Image, settings: &EnhanceSettings) -> Result<Image> {
        settings.check()?;
        if let Some(step) = settings.steps.first() {
            return Err(crate::error::Error::Gpu(format!(
                "the pre-processing step '{step}' has no GPU kernel yet: it runs on the CPU"
            )));
        }
        if settings.is_identity() || img.data.is_empty() {
            return Ok(img.clone());
        }
        let ctx = &*self.ctx;
        let w = img.width;
        let weights = settings.background.map(|bg| gaussian_kernel(&bg));
        let halo = weights.as_ref().map_or(0, |k| k.len() / 2);
        let bands = self.bands(img, halo)?;
        let band_rows = bands.iter().map(|b| b.in1 - b.in0).max().unwrap_or(0);
        let band_bytes = (band_rows * w * 4) as u64;
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);

        let src = buffers::storage(ctx, "enhance band", band_bytes);
        let tmp = buffers::storage(ctx, "enhance rows", band_bytes);
        let dst = buffers::storage(ctx, "enhance out", band_bytes);
        let w_buf =
            buffers::storage_init(ctx, "blur weights", weights.as_deref().unwrap_or(&[0.0]));
        let range_in = buffers::storage_init(ctx, "range in", &EMPTY);
        let range_out = buffers::storage_init(ctx, "range out", &EMPTY);
        let minmax_p = buffers::uniform(ctx, "minmax params", &MinMaxParams::default());
        let invert_p = buffers::uniform(ctx, "invert params", &AffineParams::default());
        let norm_p = buffers::uniform(ctx, "normalise params", &AffineParams::default());
        let rows_p = buffers::uniform(ctx, "blur rows params", &BlurParams::default());
        let cols_p = buffers::uniform(ctx, "blur columns params", &BlurParams::default());
        let max_dim = ctx.limits.max_compute_workgroups_per_dimension;
        let upload = |rows: std::ops::Range<usize>| {
            buffers::write(ctx, &src, &img.data[rows.start * w..rows.end * w])
        };
        let minmax_groups = |len: usize| len.div_ceil(enhance_minmax::GROUP_VALUES);

        // The input range, for inversion: one pass over the frame.
        if settings.invert {
            let bind = self.minmax.bind(ctx, &[&minmax_p, &src, &range_in]);
            for b in &bands {
                upload(b.y0..b.y1);
                let len = (b.y1 - b.y0) * w;
                buffers::write(
                    ctx,
                    &minmax_p,
                    &[MinMaxParams {
                        len: len as u32,
                        _pad: [0; 3],
                    }],
                );
                self.submit(|pass| {
                    self.minmax
                        .dispatch(pass, &bind, minmax_groups(len), max_dim)
                });
            }
        }

        let invert_bind = self.affine.bind(ctx, &[&invert_p, &src, &range_in]);
        let rows_bind = self.blur.bind(ctx, &[&rows_p, &src, &w_buf, &src, &tmp]);
        let cols_bind = self.blur.bind(ctx, &[&cols_p, &tmp, &w_buf, &src, &dst]);
        let minmax_out_bind = self.minmax.bind(ctx, &[&minmax_p, &dst, &range_out]);
        let norm_dst_bind = self.affine.bind(ctx, &[&norm_p, &dst, &range_out]);
        let single = bands.len() == 1;
        let mut out = Image::zeros(w, img.height);
        for b in &bands {
            upload(b.in0..b.in1);
            let in_len = (b.in1 - b.in0) * w;
            let out_len = (b.y1 - b.y0) * w;
            buffers::write(
                ctx,
                &invert_p,
                &[AffineParams {
                    len: in_len as u32,
                    mode: MODE_INVERT,
                    _pad: [0; 2],
                }],
            );
            let blur = |axis, out_row0, out_rows| BlurParams {
                width: w as u32,
                image_height: img.height as u32,
                band_row0: b.in0 as u32,
                band_rows: (b.in1 - b.in0) as u32,
                out_row0: out_row0 as u32,
                out_rows: out_rows as u32,
                radius: halo as u32,
                axis,
            };
            buffers::write(ctx, &rows_p, &[blur(AXIS_ROWS, 0, b.in1 - b.in0)]);
            buffers::write(
                ctx,
                &cols_p,
                &[blur(AXIS_COLUMNS_SUBTRACT, b.y0 - b.in0, b.y1 - b.y0)],
            );
            buffers::write(
                ctx,
                &minmax_p,
                &[MinMaxParams {
                    len: out_len as u32,
                    _pad: [0; 3],
                }],
            );
            buffers::write(
                ctx,
                &norm_p,
                &[AffineParams {
                    len: out_len as u32,
                    mode: MODE_NORMALIZE,
                    _pad: [0; 2],
                }],
            );
            let mut enc = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("enhance band"),
                });
            {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("enhance band"),
                    timestamp_writes: None,
                });
                if settings.invert {
                    self.affine
                        .dispatch(&mut pass, &invert_bind, in_len.div_ceil(256), max_dim);
                }
                if settings.background.is_some() {
                    self.blur
                        .dispatch(&mut pass, &rows_bind, in_len.div_ceil(256), max_dim);
                    self.blur
                        .dispatch(&mut pass, &cols_bind, out_len.div_ceil(256), max_dim);
                }
            }
            if settings.background.is_none() {
                let offset = ((b.y0 - b.in0) * w * 4) as u64;
                enc.copy_buffer_to_buffer(&src, offset, &dst, 0, (out_len * 4) as u64);
            }
            if settings.normalize {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("enhance range"),
                    timestamp_writes: None,
                });
                self.minmax
                    .dispatch(&mut pass, &minmax_out_bind, minmax_groups(out_len), max_dim);
                if single {
                    self.affine
                        .dispatch(&mut pass, &norm_dst_bind, out_len.div_ceil(256), max_dim);
                }
            }
            ctx.queue.submit([enc.finish()]);
            let rows: Vec<f32> = buffers::download(ctx, &dst, out_len)?;
            out.data[b.y0 * w..b.y1 * w].copy_from_slice(&rows);
        }

        // Normalisation needs the range of the whole result: a second pass over the bands.
        if settings.normalize && !single {
            let norm_bind = self.affine.bind(ctx, &[&norm_p, &src, &range_out]);
            for b in &bands {
                let len = (b.y1 - b.y0) * w;
                buffers::write(ctx, &src, &out.data[b.y0 * w..b.y1 * w]);
                buffers::write(
                    ctx,
                    &norm_p,
                    &[AffineParams {
                        len: len as u32,
                        mode: MODE_NORMALIZE,
                        _pad: [0; 2],
                    }],
                );
                self.submit(|pass| {
                    self.affine
                        .dispatch(pass, &norm_bind, len.div_ceil(256), max_dim)
                });
                let rows: Vec<f32> = buffers::download(ctx, &src, len)?;
                out.data[b.y0 * w..b.y1 * w].copy_from_slice(&rows);
            }
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("enhancement on {}: {e}", ctx.adapter)));
        }
        Ok(out)
    }

    fn submit(&self, record: impl FnOnce(&mut wgpu::ComputePass<'_>)) {
        let mut enc = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("enhance"),
            });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("enhance"),
                timestamp_writes: None,
            });
            record(&mut pass);
        }
        self.ctx.queue.submit([enc.finish()]);
    }
}
