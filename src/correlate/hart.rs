//! Correlation-based correction (Hart 2000): the correlation plane of each window multiplied
//! element by element with the planes of its overlapping neighbours before the peak is sought.
//! A noise peak of one window — a pair of grains that moved on their own — is seldom repeated
//! in its neighbours' planes and is suppressed; the displacement peak that all of them share
//! survives. On a deformed pass every window's plane holds the residual to its own predictor,
//! so the neighbours' peaks coincide even where the flow varies: the product averages
//! residual noise, not displacements, and a steady gradient is not smoothed.
//!
//! The planes are normalised by their own maximum, their negative values clipped to zero, and
//! combined as a geometric mean (the m-th root of the product of m planes): the Gaussian
//! sub-pixel fit reads logarithms, so the root leaves the fit unchanged and keeps the plane's
//! SNR and peak ratio on the scale of a single plane. Windows a caller excludes (the vectors at
//! jumps of the predictor, where the residual changes across the window) keep their own plane
//! and lend it to no neighbour.
//!
//! The planes come from the CPU engine's code path ([`super::cpu`]) for every engine: the
//! correction needs each window's whole plane, which the GPU engine keeps on the device, so a
//! GPU run computes this pass on the CPU, with the same result as a CPU run.

use super::cpu::window_planes;
use super::params::{field_from_peaks, peak_params, plane_size};
use super::{EngineInfo, Job};
use crate::field::VectorField;
use crate::kernels_cpu::peak_fit::{self, PeakResult};
use crate::kernels_cpu::Complex32;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Which neighbours' planes multiply a window's plane.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HartCorrection {
    /// Each window's own plane.
    Off,
    /// The four neighbours sharing an edge of the grid (left, right, up, down).
    Cross,
    /// The eight neighbours of the 3 × 3 block of the grid.
    Square,
    /// The 24 neighbours of the 5 × 5 block of the grid (the default): the best measured
    /// under grain-scale decorrelation (docs/noise.md), gated by the field's noise
    /// ([`super::multipass::MultipassSettings::noise_gate`]).
    #[default]
    Wide,
}

impl HartCorrection {
    /// Grid offsets of the neighbours, the window itself first.
    fn neighbours(self) -> Vec<(i64, i64)> {
        let (reach, diagonals) = match self {
            HartCorrection::Off => (0, false),
            HartCorrection::Cross => (1, false),
            HartCorrection::Square => (1, true),
            HartCorrection::Wide => (2, true),
        };
        let mut out = vec![(0, 0)];
        for dy in -reach..=reach {
            for dx in -reach..=reach {
                if (dx, dy) != (0, 0) && (diagonals || dx == 0 || dy == 0) {
                    out.push((dx, dy));
                }
            }
        }
        out
    }
}

/// The field of `job` with each window's plane combined with its neighbours' (`excluded`:
/// empty, or one flag per window). `info` names the engine in the field's provenance.
pub fn correlate(
    job: &Job<'_>,
    correction: HartCorrection,
    excluded: &[bool],
    info: &EngineInfo,
) -> VectorField {
    let grid = job.grid;
    let mut planes = window_planes(job);
    let (px, py) = plane_size(grid, job.settings);
    let pp = peak_params(grid, job.settings, grid.len());
    let scale: Vec<f32> = planes
        .par_iter()
        .map(|(p, stats)| {
            let max = p.iter().copied().fold(0.0f32, f32::max);
            if stats.is_blank() || max <= 0.0 {
                0.0
            } else {
                1.0 / max
            }
        })
        .collect();
    let neighbours = correction.neighbours();
    let usable = |k: usize| scale[k] > 0.0 && !excluded.get(k).copied().unwrap_or(false);
    let members_of = |k: usize| -> Vec<usize> {
        if !usable(k) {
            return vec![k];
        }
        let (ix, iy) = ((k % grid.nx) as i64, (k / grid.nx) as i64);
        neighbours
            .iter()
            .map(|&(dx, dy)| (ix + dx, iy + dy))
            .filter(|&(x, y)| (0..grid.nx as i64).contains(&x) && (0..grid.ny as i64).contains(&y))
            .map(|(x, y)| y as usize * grid.nx + x as usize)
            .filter(|&j| usable(j))
            .collect()
    };
    // The planes that enter products (a usable window's with a usable neighbour: the
    // neighbours are symmetric, so it is not alone either) normalised and clipped once, in
    // place, instead of once per window they lend to.
    planes
        .par_iter_mut()
        .enumerate()
        .filter(|(j, _)| members_of(*j).len() > 1)
        .for_each(|(j, (plane, _))| {
            let s = scale[j];
            for v in plane.iter_mut() {
                *v = (*v * s).max(0.0);
            }
        });
    let peaks: Vec<PeakResult> = (0..grid.len())
        .into_par_iter()
        .with_min_len(8)
        .map_init(
            || {
                (
                    vec![Complex32::new(0.0, 0.0); px * py],
                    vec![0.0f32; px * py],
                )
            },
            |(combined, product), k| {
                let members = members_of(k);
                if members.len() == 1 {
                    // A window alone keeps its plane exactly as the engine fits it.
                    for (c, &v) in combined.iter_mut().zip(&planes[k].0) {
                        *c = Complex32::new(v, 0.0);
                    }
                } else {
                    // Plane by plane, so that the products vectorise; the root only where
                    // no member's plane was clipped to zero.
                    product.fill(1.0);
                    for &j in &members {
                        for (p, &v) in product.iter_mut().zip(&planes[j].0) {
                            *p *= v;
                        }
                    }
                    super::root::roots_into(product, members.len(), combined);
                }
                peak_fit::fit_window(&pp, combined, &planes[k].1, 0)
            },
        )
        .collect();
    field_from_peaks(grid, &peaks, job.offsets, info)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::correlate::cpu::CpuEngine;
    use crate::correlate::{CorrelationSettings, Engine};
    use crate::grid::{Grid, GridSpec};
    use crate::synth::{render_pair, Flow, ParticleSettings};

    #[test]
    fn off_and_lone_windows_reproduce_the_engine_exactly() {
        let flow = Flow::Uniform { u: 1.3, v: -0.6 };
        let (a, b) = render_pair(96, 80, &ParticleSettings::default(), &flow, 3);
        let grid = Grid::new(&GridSpec::square(16, 8), a.width, a.height).unwrap();
        let settings = CorrelationSettings::default();
        let engine = CpuEngine::new();
        let plain = engine.correlate(&a, &b, &grid, &settings).unwrap();
        let job = Job {
            a: &a,
            b: &b,
            grid: &grid,
            settings: &settings,
            offsets: &[],
        };
        let off = correlate(&job, HartCorrection::Off, &[], &engine.info());
        assert_eq!(off.u, plain.u);
        assert_eq!(off.v, plain.v);
        let all = vec![true; grid.len()];
        let excluded = correlate(&job, HartCorrection::Cross, &all, &engine.info());
        assert_eq!(excluded.u, plain.u);
        let cross = correlate(&job, HartCorrection::Cross, &[], &engine.info());
        let err = |f: &VectorField| {
            (0..f.len())
                .map(|k| ((f.u[k] - 1.3).powi(2) + (f.v[k] + 0.6).powi(2)) as f64)
                .sum::<f64>()
                .sqrt()
        };
        assert!(
            err(&cross) <= err(&plain),
            "{} > {}",
            err(&cross),
            err(&plain)
        );
    }
}
