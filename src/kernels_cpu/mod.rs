//! Rust twins of the WGSL kernels in `shaders/`: one file per kernel, same file stem, same
//! bindings and output layout, written to be read side by side with the shader.
//!
//! The CPU engine runs these twins directly (with rustfft in place of the FFT kernel), so the
//! CPU path and the reference the GPU is tested against are the same code.

pub mod bspline_prefilter;
pub mod column_spectrum;
pub mod correlate_fused;
pub mod cross_spectrum;
pub mod deform;
pub mod enhance_affine;
pub mod enhance_blur;
pub mod enhance_clahe;
pub mod enhance_histogram;
pub mod enhance_minmax;
pub mod enhance_moments;
pub mod enhance_pointwise;
pub mod enhance_wiener;
pub mod extract_windows;
pub mod fft;
pub mod lane_sums;
pub mod median_test;
pub mod peak_fit;

pub use num_complex::Complex32;
