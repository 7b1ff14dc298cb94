//! Cost of multi-pass correlation with window deformation against one pass at the final window.
//!
//! `cargo bench --bench multipass`: a Rankine pair (DESIGN §5 at 1024², radius 256 px, 5 px at
//! most), passes 128 → 64 → 32 at 50 % overlap with the defaults (coarse predictors: 128, 64
//! and a first 32 without overlap; frame B deformed, cubic B-spline; the last pass repeated
//! while it changes the field by 0.025 px or more, twice at most), and the same with every
//! pass at 50 % overlap (as windef), with symmetric deformation and with the noise methods
//! forced on (`--noise-gate 0`: their cost where a field is noisy), against a single pass at
//! w = 32 on the same grid, all on the CPU engine in the same run, alternately. Prints the
//! median time of each, their ratio, the passes run, and the RMS error against the exact
//! vortex.

use std::time::Instant;
use tecpiv::accuracy::{compare, one_window_border};
use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::multipass::{self, MultipassSettings};
use tecpiv::correlate::{CorrelationSettings, Engine};
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::synth::{exact_field, render_pair, Flow, ParticleSettings};

fn median_seconds(repeats: usize, mut f: impl FnMut()) -> f64 {
    f(); // warm-up: FFT plans, thread pool, caches
    let mut t: Vec<f64> = (0..repeats)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

/// Median times of `f` and `g`, run alternately.
fn interleaved_medians(repeats: usize, mut f: impl FnMut(), mut g: impl FnMut()) -> (f64, f64) {
    f();
    g();
    let (mut tf, mut tg) = (Vec::new(), Vec::new());
    for _ in 0..repeats {
        let start = Instant::now();
        f();
        tf.push(start.elapsed().as_secs_f64());
        let start = Instant::now();
        g();
        tg.push(start.elapsed().as_secs_f64());
    }
    tf.sort_by(f64::total_cmp);
    tg.sort_by(f64::total_cmp);
    (tf[repeats / 2], tg[repeats / 2])
}

fn main() {
    let size = 1024;
    let flow = Flow::rankine(
        (size as f64 / 2.0, size as f64 / 2.0),
        size as f64 / 4.0,
        5.0,
    );
    let (a, b) = render_pair(size, size, &ParticleSettings::default(), &flow, 1);
    let engine = CpuEngine::new();
    let corr = CorrelationSettings::default();
    let grid = Grid::new(&GridSpec::square(32, 16), size, size).unwrap();
    let settings =
        MultipassSettings::from_windows(&[128, 64, 32], 50.0, multipass::Predictors::Coarse)
            .unwrap();
    let repeats = 11;
    let single = engine.correlate(&a, &b, &grid, &corr).unwrap();
    let exact = exact_field(&flow, &grid);
    let border = one_window_border(&single);
    println!(
        "Rankine {size}², CPU engine on {} threads, median of {repeats}",
        rayon::current_num_threads()
    );
    let mut single_s = 0.0;
    let variants = [
        ("defaults", settings.clone()),
        (
            "--predictors overlapped",
            MultipassSettings::from_windows(
                &[128, 64, 32],
                50.0,
                multipass::Predictors::Overlapped,
            )
            .unwrap(),
        ),
        (
            "--deform symmetric",
            MultipassSettings {
                deformation: multipass::Deformation::Symmetric,
                ..settings.clone()
            },
        ),
        // The clean vortex stays below the noise gate; without it the correlation-based
        // correction and the predictor denoising run as they do on decorrelating texture.
        (
            "deformation predictor on a 4-px grid",
            MultipassSettings {
                deform_predictor_step: 4,
                ..settings.clone()
            },
        ),
        (
            "--window-weight gauss",
            MultipassSettings {
                window_weight: tecpiv::correlate::WindowWeight::Gauss,
                ..settings.clone()
            },
        ),
        (
            "--interp bspline5",
            MultipassSettings {
                interpolation: multipass::Interpolation::Bspline5,
                ..settings.clone()
            },
        ),
        (
            "--noise-gate 0",
            MultipassSettings {
                noise_gate: 0.0,
                ..settings.clone()
            },
        ),
    ];
    for (i, (name, s)) in variants.iter().enumerate() {
        // Interleaved, so that both medians see the same load from other processes.
        let (one, multi_s) = interleaved_medians(
            repeats,
            || {
                engine.correlate(&a, &b, &grid, &corr).unwrap();
            },
            || {
                multipass::run(&engine, &a, &b, s, &corr).unwrap();
            },
        );
        let (multi, reports) = multipass::run(&engine, &a, &b, s, &corr).unwrap();
        assert_eq!(multi.grid, grid);
        if i == 0 {
            single_s = one;
            let e1 = compare(&single, &exact, border);
            println!(
                "  single pass w=32 s=16: {one:.4} s, {} vectors, RMS {:.4} px",
                grid.len(),
                e1.rms
            );
        }
        let em = compare(&multi, &exact, border);
        let passes: Vec<String> = reports
            .iter()
            .map(|r| format!("{}/{}", r.window.0, r.step.0))
            .collect();
        println!(
            "  multi-pass, {name} ({}): {multi_s:.4} s, RMS {:.4} px, {:.2}× the single pass \
             ({one:.4} s beside it)",
            passes.join(" → "),
            em.rms,
            multi_s / one
        );
    }
    breakdown(&engine, &a, &b, &settings, &corr, single_s, repeats);
}

/// Time of each ingredient of the multi-pass run, in units of the single pass.
fn breakdown(
    engine: &CpuEngine,
    a: &tecpiv::image::Image,
    b: &tecpiv::image::Image,
    settings: &MultipassSettings,
    corr: &CorrelationSettings,
    single_s: f64,
    repeats: usize,
) {
    use tecpiv::kernels_cpu::deform;
    let (w, h) = (a.width, a.height);
    println!("  ingredients (× single pass):");
    for p in &settings.passes {
        let g = Grid::new(&GridSpec::square(p.window.0, p.step.0), w, h).unwrap();
        let t = median_seconds(repeats, || {
            engine.correlate(a, b, &g, corr).unwrap();
        });
        println!(
            "    correlation w={} s={} ({} windows): {:.2}",
            p.window.0,
            p.step.0,
            g.len(),
            t / single_s
        );
    }
    let t = median_seconds(repeats, || {
        deform::bspline_coefficients(&a.data, w, h);
    });
    println!(
        "    B-spline prefilter of one frame: {:.2} ({:.1} ms)",
        t / single_s,
        t * 1e3
    );
    let coarse = Grid::new(&GridSpec::square(64, 32), w, h).unwrap();
    let field = engine.correlate(a, b, &coarse, corr).unwrap();
    let p = multipass::deform_params(&field, w, h, 0.5, multipass::Interpolation::Bspline);
    let mut out = vec![0.0; w * h];
    let t = median_seconds(repeats, || {
        deform::run(&p, &a.data, &field.u, &field.v, &mut out);
    });
    println!(
        "    B-spline deformation of one frame: {:.2} ({:.1} ms)",
        t / single_s,
        t * 1e3
    );
    let c5 = deform::bspline5_coefficients(&a.data, w, h);
    let p5 = multipass::deform_params(&field, w, h, 0.5, multipass::Interpolation::Bspline5);
    let t = median_seconds(repeats, || {
        deform::run(&p5, &c5, &field.u, &field.v, &mut out);
    });
    println!(
        "    quintic B-spline deformation of one frame (--interp bspline5): {:.2} ({:.1} ms)",
        t / single_s,
        t * 1e3
    );
    // The same pixels in the shader's per-pixel order, for the gain of the row-wise dispatch.
    use rayon::prelude::*;
    let t = median_seconds(repeats, || {
        out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            for (x, o) in row.iter_mut().enumerate() {
                *o = deform::deform_pixel(&p, &a.data, &field.u, &field.v, x, y);
            }
        });
    });
    println!("    (per-pixel kernel order: {:.2})", t / single_s);
}
