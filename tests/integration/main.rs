//! The integration tests, one module per part of the engine, linked into a single test binary:
//! each binary links the whole crate with wgpu and naga, and one instead of two dozen keeps the
//! build's disk use and link time small. `cargo test --release <module>::` runs one part.

mod board_area;
mod board_common;
mod fixtures;
#[cfg(feature = "gpu")]
mod gpu_common;
mod texture_common;

mod advise;
mod batch;
mod bin;
mod calibration;
mod cli;
mod correlation;
mod cumulative;
mod cumulative_calibrated;
mod distance_scale;
mod dng_import;
mod engine_conformance;
#[cfg(feature = "gpu")]
mod gpu_chain;
#[cfg(feature = "gpu")]
mod gpu_deform;
#[cfg(feature = "gpu")]
mod gpu_engine;
#[cfg(feature = "gpu")]
mod gpu_enhance;
#[cfg(feature = "gpu")]
mod gpu_fft;
#[cfg(feature = "gpu")]
mod gpu_fused;
#[cfg(feature = "gpu")]
mod gpu_kernels;
#[cfg(feature = "gpu")]
mod gpu_median;
#[cfg(feature = "gpu")]
mod gpu_multipass;
#[cfg(feature = "gpu")]
mod gpu_prefilter;
#[cfg(feature = "gpu")]
mod gpu_preprocess;
#[cfg(feature = "gpu")]
mod gpu_tiles;
mod grey_modes;
mod guard_rails;
mod image_io;
mod multipass;
mod noise;
mod output;
mod plan_cli;
mod postprocess;
mod preprocess;
mod preprocess_texture;
mod preview;
mod project;
mod reader_fuzz;
mod render;
mod render_series;
mod roi;
#[cfg(feature = "gpu")]
mod shaders_validate;
mod sharp;
mod slurm;
mod status_limits;
mod synth;
mod temporal_background;
mod threads;
mod tracked_points;
mod tutorial;
mod validate_report;
mod view;
