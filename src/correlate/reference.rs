//! The reference engine: direct spatial correlation (circular, or linear when the settings ask),
//! O(w⁴) per window. Slow by design; it shares no transform code with the FFT engines, so it can
//! check them.

use super::params::{field_from_peaks, peak_params};
use super::{Engine, EngineInfo, Job};
use crate::error::Result;
use crate::field::VectorField;
use crate::image::Image;
use crate::kernels_cpu::extract_windows::WindowStats;
use crate::kernels_cpu::peak_fit;
use crate::kernels_cpu::Complex32;
use rayon::prelude::*;

/// C(s) = Σₓ a(x)·b((x + s) mod w) of the mean-subtracted windows, for every shift s, stored at
/// index s mod w (row-major), in f64.
pub fn direct_correlation(a: &[f32], b: &[f32], nx: usize, ny: usize) -> Vec<f64> {
    let mean = |w: &[f32]| w.iter().map(|&v| v as f64).sum::<f64>() / w.len() as f64;
    let (ma, mb) = (mean(a), mean(b));
    let a: Vec<f64> = a.iter().map(|&v| v as f64 - ma).collect();
    let b: Vec<f64> = b.iter().map(|&v| v as f64 - mb).collect();
    let mut c = vec![0.0; nx * ny];
    for sy in 0..ny {
        for sx in 0..nx {
            let mut sum = 0.0;
            for y in 0..ny {
                let by = (y + sy) % ny;
                for x in 0..nx {
                    sum += a[y * nx + x] * b[by * nx + (x + sx) % nx];
                }
            }
            c[sy * nx + sx] = sum;
        }
    }
    c
}

/// C(s) = Σ a(x)·b(x + s) over the pixels x where both x and x + s lie in the (mean-subtracted)
/// windows, for every shift |s| < n per axis: the linear correlation, with no wrap-around. Stored
/// as the FFT engines hold it, at index s mod 2n of a 2nx × 2ny plane (shift −n is zero).
pub fn direct_linear_correlation(a: &[f32], b: &[f32], nx: usize, ny: usize) -> Vec<f64> {
    let mean = |w: &[f32]| w.iter().map(|&v| v as f64).sum::<f64>() / w.len() as f64;
    let (ma, mb) = (mean(a), mean(b));
    let a: Vec<f64> = a.iter().map(|&v| v as f64 - ma).collect();
    let b: Vec<f64> = b.iter().map(|&v| v as f64 - mb).collect();
    let (px, py) = (2 * nx, 2 * ny);
    let mut c = vec![0.0; px * py];
    let range = |s: i64, n: usize| (0i64.max(-s) as usize)..((n as i64).min(n as i64 - s) as usize);
    for sy in -(ny as i64 - 1)..ny as i64 {
        for sx in -(nx as i64 - 1)..nx as i64 {
            let mut sum = 0.0;
            for y in range(sy, ny) {
                let by = (y as i64 + sy) as usize;
                for x in range(sx, nx) {
                    sum += a[y * nx + x] * b[by * nx + (x as i64 + sx) as usize];
                }
            }
            let (ix, iy) = (sx.rem_euclid(px as i64), sy.rem_euclid(py as i64));
            c[iy as usize * px + ix as usize] = sum;
        }
    }
    c
}

/// Correlates by [`direct_correlation`] (or [`direct_linear_correlation`]) and fits peaks with the shared peak fit.
#[derive(Clone, Debug, Default)]
pub struct ReferenceEngine;

impl Engine for ReferenceEngine {
    fn info(&self) -> EngineInfo {
        EngineInfo {
            engine: "reference".into(),
            adapter: "direct spatial correlation".into(),
        }
    }

    fn correlate_checked(&self, job: &Job<'_>) -> Result<VectorField> {
        let Job {
            a,
            b,
            grid,
            settings,
            offsets,
        } = *job;
        let (nx, ny) = (grid.window_x, grid.window_y);
        let pp = peak_params(grid, settings, 1);
        let peaks: Vec<_> = (0..grid.len())
            .into_par_iter()
            .map(|k| {
                let (c0, r0) = grid.window_origin(k);
                let o = offsets.get(k).copied().unwrap_or([0, 0]);
                let cut = |img: &Image, c0: usize, r0: usize| -> Vec<f32> {
                    (r0..r0 + ny)
                        .flat_map(|r| img.row(r)[c0..c0 + nx].iter().copied())
                        .collect()
                };
                let (cb, rb) = (
                    (c0 as i64 + o[0] as i64) as usize,
                    (r0 as i64 + o[1] as i64) as usize,
                );
                let (wa, wb) = (cut(a, c0, r0), cut(b, cb, rb));
                let direct = if settings.linear {
                    direct_linear_correlation(&wa, &wb, nx, ny)
                } else {
                    direct_correlation(&wa, &wb, nx, ny)
                };
                let plane: Vec<Complex32> = direct
                    .iter()
                    .map(|&v| Complex32::new(v as f32, 0.0))
                    .collect();
                peak_fit::fit_window(&pp, &plane, &window_stats(&wa, &wb), 0)
            })
            .collect();
        Ok(field_from_peaks(grid, &peaks, offsets, &self.info()))
    }
}

fn window_stats(a: &[f32], b: &[f32]) -> WindowStats {
    let moments = |w: &[f32]| {
        let n = w.len() as f64;
        let m = w.iter().map(|&v| v as f64).sum::<f64>() / n;
        let var = w.iter().map(|&v| (v as f64 - m).powi(2)).sum::<f64>() / n;
        (m as f32, var as f32)
    };
    let ((mean_a, var_a), (mean_b, var_b)) = (moments(a), moments(b));
    WindowStats {
        mean_a,
        mean_b,
        var_a,
        var_b,
    }
}
