//! Host side of `shaders/median_test.wgsl`: the iterated normalised median test of a vector
//! field on the device, all passes in one submission and one read-back. A pass that rejects
//! nothing leaves the statuses as they are, so the passes after it change nothing either;
//! the counts say which pass was the last to reject.

use super::buffers;
use super::context::GpuContext;
use super::kernels::{Kernel, Pipeline};
use crate::error::{Error, Result};
use crate::kernels_cpu::median_test::{self, MedianParams, STAGE_REJECT, STAGE_SCORE};
use std::sync::Arc;

/// The median-test kernel on one device.
pub struct GpuMedianTest {
    ctx: Arc<GpuContext>,
    pipeline: Pipeline,
}

impl GpuMedianTest {
    pub fn new(ctx: Arc<GpuContext>) -> Result<Self> {
        Ok(GpuMedianTest {
            pipeline: Pipeline::new(&ctx, Kernel::MedianTest)?,
            ctx,
        })
    }

    /// The scores of one pass over `status` ([`median_test::VALID`] or not; valid vectors
    /// must be finite), as the twin's [`median_test::score`] up to f32 rounding.
    pub fn scores(
        &self,
        p: MedianParams,
        u: &[f32],
        v: &[f32],
        status: &[u32],
    ) -> Result<Vec<f32>> {
        let mut status = status.to_vec();
        Ok(self.dispatch(p, u, v, &mut status, 1, false)?.1)
    }

    /// Up to `iterations` passes of the test, rejecting into `status`
    /// ([`median_test::REJECTED`]); returns the vectors each pass rejected, up to and
    /// including the first pass that rejected none.
    pub fn passes(
        &self,
        p: MedianParams,
        u: &[f32],
        v: &[f32],
        status: &mut [u32],
        iterations: usize,
    ) -> Result<Vec<u32>> {
        let (mut counts, _) = self.dispatch(p, u, v, status, iterations, true)?;
        if let Some(i) = counts.iter().position(|&c| c == 0) {
            counts.truncate(i + 1);
        }
        Ok(counts)
    }

    /// `iterations` passes (only their score stage without `reject`); the counts and the
    /// last scores.
    fn dispatch(
        &self,
        p: MedianParams,
        u: &[f32],
        v: &[f32],
        status: &mut [u32],
        iterations: usize,
        reject: bool,
    ) -> Result<(Vec<u32>, Vec<f32>)> {
        let ctx = &*self.ctx;
        let n = (p.nx * p.ny) as usize;
        // The kernel's private neighbour arrays hold the widest neighbourhood of radius 3.
        if !(1..=3).contains(&p.radius) {
            return Err(Error::Gpu(format!(
                "median test of radius {}: the kernel takes radius 1, 2 or 3",
                p.radius
            )));
        }
        if n == 0 || u.len() != n || v.len() != n || status.len() != n || iterations == 0 {
            return Err(Error::Gpu(format!(
                "median test of a {}×{} grid given {} u, {} v and {} statuses in {iterations} \
                 passes",
                p.nx,
                p.ny,
                u.len(),
                v.len(),
                status.len()
            )));
        }
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let bu = buffers::storage_init(ctx, "median u", u);
        let bv = buffers::storage_init(ctx, "median v", v);
        let bs = buffers::storage_init(ctx, "median status", status);
        let score = buffers::storage(ctx, "median score", (n * 4) as u64);
        let counts = buffers::storage_init(ctx, "median counts", &vec![0u32; iterations]);
        let stages: &[u32] = if reject {
            &[STAGE_SCORE, STAGE_REJECT]
        } else {
            &[STAGE_SCORE]
        };
        // One uniform per dispatch: a queue write would reach them all before the first runs.
        let dispatches: Vec<wgpu::BindGroup> = (0..iterations)
            .flat_map(|i| stages.iter().map(move |&stage| (i, stage)))
            .map(|(i, stage)| {
                let params = MedianParams {
                    stage,
                    iteration: i as u32,
                    ..p
                };
                let uniform = buffers::uniform(ctx, "median params", &params);
                self.pipeline
                    .bind(ctx, &[&uniform, &bu, &bv, &bs, &score, &counts])
            })
            .collect();
        let mut enc = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("median test"),
            });
        for bind in &dispatches {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("median test"),
                timestamp_writes: None,
            });
            self.pipeline.dispatch(
                &mut pass,
                bind,
                n.div_ceil(median_test::THREADS),
                ctx.limits.max_compute_workgroups_per_dimension,
            );
        }
        ctx.queue.submit([enc.finish()]);
        status.copy_from_slice(&buffers::download::<u32>(ctx, &bs, n)?);
        let c = buffers::download::<u32>(ctx, &counts, iterations)?;
        let s = buffers::download::<f32>(ctx, &score, n)?;
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!("median test on {}: {e}", ctx.adapter)));
        }
        Ok((c, s))
    }
}
