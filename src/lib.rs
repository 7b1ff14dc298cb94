//! # tecpiv — Particle Image Velocimetry for analogue tectonic experiments
//!
//! tecpiv measures displacement fields between photographs of deforming sand, wax or silicone
//! models by FFT cross-correlation of interrogation windows, on the CPU (rayon + rustfft) or the
//! GPU (WGSL compute shaders through wgpu).
//!
//! ## Data flow of a PIV run
//!
//! 1. [`image_io`] reads both frames into grey [`image::Image`] planes (TIFF, PNG, JPEG, …).
//! 2. [`enhance`] optionally inverts, removes the background and normalises them, on the fly.
//! 3. [`grid`] lays the interrogation windows out; it alone knows positions and counts.
//! 4. A [`correlate::Engine`] correlates every window pair and fits the sub-pixel peak,
//!    returning a [`field::VectorField`] with a [`field::Status`] per vector;
//!    [`correlate::multipass`] refines it with window deformation.
//! 5. [`postprocess`] validates, replaces, smooths and differentiates the field.
//! 6. [`output`] writes the field as CSV or NetCDF (pivpy/xarray layout), atomically.
//!
//! [`pipeline::Pipeline`] runs steps 2–5 for one pair from [`pipeline::PairSettings`].
//!
//! ## Conventions
//!
//! Pixel (row i, column j) has its centre at x = j, y = i; x grows right, y grows down.
//! Displacement (u, v) from frame A to frame B satisfies B(x + d) ≈ A(x), in pixels.
//!
//! ## Example
//!
//! ```
//! use tecpiv::{correlate::{cpu::CpuEngine, CorrelationSettings, Engine}, grid::{Grid, GridSpec}};
//! use tecpiv::synth::{Flow, ParticleSettings, render_pair};
//! let flow = Flow::Uniform { u: 1.3, v: -0.7 };
//! let (a, b) = render_pair(128, 128, &ParticleSettings::default(), &flow, 7);
//! let grid = Grid::new(&GridSpec::square(32, 16), a.width, a.height).unwrap();
//! let field = CpuEngine::new().correlate(&a, &b, &grid, &CorrelationSettings::default()).unwrap();
//! assert!((field.u[5] - 1.3).abs() < 0.1 && (field.v[5] + 0.7).abs() < 0.1);
//! ```

pub mod accuracy;
pub mod advise;
pub mod batch;
pub mod calibration;
pub mod cli;
pub mod correlate;
pub mod cumulative;
pub mod derivatives;
pub mod engine;
pub mod enhance;
pub mod error;
pub mod field;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod grid;
pub mod image;
pub mod image_io;
pub mod kernels_cpu;
pub mod limits;
pub mod output;
pub mod pipeline;
pub mod plan;
pub mod postprocess;
pub mod project;
pub mod render;
pub mod replace;
pub mod report;
pub mod roi;
pub mod smooth;
pub mod stages;
pub mod synth;
pub mod validate;
pub mod view;

pub use error::{Error, Result};

/// Version of this build, written into every output's provenance.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
