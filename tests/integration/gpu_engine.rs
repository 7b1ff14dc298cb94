//! The whole GPU engine against the CPU engine on synthetic pairs: the same statuses and
//! displacements within 1e-3 px, for every supported window size, non-square frames and
//! windows, chunked runs and shifted windows. The exact flow checks that both measure it.

use crate::gpu_common;

use std::sync::Arc;
use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::{self, CorrelationSettings, Engine, SubPixel};
use tecpiv::field::{Status, VectorField};
use tecpiv::gpu::{GpuContext, GpuEngine};
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::image::Image;
use tecpiv::synth::{exact_field, render_pair, Flow, ParticleSettings};

fn engine(ctx: &Arc<GpuContext>) -> GpuEngine {
    let e = GpuEngine::from_context(ctx.clone()).unwrap();
    let info = e.info();
    assert_eq!(info.engine, "gpu");
    assert!(info.adapter.contains(&ctx.adapter.name), "{info:?}");
    e
}

fn vortex(w: usize, h: usize, max: f64) -> Flow {
    Flow::rankine(
        (w as f64 * 0.45, h as f64 * 0.55),
        w.min(h) as f64 / 3.0,
        max,
    )
}

/// A pair with a blank (constant) corner, so that some windows have nothing to correlate.
fn pair(w: usize, h: usize, flow: &Flow, blank: usize, seed: u64) -> (Image, Image) {
    let (mut a, mut b) = render_pair(w, h, &ParticleSettings::default(), flow, seed);
    for img in [&mut a, &mut b] {
        for y in 0..blank.min(h) {
            for x in 0..blank.min(w) {
                img.data[y * w + x] = 7.0;
            }
        }
    }
    (a, b)
}

/// Same statuses, and valid displacements within `tol` px.
fn assert_same(gpu: &VectorField, cpu: &VectorField, tol: f32, what: &str) -> f32 {
    assert_eq!(gpu.len(), cpu.len());
    let mut worst = 0.0f32;
    for k in 0..gpu.len() {
        assert_eq!(gpu.status[k], cpu.status[k], "{what}: status of vector {k}");
        if cpu.status[k] == Status::Valid {
            let d = (gpu.u[k] - cpu.u[k]).abs().max((gpu.v[k] - cpu.v[k]).abs());
            worst = worst.max(d);
            assert!(
                d <= tol,
                "{what}: vector {k} gpu ({}, {}) cpu ({}, {})",
                gpu.u[k],
                gpu.v[k],
                cpu.u[k],
                cpu.v[k]
            );
            let s = (gpu.snr[k] - cpu.snr[k]).abs() / cpu.snr[k].abs().max(1e-6);
            assert!(s < 1e-2, "{what}: snr {} vs {}", gpu.snr[k], cpu.snr[k]);
        } else {
            assert!(gpu.u[k].is_nan() && cpu.u[k].is_nan(), "{what}: vector {k}");
        }
    }
    worst
}

/// RMS error of valid vectors against the exact flow, excluding a border of one window.
fn rms_error(field: &VectorField, flow: &Flow) -> f64 {
    let exact = exact_field(flow, &field.grid);
    let g = &field.grid;
    let (mut s, mut n) = (0.0, 0usize);
    for iy in 1..g.ny.saturating_sub(1) {
        for ix in 1..g.nx.saturating_sub(1) {
            let k = iy * g.nx + ix;
            if field.status[k] == Status::Valid {
                s += ((field.u[k] - exact.u[k]) as f64).powi(2)
                    + ((field.v[k] - exact.v[k]) as f64).powi(2);
                n += 1;
            }
        }
    }
    assert!(n > 0);
    (s / n as f64).sqrt()
}

#[test]
fn gpu_equals_cpu_for_every_window_size() {
    let Some(ctx) = gpu_common::context("gpu_equals_cpu_for_every_window_size") else {
        return;
    };
    let gpu = engine(&ctx);
    let cpu = CpuEngine::new();
    // (window, step, width, height): a few hundred windows in all. A solid rotation by
    // 0.3 / w rad about the centre gives every window its own sub-pixel displacement while
    // keeping the change across a window at 0.3 px.
    let cases = [
        (16, 12, 160, 112),
        (32, 16, 208, 144),
        (64, 32, 288, 192),
        (128, 64, 384, 256),
        (256, 64, 512, 384),
    ];
    for (i, &(w, s, width, height)) in cases.iter().enumerate() {
        let flow = Flow::SolidRotation {
            cx: width as f64 / 2.0,
            cy: height as f64 / 2.0,
            angle_rad: 0.3 / w as f64,
        };
        let (a, b) = pair(width, height, &flow, w + s, 11 + i as u64);
        let grid = Grid::new(&GridSpec::square(w, s), width, height).unwrap();
        for subpixel in [SubPixel::Gauss3, SubPixel::Gauss2d, SubPixel::Smooth] {
            let settings = CorrelationSettings {
                subpixel,
                ..CorrelationSettings::default()
            };
            let g = gpu.correlate(&a, &b, &grid, &settings).unwrap();
            let c = cpu.correlate(&a, &b, &grid, &settings).unwrap();
            let what = format!("w={w} {width}×{height} {subpixel:?}");
            let worst = assert_same(&g, &c, 1e-3, &what);
            let blank = g
                .status
                .iter()
                .filter(|s| **s == Status::NoCorrelation)
                .count();
            assert!(
                blank >= 1,
                "{what}: the blank corner gives a no-correlation vector"
            );
            let rms = rms_error(&g, &flow);
            println!(
                "{what}: {} vectors, {blank} blank, max |gpu − cpu| = {worst:.2e} px, rms error vs exact = {rms:.3} px",
                g.len()
            );
            assert!(rms < if w == 16 { 0.3 } else { 0.1 }, "{what}: rms {rms}");
            assert_eq!(g.provenance.engine, "gpu");
        }
    }
}

#[test]
fn gpu_equals_cpu_for_non_square_windows() {
    let Some(ctx) = gpu_common::context("gpu_equals_cpu_for_non_square_windows") else {
        return;
    };
    let flow = Flow::Uniform { u: 2.35, v: -1.2 };
    let (a, b) = pair(230, 150, &flow, 0, 5);
    gpu_equals_cpu_for_windows(&engine(&ctx), (&a, &b), &flow, &[(64, 32), (16, 64)], 0.15);
}

/// GPU = CPU within 1e-3 px at every window size of `windows` (steps of half a window), and
/// both within `rms_bound` of the uniform `flow`.
fn gpu_equals_cpu_for_windows(
    gpu: &GpuEngine,
    (a, b): (&Image, &Image),
    flow: &Flow,
    windows: &[(usize, usize)],
    rms_bound: f64,
) {
    for &(wx, wy) in windows {
        let spec = GridSpec::new((wx, wy), (wx / 2, wy / 2));
        let grid = Grid::new(&spec, a.width, a.height).unwrap();
        let settings = CorrelationSettings::default();
        let g = gpu.correlate(a, b, &grid, &settings).unwrap();
        let c = CpuEngine::new().correlate(a, b, &grid, &settings).unwrap();
        let worst = assert_same(&g, &c, 1e-3, &format!("{wx}×{wy}"));
        let rms = rms_error(&g, flow);
        println!(
            "{wx}×{wy} windows: {} vectors, max |gpu − cpu| = {worst:.2e}, rms {rms:.3} px",
            g.len()
        );
        assert!(rms < rms_bound, "{wx}×{wy}: {rms}");
    }
}

#[test]
fn gpu_equals_cpu_for_large_non_square_windows() {
    let Some(ctx) = gpu_common::context("gpu_equals_cpu_for_large_non_square_windows") else {
        return;
    };
    let flow = Flow::Uniform { u: 3.35, v: -2.2 };
    let (a, b) = pair(520, 520, &flow, 0, 6);
    // Planes beyond the fused kernel: the unfused chain, an odd log2 on one axis.
    let windows = [(128, 64), (64, 256), (256, 128)];
    gpu_equals_cpu_for_windows(&engine(&ctx), (&a, &b), &flow, &windows, 0.1);
}

#[test]
fn chunked_run_equals_unchunked_and_cpu() {
    let Some(ctx) = gpu_common::context("chunked_run_equals_unchunked_and_cpu") else {
        return;
    };
    let flow = vortex(240, 176, 3.0);
    let (a, b) = pair(240, 176, &flow, 40, 21);
    let grid = Grid::new(&GridSpec::square(32, 16), a.width, a.height).unwrap();
    let settings = CorrelationSettings::default();
    let whole = engine(&ctx);
    assert_eq!(whole.plan(&grid).unwrap().chunks.len(), 1);
    let reference = whole.correlate(&a, &b, &grid, &settings).unwrap();
    let cpu = CpuEngine::new()
        .correlate(&a, &b, &grid, &settings)
        .unwrap();
    assert_same(&reference, &cpu, 1e-3, "unchunked vs cpu");
    // 8 KiB per window: 48 KiB holds 6 windows (pieces of a 14-window grid row), 240 KiB
    // two grid rows; odd chunk sizes pair windows differently in the packed planes.
    for limit in [48u64 << 10, 240 << 10] {
        let chunked = engine(&ctx).with_binding_limit(limit);
        let plan = chunked.plan(&grid).unwrap();
        assert!(plan.chunks.len() >= 4, "{} chunks", plan.chunks.len());
        assert!(plan.largest_binding() <= limit);
        let g = chunked.correlate(&a, &b, &grid, &settings).unwrap();
        let worst = assert_same(&g, &reference, 1e-4, "chunked vs unchunked");
        assert_same(&g, &cpu, 1e-3, "chunked vs cpu");
        println!(
            "binding limit {limit} B: {} chunks, max |chunked − unchunked| = {worst:.2e} px",
            plan.chunks.len()
        );
        // The same engine again reuses its buffers and gives the same field.
        let again = chunked.correlate(&a, &b, &grid, &settings).unwrap();
        let bits = |f: &VectorField| {
            f.u.iter()
                .chain(&f.v)
                .map(|x| x.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&again), bits(&g));
    }
}

#[test]
fn window_offset_pass_equals_cpu() {
    let Some(ctx) = gpu_common::context("window_offset_pass_equals_cpu") else {
        return;
    };
    let flow = Flow::Uniform { u: 6.4, v: -3.7 };
    let (a, b) = pair(256, 192, &flow, 0, 8);
    let grid = Grid::new(&GridSpec::square(32, 16), a.width, a.height).unwrap();
    let settings = CorrelationSettings {
        window_offset: true,
        ..CorrelationSettings::default()
    };
    let gpu = engine(&ctx).with_binding_limit(100 << 10);
    let g = correlate::run(&gpu, &a, &b, &grid, &settings).unwrap();
    let c = correlate::run(&CpuEngine::new(), &a, &b, &grid, &settings).unwrap();
    let worst = assert_same(&g, &c, 1e-3, "window offset");
    let rms = rms_error(&g, &flow);
    println!("window offset: max |gpu − cpu| = {worst:.2e} px, rms {rms:.3} px");
    assert!(rms < 0.1, "{rms}");
}

#[test]
fn bad_inputs_are_typed_errors() {
    let Some(ctx) = gpu_common::context("bad_inputs_are_typed_errors") else {
        return;
    };
    let gpu = engine(&ctx);
    let a = Image::zeros(100, 80);
    let grid = Grid::new(&GridSpec::square(24, 12), 100, 80).unwrap();
    let e = gpu
        .correlate(&a, &a, &grid, &CorrelationSettings::default())
        .unwrap_err();
    assert!(
        matches!(e, tecpiv::Error::Settings(_)) && e.to_string().contains("power-of-two"),
        "{e}"
    );
    let grid = Grid::new(&GridSpec::square(16, 16), 100, 80).unwrap();
    let b = Image::zeros(100, 81);
    let e = gpu
        .correlate(&a, &b, &grid, &CorrelationSettings::default())
        .unwrap_err();
    assert!(matches!(e, tecpiv::Error::Mismatch(_)), "{e}");
    // A blank pair: every vector has no correlation, none is invented.
    let f = gpu
        .correlate(&a, &a, &grid, &CorrelationSettings::default())
        .unwrap();
    assert!(f.status.iter().all(|s| *s == Status::NoCorrelation));
}

#[test]
fn linear_correlation_equals_cpu_whole_and_chunked() {
    let Some(ctx) = gpu_common::context("linear_correlation_equals_cpu_whole_and_chunked") else {
        return;
    };
    let cpu = CpuEngine::new();
    for (w, s) in [(32usize, 16usize), (64, 32)] {
        // A uniform shift of 0.3 w in u, beyond the quarter window circular correlation
        // handles in one pass.
        let flow = Flow::Uniform {
            u: 0.3 * w as f64 + 0.57,
            v: -2.61,
        };
        let (a, b) = pair(208, 160, &flow, 40, 13);
        let grid = Grid::new(&GridSpec::square(w, s), a.width, a.height).unwrap();
        for subpixel in [SubPixel::Gauss3, SubPixel::Gauss2d, SubPixel::Smooth] {
            let settings = CorrelationSettings {
                subpixel,
                linear: true,
                ..CorrelationSettings::default()
            };
            let c = cpu.correlate(&a, &b, &grid, &settings).unwrap();
            let what = format!("linear w={w} {subpixel:?}");
            let whole = engine(&ctx);
            let g = whole.correlate(&a, &b, &grid, &settings).unwrap();
            let worst = assert_same(&g, &c, 1e-3, &what);
            // A binding limit of a few windows' planes forces several chunks.
            let limit = 6 * (4 * w * w * 8) as u64;
            let chunked = engine(&ctx).with_binding_limit(limit);
            let plan = chunked.plan_for(&grid, &settings).unwrap();
            assert!(
                plan.chunks.len() >= 4,
                "{what}: {} chunks",
                plan.chunks.len()
            );
            assert!(plan.largest_binding() <= limit, "{what}");
            let gc = chunked.correlate(&a, &b, &grid, &settings).unwrap();
            assert_same(&gc, &c, 1e-3, &format!("{what} chunked"));
            let rms = rms_error(&g, &flow);
            println!(
                "{what}: max |gpu − cpu| = {worst:.2e} px, {} chunks when limited, rms {rms:.3} px",
                plan.chunks.len()
            );
            assert!(rms < 0.1, "{what}: rms {rms}");
        }
    }
    // 256-px windows would need 512-px planes, beyond the GPU FFT: a settings error.
    let grid = Grid::new(&GridSpec::square(256, 128), 512, 512).unwrap();
    let linear = CorrelationSettings {
        linear: true,
        ..CorrelationSettings::default()
    };
    let e = engine(&ctx).plan_for(&grid, &linear).unwrap_err();
    assert!(matches!(e, tecpiv::Error::Settings(_)), "{e}");
    assert!(engine(&ctx).plan(&grid).is_ok());
}
