//! Each correlation kernel against its Rust twin on seeded inputs (lavapipe in CI).

use crate::gpu_common;

use tecpiv::correlate::params::extract_params;
use tecpiv::gpu::buffers;
use tecpiv::gpu::kernels::{Kernel, Pipeline};
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::kernels_cpu::cross_spectrum::{self, SpectrumParams};
use tecpiv::kernels_cpu::extract_windows::{self, WindowStats};
use tecpiv::kernels_cpu::peak_fit::{self, PeakParams, PeakResult};
use tecpiv::kernels_cpu::Complex32;
use tecpiv::kernels_cpu::{column_spectrum, fft};

fn image(len: usize, seed: u64) -> Vec<f32> {
    gpu_common::seeded(len, seed)
        .into_iter()
        .map(|v| ((v + 0.5) * 255.0).floor())
        .collect()
}

fn complex(len: usize, seed: u64, scale: f32) -> Vec<Complex32> {
    let v = gpu_common::seeded(2 * len, seed);
    v.chunks_exact(2)
        .map(|p| Complex32::new(p[0] * scale, p[1] * scale))
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn run_extract(
    ctx: &tecpiv::gpu::GpuContext,
    grid: &Grid,
    first: usize,
    n: usize,
    band_row0: usize,
    band: (&[f32], &[f32]),
    offsets: &[[i32; 2]],
    weight: u32,
) {
    let pipeline = Pipeline::new(ctx, Kernel::ExtractWindows).unwrap();
    let mut p = extract_params(grid, first, n, band_row0);
    p.use_offsets = u32::from(!offsets.is_empty());
    p.weight = weight;
    let size = grid.window_x * grid.window_y;
    let params = buffers::uniform(ctx, "params", &p);
    let a = buffers::storage_init(ctx, "a", band.0);
    let b = buffers::storage_init(ctx, "b", band.1);
    let windows = buffers::storage(ctx, "windows", (n * size * 8) as u64);
    let stats = buffers::storage(ctx, "stats", (n * 16) as u64);
    let offs = if offsets.is_empty() {
        buffers::storage(ctx, "offsets", 8)
    } else {
        buffers::storage_init(ctx, "offsets", offsets)
    };
    pipeline
        .run_once(ctx, &[&params, &a, &b, &windows, &stats, &offs], n)
        .unwrap();
    let gpu_windows: Vec<Complex32> = buffers::download(ctx, &windows, n * size).unwrap();
    let gpu_stats: Vec<WindowStats> = buffers::download(ctx, &stats, n).unwrap();

    let mut twin_windows = vec![Complex32::new(0.0, 0.0); n * size];
    let mut twin_stats = vec![WindowStats::default(); n];
    extract_windows::run(
        &p,
        band.0,
        band.1,
        &mut twin_windows,
        &mut twin_stats,
        offsets,
    );
    for (k, (g, t)) in gpu_stats.iter().zip(&twin_stats).enumerate() {
        for (x, y) in [
            (g.mean_a, t.mean_a),
            (g.mean_b, t.mean_b),
            (g.var_a, t.var_a),
            (g.var_b, t.var_b),
        ] {
            assert!(
                (x - y).abs() <= 1e-4 * y.abs().max(1.0),
                "window {k}: {g:?} vs {t:?}"
            );
        }
    }
    let err = gpu_common::max_diff(&gpu_windows, &twin_windows);
    println!(
        "extract {n} windows of {}×{} (weight {weight}): max |gpu − twin| = {err:.2e}",
        grid.window_x, grid.window_y
    );
    assert!(err < 1e-3, "{err}");
}

#[test]
fn extract_windows_matches_twin_on_a_band() {
    let Some(ctx) = gpu_common::context("extract_windows_matches_twin_on_a_band") else {
        return;
    };
    let (w, h) = (120, 100);
    let spec = GridSpec::new((32, 16), (12, 10));
    let grid = Grid::new(&spec, w, h).unwrap();
    let (a, b) = (image(w * h, 1), image(w * h, 2));
    // Windows 5 .. 5+12 span grid rows 0..2; upload only the rows they cover.
    let (first, n) = (5, 12);
    let (_, r0) = grid.window_origin(first);
    let (_, r1) = grid.window_origin(first + n - 1);
    let rows = r0 * w..(r1 + grid.window_y) * w;
    let band = (&a[rows.clone()], &b[rows]);
    run_extract(
        &ctx,
        &grid,
        first,
        n,
        r0,
        band,
        &[],
        extract_windows::WEIGHT_NONE,
    );
}

#[test]
fn extract_windows_matches_twin_with_offsets() {
    let Some(ctx) = gpu_common::context("extract_windows_matches_twin_with_offsets") else {
        return;
    };
    let (w, h) = (96, 80);
    let grid = Grid::new(&GridSpec::square(16, 16), w, h).unwrap();
    let (a, b) = (image(w * h, 3), image(w * h, 4));
    // Interior windows shifted by up to ±3 px; the whole frame is the band.
    let first = grid.nx + 1;
    let n = 2 * grid.nx - 2;
    let offsets: Vec<[i32; 2]> = (0..n)
        .map(|i| [(i % 7) as i32 - 3, (i % 5) as i32 - 2])
        .collect();
    run_extract(
        &ctx,
        &grid,
        first,
        n,
        0,
        (&a, &b),
        &offsets,
        extract_windows::WEIGHT_NONE,
    );
}

#[test]
fn weighted_extract_windows_matches_twin() {
    let Some(ctx) = gpu_common::context("weighted_extract_windows_matches_twin") else {
        return;
    };
    let (w, h) = (120, 100);
    let grid = Grid::new(&GridSpec::new((32, 16), (12, 10)), w, h).unwrap();
    let (a, b) = (image(w * h, 5), image(w * h, 6));
    let first = grid.nx + 1;
    let n = grid.nx - 2;
    let offsets: Vec<[i32; 2]> = (0..n)
        .map(|i| [(i % 5) as i32 - 2, (i % 3) as i32 - 1])
        .collect();
    for weight in [
        extract_windows::WEIGHT_GAUSS,
        extract_windows::WEIGHT_BLACKMAN,
    ] {
        run_extract(&ctx, &grid, first, n, 0, (&a, &b), &offsets, weight);
    }
}

#[test]
fn cross_spectrum_matches_twin() {
    let Some(ctx) = gpu_common::context("cross_spectrum_matches_twin") else {
        return;
    };
    let pipeline = Pipeline::new(&ctx, Kernel::CrossSpectrum).unwrap();
    for &(nx, ny, n) in &[(32usize, 16usize, 5usize), (16, 16, 4), (64, 128, 1)] {
        let size = nx * ny;
        let spectra = complex(n * size, (nx + ny + n) as u64, 100.0);
        let p = SpectrumParams {
            nx: nx as u32,
            ny: ny as u32,
            n_windows: n as u32,
            _pad: 0,
        };
        let params = buffers::uniform(&ctx, "params", &p);
        let input = buffers::storage_init(&ctx, "spectra", &spectra);
        let planes = n.div_ceil(2);
        let packed = buffers::storage(&ctx, "packed", (planes * size * 8) as u64);
        pipeline
            .run_once(
                &ctx,
                &[&params, &input, &packed],
                (planes * size).div_ceil(256),
            )
            .unwrap();
        let gpu: Vec<Complex32> = buffers::download(&ctx, &packed, planes * size).unwrap();
        let mut twin = vec![Complex32::new(0.0, 0.0); planes * size];
        cross_spectrum::run(&p, &spectra, &mut twin);
        let scale = twin.iter().map(|c| c.norm()).fold(0.0, f32::max);
        let err = gpu_common::max_diff(&gpu, &twin);
        println!("cross spectrum {nx}×{ny}×{n}: max |gpu − twin| = {err:.2e} of {scale:.1}");
        assert!(err <= 1e-6 * scale, "{err} of {scale}");
    }
}

#[test]
fn column_spectrum_matches_twin_and_the_separate_passes() {
    let Some(ctx) = gpu_common::context("column_spectrum_matches_twin_and_the_separate_passes")
    else {
        return;
    };
    let pipeline = Pipeline::new(&ctx, Kernel::ColumnSpectrum).unwrap();
    // Odd and even window counts, every line length, non-square planes, groups of one to
    // sixteen column pairs.
    let cases = [
        (128usize, 128usize, 3usize),
        (256, 256, 2),
        (256, 128, 1),
        (64, 256, 3),
        (128, 16, 4),
        (16, 64, 5),
        (32, 32, 7),
    ];
    for &(nx, ny, n) in &cases {
        let size = nx * ny;
        let rows = complex(n * size, (nx * 3 + ny + n) as u64, 10.0);
        let p = SpectrumParams {
            nx: nx as u32,
            ny: ny as u32,
            n_windows: n as u32,
            _pad: 0,
        };
        let tw = fft::twiddles(ny);
        let params = buffers::uniform(&ctx, "params", &p);
        let input = buffers::storage_init(&ctx, "spectra", &rows);
        let twiddles = buffers::storage_init(&ctx, "twiddles", &tw);
        let planes = n.div_ceil(2);
        let packed = buffers::storage(&ctx, "packed", (planes * size * 8) as u64);
        pipeline
            .run_once(
                &ctx,
                &[&params, &input, &packed, &twiddles],
                column_spectrum::workgroups(&p),
            )
            .unwrap();
        let gpu: Vec<Complex32> = buffers::download(&ctx, &packed, planes * size).unwrap();
        let mut twin = vec![Complex32::new(0.0, 0.0); planes * size];
        column_spectrum::run(&p, &rows, &tw, &mut twin);
        // The three passes it replaces: columns, cross spectrum, inverse columns.
        let mut spectra = rows.clone();
        fft::fft_lines(
            &mut spectra,
            &fft::FftParams::columns(nx, ny, n, false),
            &tw,
        );
        let mut chain = twin.clone();
        cross_spectrum::run(&p, &spectra, &mut chain);
        fft::fft_lines(
            &mut chain,
            &fft::FftParams::columns(nx, ny, planes, true),
            &tw,
        );
        let scale = twin.iter().map(|c| c.norm()).fold(0.0, f32::max);
        let err = gpu_common::max_diff(&gpu, &twin);
        println!("column spectrum {nx}×{ny}×{n}: max |gpu − twin| = {err:.2e} of {scale:.1}");
        assert!(err <= 1e-6 * scale, "{nx}×{ny}×{n}: {err} of {scale}");
        assert_eq!(gpu_common::max_diff(&chain, &twin), 0.0, "{nx}×{ny}×{n}");
    }
}

/// Plane values: a main Gaussian peak at (x0, y0) (circular), a weaker one elsewhere, and noise.
fn correlation_plane(nx: usize, ny: usize, k: usize) -> Vec<f32> {
    let noise = gpu_common::seeded(nx * ny, 100 + k as u64);
    let x0 = (k as f32 * 3.37) % nx as f32 - nx as f32 / 2.0;
    let y0 = (k as f32 * -2.71) % ny as f32 + 1.3;
    let (x1, y1) = (x0 + nx as f32 / 3.0, y0 - ny as f32 / 4.0);
    let mut out = vec![0.0; nx * ny];
    for y in 0..ny {
        for x in 0..nx {
            let wrap = |d: f32, n: usize| {
                let n = n as f32;
                d - n * (d / n).round()
            };
            let g = |cx: f32, cy: f32, s: f32| {
                let (dx, dy) = (wrap(x as f32 - cx, nx), wrap(y as f32 - cy, ny));
                (-(dx * dx + dy * dy) / (2.0 * s * s)).exp()
            };
            out[y * nx + x] =
                1000.0 * g(x0, y0, 1.4) + 400.0 * g(x1, y1, 1.2) + 20.0 * noise[y * nx + x];
        }
    }
    out
}

#[test]
fn peak_fit_matches_twin() {
    let Some(ctx) = gpu_common::context("peak_fit_matches_twin") else {
        return;
    };
    let pipeline = Pipeline::new(&ctx, Kernel::PeakFit).unwrap();
    for &(nx, ny) in &[(32usize, 32usize), (64, 16), (256, 256)] {
        let n: usize = 7;
        let size = nx * ny;
        let mut planes = vec![Complex32::new(0.0, 0.0); n.div_ceil(2) * size];
        for k in 0..n {
            let mut c = correlation_plane(nx, ny, k);
            if k == 4 {
                // Two equal maxima: the first index wins on both sides.
                c.iter_mut().for_each(|v| *v = 0.0);
                c[3 * nx + 5] = 10.0;
                c[7 * nx + 2] = 10.0;
                c[3 * nx + 6] = 5.0;
            }
            if k == 5 {
                c.iter_mut().for_each(|v| *v = -1.0 - v.abs().min(1.0));
            }
            for (i, v) in c.into_iter().enumerate() {
                let p = &mut planes[(k / 2) * size + i];
                if k % 2 == 0 {
                    p.re = v;
                } else {
                    p.im = v;
                }
            }
        }
        let mut stats = vec![
            WindowStats {
                mean_a: 100.0,
                mean_b: 100.0,
                var_a: 50.0,
                var_b: 50.0,
            };
            n
        ];
        stats[2].var_b = 0.0;
        for subpixel in [
            peak_fit::SUBPIXEL_GAUSS3,
            peak_fit::SUBPIXEL_GAUSS2D,
            peak_fit::SUBPIXEL_SMOOTH,
        ] {
            for max_shift in [0u32, 6] {
                let p = PeakParams {
                    nx: nx as u32,
                    ny: ny as u32,
                    n_windows: n as u32,
                    subpixel,
                    exclusion: 2,
                    max_shift,
                    window_x: 0,
                    window_y: 0,
                };
                let params = buffers::uniform(&ctx, "params", &p);
                let pl = buffers::storage_init(&ctx, "planes", &planes);
                let st = buffers::storage_init(&ctx, "stats", &stats);
                let res = buffers::storage(&ctx, "results", (n * 32) as u64);
                pipeline
                    .run_once(&ctx, &[&params, &pl, &st, &res], n)
                    .unwrap();
                let gpu: Vec<PeakResult> = buffers::download(&ctx, &res, n).unwrap();
                let mut twin = vec![PeakResult::default(); n];
                peak_fit::run(&p, &planes, &stats, &mut twin);
                for (k, (g, t)) in gpu.iter().zip(&twin).enumerate() {
                    let what = format!("{nx}×{ny} subpixel={subpixel} max_shift={max_shift} window {k}: {g:?} vs {t:?}");
                    assert_eq!(g.status, t.status, "{what}");
                    if t.status != peak_fit::STATUS_VALID {
                        assert!(g.dx.is_nan() && g.dy.is_nan(), "{what}");
                        continue;
                    }
                    assert!(
                        (g.dx - t.dx).abs() < 1e-4 && (g.dy - t.dy).abs() < 1e-4,
                        "{what}"
                    );
                    assert!((g.snr - t.snr).abs() <= 1e-3 * t.snr.abs(), "{what}");
                    assert!(
                        g.peak_ratio == t.peak_ratio
                            || (g.peak_ratio - t.peak_ratio).abs() <= 1e-4 * t.peak_ratio,
                        "{what}"
                    );
                    assert_eq!(g.peak, t.peak, "{what}");
                }
                assert_eq!(twin[2].status, peak_fit::STATUS_NO_CORRELATION);
                assert_eq!(twin[5].status, peak_fit::STATUS_NO_CORRELATION);
                assert_eq!(twin[4].status, peak_fit::STATUS_VALID);
            }
        }
    }
}
