//! The normalised median test's kernel against its twin (the CPU validation), and against a
//! naive 3 × 3 normalised median written out here, on fields with planted outliers.

use crate::gpu_common;

use tecpiv::field::{Status, VectorField};
use tecpiv::gpu::GpuMedianTest;
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::kernels_cpu::median_test::{self, MedianParams, REJECTED, STAGE_REJECT, VALID};
use tecpiv::validate::{noise_level, validate, Filter, MedianCombine, ValidationSettings};

/// A smooth field (|u|, |v| ≲ 1 px) of nx × ny vectors with seeded noise of 0.05 px.
fn smooth_field(nx: usize, ny: usize, seed: u64) -> VectorField {
    let grid = Grid::new(&GridSpec::square(16, 8), 8 * nx + 8, 8 * ny + 8).unwrap();
    assert_eq!((grid.nx, grid.ny), (nx, ny));
    let mut f = VectorField::zeros(grid);
    let (nu, nv) = (
        gpu_common::seeded(f.len(), seed),
        gpu_common::seeded(f.len(), seed + 1),
    );
    for k in 0..f.len() {
        let (x, y) = ((k % nx) as f32 / nx as f32, (k / nx) as f32 / ny as f32);
        f.u[k] = 0.8 * (3.0 * x).sin() * y + 0.1 * nu[k];
        f.v[k] = 0.5 * (2.0 * y).cos() - 0.3 * x + 0.1 * nv[k];
    }
    f
}

fn statuses(f: &VectorField) -> Vec<u32> {
    f.status
        .iter()
        .map(|&s| if s == Status::Valid { VALID } else { 0 })
        .collect()
}

fn params(f: &VectorField, radius: u32, combine: u32, epsilon: f32) -> MedianParams {
    MedianParams {
        nx: f.grid.nx as u32,
        ny: f.grid.ny as u32,
        radius,
        combine,
        epsilon,
        threshold: 2.0,
        ..MedianParams::default()
    }
}

/// |a − b| within 1e-6 of the larger of 1 and |b|.
fn close(a: f32, b: f64) -> bool {
    (a as f64 - b).abs() <= 1e-6 * b.abs().max(1.0)
}

#[test]
fn median_kernel_matches_its_twin_and_the_cpu_validation() {
    let Some(ctx) = gpu_common::context("median_kernel_matches_its_twin_and_the_cpu_validation")
    else {
        return;
    };
    let gpu = GpuMedianTest::new(ctx).unwrap();
    // Sizes that leave a partial workgroup; outliers alone, in pairs and in a cluster, and
    // vectors that are not valid (masked, an edge row without correlation).
    let mut base = smooth_field(37, 23, 5);
    let wild = gpu_common::seeded(base.len(), 9);
    for (n, k) in [40, 41, 200, 201, 237, 238, 500, 612, 613, 650, 651, 800]
        .into_iter()
        .enumerate()
    {
        base.u[k] += 3.0 + 4.0 * wild[k] + n as f32 * 0.1;
        base.v[k] -= 2.0 * wild[k + 1];
    }
    for k in [100, 101, 137, 300, 301, 302, 303] {
        base.status[k] = Status::Masked;
        base.u[k] = 50.0;
    }
    for ix in 0..37 {
        base.status[22 * 37 + ix] = Status::NoCorrelation;
    }
    for radius in 1..=3usize {
        for combine in [MedianCombine::Either, MedianCombine::Norm] {
            let mut cpu = base.clone();
            let filter = Filter::NormalisedMedian {
                radius,
                epsilon: 0.1,
                threshold: 2.0,
                iterations: 10,
                combine,
            };
            let report = validate(
                &mut cpu,
                &ValidationSettings {
                    filters: vec![filter],
                },
            )
            .unwrap();
            let outcome = &report.filters[0];
            let epsilon = outcome.epsilon.unwrap();
            assert!((epsilon - 0.1f64.max(noise_level(&base))).abs() < 1e-12);
            let code = match combine {
                MedianCombine::Either => median_test::COMBINE_EITHER,
                MedianCombine::Norm => median_test::COMBINE_NORM,
            };
            let p = params(&base, radius as u32, code, epsilon as f32);
            let status = statuses(&base);
            // First pass: scores of the kernel and the twin's.
            let scores = gpu.scores(p, &base.u, &base.v, &status).unwrap();
            let twin: Vec<f64> = (0..base.len())
                .map(|k| {
                    median_test::score(&p, &base.u, &base.v, &status, k, &mut Default::default())
                })
                .collect();
            let worst = (0..base.len())
                .map(|k| (scores[k] as f64 - twin[k]).abs() / twin[k].abs().max(1.0))
                .fold(0.0, f64::max);
            println!(
                "radius {radius}, {combine:?}: max |gpu − twin| score {worst:.1e} (relative \
                 above 1); CPU rejected {} in {} passes",
                outcome.rejected, outcome.passes
            );
            assert!(worst <= 1e-6, "{worst}");
            // The twin's dispatch of one reject stage on the kernel's own scores.
            let mut one = status.clone();
            let mut one_gpu = status.clone();
            let mut counts = vec![0];
            let reject = MedianParams {
                stage: STAGE_REJECT,
                ..p
            };
            median_test::run(
                &reject,
                &base.u,
                &base.v,
                &mut one,
                &mut scores.clone(),
                &mut counts,
            );
            let first = gpu.passes(p, &base.u, &base.v, &mut one_gpu, 1).unwrap();
            assert_eq!(one_gpu, one);
            assert_eq!(first, counts);
            // Every pass: exactly the CPU validation's statuses and counts.
            let mut all = status.clone();
            let counts = gpu.passes(p, &base.u, &base.v, &mut all, 10).unwrap();
            for (k, (&gpu_status, &cpu_status)) in all.iter().zip(&cpu.status).enumerate() {
                assert_eq!(
                    gpu_status == REJECTED,
                    cpu_status == Status::Median,
                    "vector {k}"
                );
                assert_eq!(
                    gpu_status == VALID,
                    cpu_status == Status::Valid,
                    "vector {k}"
                );
            }
            assert!(outcome.rejected >= 12, "{}", outcome.rejected);
            assert_eq!(counts.iter().sum::<u32>() as usize, outcome.rejected);
            assert_eq!(counts.len(), outcome.passes);
        }
    }
}

/// The 3 × 3 normalised median residual of vector (ix, iy) over its valid neighbours, written
/// out: sort, take the middle, the same for the absolute deviations.
fn naive_3x3(f: &VectorField, ix: usize, iy: usize, epsilon: f64) -> f64 {
    let (nx, ny) = (f.grid.nx as isize, f.grid.ny as isize);
    let median = |mut xs: Vec<f64>| {
        xs.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let n = xs.len();
        if n % 2 == 1 {
            xs[n / 2]
        } else {
            (xs[n / 2 - 1] + xs[n / 2]) / 2.0
        }
    };
    let mut worst: f64 = 0.0;
    for values in [&f.u, &f.v] {
        let mut neighbours = Vec::new();
        for dy in -1..=1isize {
            for dx in -1..=1isize {
                let (jx, jy) = (ix as isize + dx, iy as isize + dy);
                if (dx, dy) != (0, 0) && (0..nx).contains(&jx) && (0..ny).contains(&jy) {
                    neighbours.push(values[(jy * nx + jx) as usize] as f64);
                }
            }
        }
        let m = median(neighbours.clone());
        let spread = median(neighbours.iter().map(|x| (x - m).abs()).collect());
        let x = values[iy * f.grid.nx + ix] as f64;
        worst = worst.max((x - m).abs() / (spread + epsilon));
    }
    worst
}

#[test]
fn median_kernel_rejects_the_planted_outliers_of_a_naive_3x3_test() {
    let Some(ctx) =
        gpu_common::context("median_kernel_rejects_the_planted_outliers_of_a_naive_3x3_test")
    else {
        return;
    };
    let gpu = GpuMedianTest::new(ctx).unwrap();
    let mut f = smooth_field(30, 20, 21);
    let nx = f.grid.nx;
    // Isolated outliers (at least three vectors apart), one at a corner and one on an edge,
    // and an adjacent pair whose smaller one the larger hides in the first pass.
    let isolated = [(0, 0), (5, 5), (12, 3), (29, 10), (20, 15), (8, 19)];
    let pair = [(15, 9), (16, 9)];
    for (n, &(ix, iy)) in isolated.iter().enumerate() {
        f.u[iy * nx + ix] += 2.0 + 0.5 * n as f32;
    }
    f.v[pair[0].1 * nx + pair[0].0] += 4.0;
    f.v[pair[1].1 * nx + pair[1].0] += 2.5;
    let epsilon = 0.1;
    let p = params(&f, 1, median_test::COMBINE_EITHER, epsilon as f32);
    let status = statuses(&f);
    let scores = gpu.scores(p, &f.u, &f.v, &status).unwrap();
    for iy in 0..f.grid.ny {
        for ix in 0..nx {
            let want = naive_3x3(&f, ix, iy, epsilon);
            let got = scores[iy * nx + ix];
            assert!(close(got, want), "({ix}, {iy}): {got} against {want}");
        }
    }
    let mut all = status.clone();
    let counts = gpu.passes(p, &f.u, &f.v, &mut all, 10).unwrap();
    let rejected: Vec<(usize, usize)> = (0..f.len())
        .filter(|&k| all[k] == REJECTED)
        .map(|k| (k % nx, k / nx))
        .collect();
    let mut planted: Vec<(usize, usize)> = isolated.iter().chain(&pair).copied().collect();
    planted.sort_by_key(|&(ix, iy)| (iy, ix));
    assert_eq!(rejected, planted);
    // The isolated ones and the pair's larger first, its smaller next, then nothing.
    assert_eq!(counts, [7, 1, 0]);
}

#[test]
fn median_kernel_refuses_a_radius_its_arrays_cannot_hold() {
    let Some(ctx) = gpu_common::context("median_kernel_refuses_a_radius_its_arrays_cannot_hold")
    else {
        return;
    };
    let gpu = GpuMedianTest::new(ctx).unwrap();
    let f = smooth_field(12, 9, 5);
    let status = statuses(&f);
    for radius in [0, 4] {
        let p = params(&f, radius, median_test::COMBINE_EITHER, 0.1);
        let err = gpu.scores(p, &f.u, &f.v, &status).unwrap_err().to_string();
        assert!(err.contains(&format!("radius {radius}")), "{err}");
    }
}
