//! The chunk loop both correlation paths share: per chunk of a plan the bands of both frames
//! go up (or are copied on the device from frames already there) with frame B's window
//! offsets, the path records its dispatches, and the chunk's results are copied into one
//! read-back buffer of the pair, with at most two chunks in flight.

use super::buffers;
use super::context::GpuContext;
use crate::correlate::params::extract_params_for;
use crate::correlate::Job;
use crate::error::{Error, Result};
use crate::kernels_cpu::extract_windows::ExtractParams;
use crate::kernels_cpu::peak_fit::PeakResult;
use crate::plan::ChunkPlan;

/// The buffers every chunk uses: both bands, the offsets, the results and the read-back.
pub struct ChunkBuffers {
    pub band_a: wgpu::Buffer,
    pub band_b: wgpu::Buffer,
    pub offsets: wgpu::Buffer,
    pub results: wgpu::Buffer,
    pub readback: wgpu::Buffer,
}

impl ChunkBuffers {
    pub fn new(ctx: &GpuContext, plan: &ChunkPlan) -> Self {
        ChunkBuffers {
            band_a: buffers::storage(ctx, "band a", plan.band_bytes),
            band_b: buffers::storage(ctx, "band b", plan.band_bytes),
            offsets: buffers::storage(ctx, "window offsets", plan.offsets_bytes),
            results: buffers::storage(ctx, "peak results", plan.results_bytes),
            readback: buffers::readback(ctx, "results read-back", plan.readback_bytes),
        }
    }

    /// Whether these buffers hold every chunk of `plan`.
    pub fn fit(&self, plan: &ChunkPlan) -> bool {
        self.band_a.size() >= plan.band_bytes
            && self.offsets.size() >= plan.offsets_bytes
            && self.results.size() >= plan.results_bytes
            && self.readback.size() >= plan.readback_bytes
    }

    /// Runs every chunk of `plan` for `job`: `record` writes the chunk's parameters (given its
    /// extraction parameters) and records its dispatches; returns the results of the pair. A
    /// frame whose device copy is in `frames` (A, B) has its bands copied from there on the
    /// device instead of uploaded.
    pub fn run(
        &self,
        ctx: &GpuContext,
        plan: &ChunkPlan,
        job: &Job<'_>,
        frames: [Option<&wgpu::Buffer>; 2],
        mut record: impl FnMut(&ExtractParams, &mut wgpu::ComputePass<'_>),
    ) -> Result<Vec<PeakResult>> {
        let Job {
            a,
            b,
            grid,
            settings,
            offsets,
        } = *job;
        let width = grid.image_width;
        let mut previous: Option<wgpu::SubmissionIndex> = None;
        for chunk in &plan.chunks {
            let n = chunk.count;
            let rows = chunk.band_row0 * width..(chunk.band_row0 + chunk.band_rows) * width;
            let mut enc = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("correlate chunk"),
                });
            for ((band, frame), host) in [&self.band_a, &self.band_b]
                .into_iter()
                .zip(frames)
                .zip([a, b])
            {
                match frame {
                    Some(frame) => {
                        let bytes = |i: usize| (i * std::mem::size_of::<f32>()) as u64;
                        enc.copy_buffer_to_buffer(
                            frame,
                            bytes(rows.start),
                            band,
                            0,
                            bytes(rows.len()),
                        );
                    }
                    None => buffers::write(ctx, band, &host.data[rows.clone()]),
                }
            }
            let mut ep = extract_params_for(grid, settings, chunk.first, n, chunk.band_row0);
            if !offsets.is_empty() {
                ep.use_offsets = 1;
                buffers::write(ctx, &self.offsets, &offsets[chunk.first..chunk.first + n]);
            }
            {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("correlate chunk"),
                    timestamp_writes: None,
                });
                record(&ep, &mut pass);
            }
            let size = std::mem::size_of::<PeakResult>() as u64;
            enc.copy_buffer_to_buffer(
                &self.results,
                0,
                &self.readback,
                chunk.first as u64 * size,
                n as u64 * size,
            );
            let index = ctx.queue.submit([enc.finish()]);
            // At most two chunks in flight: the next chunk's uploads are staged while this one
            // runs, without queuing the bands of the whole pair.
            if let Some(prev) = previous.replace(index) {
                ctx.device
                    .poll(wgpu::PollType::Wait {
                        submission_index: Some(prev),
                        timeout: None,
                    })
                    .map_err(|e| Error::Gpu(format!("waiting for {}: {e}", ctx.adapter)))?;
            }
        }
        buffers::read(ctx, &self.readback, grid.len())
    }
}
