//! The GPU backend: WGSL compute kernels (`shaders/`) driven through wgpu.
//!
//! - [`context`]: adapter choice (hardware only, any, or by name; never GL) and a device opened
//!   with the limits the chunk plan needs.
//! - [`kernels`]: the shader registry and its compute pipelines.
//! - [`buffers`]: typed upload, storage and read-back helpers.
//! - [`fft`]: the batched 2-D FFT as a sequence of dispatches.
//! - [`engine`]: [`GpuEngine`], a [`crate::correlate::Engine`] that runs one chain of dispatches
//!   per chunk of windows (`chunks`: the loop over a plan's chunks) and reads back only the
//!   per-window results; [`fused`]: the one-dispatch kernel for windows up to 64 × 64.
//! - [`deform`]: [`GpuDeformer`], frames resampled along a displacement predictor (window
//!   deformation of multi-pass correlation).
//! - [`prefilter`]: [`GpuPrefilter`], the B-spline coefficients those deformations sample.
//! - [`enhance`]: [`GpuEnhancer`], the whole pre-processing chain band by band, equal to
//!   [`crate::enhance::apply`]; `enhance_steps` holds each step's sweeps of kernels.
//! - [`median`]: [`GpuMedianTest`], the iterated normalised median test of a vector field.
//! - `resident`: the pre-processed frames left on the device for their pair's correlation.
//!
//! Every kernel has a Rust twin of the same file stem in [`crate::kernels_cpu`].

pub mod buffers;
mod chunks;
pub mod context;
pub mod deform;
pub mod engine;
pub mod enhance;
mod enhance_steps;
pub mod fft;
pub mod fused;
pub mod kernels;
pub mod median;
pub mod prefilter;
mod resident;

pub use crate::plan::traffic::BoundBuffer;
pub use context::{list_adapters, AdapterRequest, AdapterSummary, GpuContext};
pub use deform::GpuDeformer;
pub use engine::GpuEngine;
pub use enhance::GpuEnhancer;
pub use fused::KernelChoice;
pub use median::GpuMedianTest;
pub use prefilter::GpuPrefilter;
