//! One conformance harness for every correlation engine: the CPU engine, the naive reference,
//! the GPU engine and the GPU engine forced into many chunks all answer the same questions
//! against truths they did not produce (uniform synthetic shifts, blank windows, the grid's own
//! layout) and reject the same bad inputs.

#[cfg(feature = "gpu")]
use crate::gpu_common;

use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::reference::ReferenceEngine;
use tecpiv::correlate::{CorrelationSettings, Engine};
use tecpiv::field::{Status, VectorField};
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::image::Image;
use tecpiv::synth::{render_pair, Flow, ParticleSettings};

const U: f64 = 1.37;
const V: f64 = -0.62;

fn uniform_pair(w: usize, h: usize, u: f64, v: f64, seed: u64) -> (Image, Image) {
    render_pair(
        w,
        h,
        &ParticleSettings::default(),
        &Flow::Uniform { u, v },
        seed,
    )
}

fn spec(wx: usize, wy: usize, sx: usize, sy: usize) -> GridSpec {
    GridSpec::new((wx, wy), (sx, sy))
}

/// Valid vectors within `tol` px of (u, v); returns how many were valid.
fn assert_uniform(f: &VectorField, u: f64, v: f64, tol: f64, what: &str) -> usize {
    let mut valid = 0;
    for k in 0..f.len() {
        if f.status[k] != Status::Valid {
            continue;
        }
        valid += 1;
        let (du, dv) = (f.u[k] as f64 - u, f.v[k] as f64 - v);
        assert!(
            du.abs() <= tol && dv.abs() <= tol,
            "{what}: vector {k} ({}, {}) against ({u}, {v})",
            f.u[k],
            f.v[k]
        );
    }
    valid
}

/// Every question the harness asks of an engine; `name` says which engine in failures.
fn check_engine(engine: &dyn Engine, name: &str) {
    let settings = CorrelationSettings::default();
    println!("{name}: {:?}", engine.info());

    // Square windows; the field has the grid's shape and positions.
    let (a, b) = uniform_pair(160, 128, U, V, 3);
    let grid = Grid::new(&GridSpec::square(32, 16), a.width, a.height).unwrap();
    let f = engine.correlate(&a, &b, &grid, &settings).unwrap();
    assert_eq!(
        (f.grid.nx, f.grid.ny),
        (grid.nx, grid.ny),
        "{name}: field shape"
    );
    assert_eq!(f.len(), grid.len(), "{name}: field length");
    let valid = assert_uniform(&f, U, V, 0.1, &format!("{name} square"));
    assert!(
        valid * 10 >= f.len() * 9,
        "{name}: {valid} of {} valid",
        f.len()
    );

    // Non-square windows and steps, and an odd number of windows (windows travel in pairs
    // through the packed planes, so the last one has no partner).
    let grid = Grid::new(&spec(64, 32, 32, 24), 192, 136).unwrap();
    let (a, b) = uniform_pair(192, 136, U, V, 5);
    assert_eq!(
        grid.len() % 2,
        1,
        "odd window count wanted, got {}",
        grid.len()
    );
    let f = engine.correlate(&a, &b, &grid, &settings).unwrap();
    assert_eq!(f.len(), grid.len());
    let valid = assert_uniform(&f, U, V, 0.1, &format!("{name} non-square, odd"));
    assert!(
        valid * 10 >= f.len() * 8,
        "{name}: {valid} of {} valid",
        f.len()
    );

    // Shifted windows of B: the offset is added back, so the result is the same shift.
    let (a, b) = uniform_pair(160, 128, 4.3, -3.6, 7);
    let grid = Grid::new(&GridSpec::square(32, 16), a.width, a.height).unwrap();
    let mut offsets = vec![[4, -4]; grid.len()];
    for (k, o) in offsets.iter_mut().enumerate() {
        let (x0, y0) = grid.window_origin(k);
        if x0 + 32 + 4 > a.width || y0 < 4 {
            *o = [0, 0];
        }
    }
    let f = engine
        .correlate_shifted(&a, &b, &grid, &settings, &offsets)
        .unwrap();
    let valid = assert_uniform(&f, 4.3, -3.6, 0.12, &format!("{name} shifted"));
    assert!(
        valid * 10 >= f.len() * 8,
        "{name}: {valid} of {} valid",
        f.len()
    );

    // Linear (zero-padded) correlation measures the same shift.
    let linear = CorrelationSettings {
        linear: true,
        ..settings
    };
    let (a, b) = uniform_pair(192, 160, U, V, 9);
    let grid = Grid::new(&GridSpec::square(64, 32), a.width, a.height).unwrap();
    let f = engine.correlate(&a, &b, &grid, &linear).unwrap();
    let valid = assert_uniform(&f, U, V, 0.1, &format!("{name} linear"));
    assert!(
        valid * 10 >= f.len() * 8,
        "{name}: {valid} of {} valid",
        f.len()
    );

    // Blank windows have nothing to correlate and are never valid.
    let (mut a, mut b) = uniform_pair(128, 96, U, V, 11);
    for img in [&mut a, &mut b] {
        for y in 0..48 {
            for x in 0..48 {
                img.data[y * 128 + x] = 9.0;
            }
        }
    }
    let grid = Grid::new(&GridSpec::square(32, 16), 128, 96).unwrap();
    let f = engine.correlate(&a, &b, &grid, &settings).unwrap();
    let mut blank = 0;
    for k in 0..grid.len() {
        let (x0, y0) = grid.window_origin(k);
        if x0 + 32 <= 48 && y0 + 32 <= 48 {
            blank += 1;
            assert_eq!(
                f.status[k],
                Status::NoCorrelation,
                "{name}: blank window {k}"
            );
        }
    }
    assert!(blank >= 1, "the test must contain a blank window");

    // Bad inputs: frames of different sizes, a grid of another frame, offsets of the wrong
    // count, an offset that leaves the frame.
    let (a, _) = uniform_pair(128, 96, U, V, 13);
    let (other, _) = uniform_pair(96, 96, U, V, 13);
    let grid = Grid::new(&GridSpec::square(32, 16), 128, 96).unwrap();
    assert!(
        engine.correlate(&a, &other, &grid, &settings).is_err(),
        "{name}: sizes"
    );
    let small_grid = Grid::new(&GridSpec::square(32, 16), 96, 96).unwrap();
    assert!(
        engine.correlate(&a, &a, &small_grid, &settings).is_err(),
        "{name}: grid"
    );
    assert!(
        engine
            .correlate_shifted(&a, &a, &grid, &settings, &[[1, 1]])
            .is_err(),
        "{name}: offset count"
    );
    let far = vec![[1000, 0]; grid.len()];
    assert!(
        engine
            .correlate_shifted(&a, &a, &grid, &settings, &far)
            .is_err(),
        "{name}: offset outside the frame"
    );

    // A large pair, then a small one: the small result must not depend on what ran before
    // (stale buffers or plans reused at the wrong size).
    let (big_a, big_b) = uniform_pair(320, 256, -2.2, 1.9, 17);
    let big_grid = Grid::new(&GridSpec::square(32, 16), 320, 256).unwrap();
    engine
        .correlate(&big_a, &big_b, &big_grid, &settings)
        .unwrap();
    let (a, b) = uniform_pair(96, 80, U, V, 19);
    let grid = Grid::new(&GridSpec::square(32, 16), 96, 80).unwrap();
    let after = engine.correlate(&a, &b, &grid, &settings).unwrap();
    let fresh = CpuEngine::with_threads(1)
        .correlate(&a, &b, &grid, &settings)
        .unwrap();
    assert_eq!(
        after.status, fresh.status,
        "{name}: statuses after a large pair"
    );
    for k in 0..grid.len() {
        if fresh.status[k] == Status::Valid {
            assert!(
                (after.u[k] - fresh.u[k]).abs() < 1e-3 && (after.v[k] - fresh.v[k]).abs() < 1e-3,
                "{name}: vector {k} after a large pair ({}, {}) against ({}, {})",
                after.u[k],
                after.v[k],
                fresh.u[k],
                fresh.v[k]
            );
        }
    }
}

#[test]
fn cpu_engine_conforms() {
    check_engine(&CpuEngine::new(), "cpu");
    check_engine(&CpuEngine::with_threads(1), "cpu, one thread");
}

#[test]
fn reference_engine_conforms() {
    check_engine(&ReferenceEngine, "reference");
}

#[cfg(feature = "gpu")]
#[test]
fn gpu_engine_conforms_whole_and_chunked() {
    let Some(ctx) = gpu_common::context("gpu_engine_conforms_whole_and_chunked") else {
        return;
    };
    let engine = tecpiv::gpu::GpuEngine::from_context(ctx.clone()).unwrap();
    check_engine(&engine, "gpu");
    // 20 windows of 32² (8 KiB each) per binding, 5 when linear: every pair runs in chunks.
    let chunked = tecpiv::gpu::GpuEngine::from_context(ctx)
        .unwrap()
        .with_binding_limit(160 << 10);
    let grid = Grid::new(&GridSpec::square(32, 16), 160, 128).unwrap();
    assert!(chunked.plan(&grid).unwrap().chunks.len() >= 4);
    check_engine(&chunked, "gpu, chunked");
}
