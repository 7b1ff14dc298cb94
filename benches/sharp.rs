//! Sharp features: how each way of conditioning the multi-pass predictor renders a fault, narrow
//! shear zones and a Rankine vortex's radius (docs/sharp-features.md).
//!
//! `cargo bench --bench sharp` (`TECPIV_SHARP_SIZE=512` for a smaller image; OpenPIV windef
//! on the same frames: `benches/windef_fault.py`). A fault with a
//! 3-px step (vertical trace at x = size/2 + 0.3) correlated with passes 64 → 32 → 32 at 75 %
//! overlap (final window 32, step 8): the along-strike mean profile's overshoot on either side
//! and its 10–90 % rise; the same variants on the DESIGN §5 Rankine vortex (radius a quarter of
//! the image, 5 px), passes 128 → 64 → 32 at 50 %: RMS error and the worst ring (32 px wide)
//! speed error; the time of each against a single pass at the fault's final grid. Then the
//! peak strain of shear zones 8…256 px wide for the old and the new defaults.

use std::time::Instant;
use tecpiv::accuracy::{
    column_profile, compare, one_window_border, ring_speed_errors, step_response,
};
use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::multipass::{self, MultipassSettings, Predictors};
use tecpiv::correlate::predictor::PredictorInterpolation;
use tecpiv::correlate::{CorrelationSettings, Engine};
use tecpiv::field::VectorField;
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::synth::{exact_field, render_pair, Axis, Flow, ParticleSettings};
use tecpiv::validate::ValidationSettings;

const JUMP: f64 = 3.0;

fn settings(
    windows: &[usize],
    overlap: f64,
    lowpass: f64,
    interp: PredictorInterpolation,
) -> MultipassSettings {
    MultipassSettings {
        predictor_lowpass: lowpass,
        predictor_interpolation: interp,
        ..MultipassSettings::from_windows(windows, overlap, Predictors::Coarse).unwrap()
    }
}

fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let start = Instant::now();
    let out = f();
    (out, start.elapsed().as_secs_f64())
}

fn main() {
    let size: usize = std::env::var("TECPIV_SHARP_SIZE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1024);
    let engine = CpuEngine::new();
    let corr = CorrelationSettings::default();
    let centre = size as f64 / 2.0 + 0.3;
    let fault = Flow::Fault {
        cx: centre,
        cy: size as f64 / 2.0,
        angle_rad: 0.0,
        width: 0.0,
        slip_left: 0.0,
        slip_right: JUMP,
    };
    let (fa, fb) = render_pair(size, size, &ParticleSettings::default(), &fault, 1);
    let vortex = Flow::rankine(
        (size as f64 / 2.0, size as f64 / 2.0),
        size as f64 / 4.0,
        5.0,
    );
    let (ra, rb) = render_pair(size, size, &ParticleSettings::default(), &vortex, 1);
    println!(
        "{size}², CPU engine on {} threads; fault step {JUMP} px at x = {centre}",
        rayon::current_num_threads()
    );

    let fine = Grid::new(&GridSpec::square(32, 8), size, size).unwrap();
    let (single, single_s) = timed(|| engine.correlate(&fa, &fb, &fine, &corr).unwrap());
    let offset = CorrelationSettings {
        window_offset: true,
        ..corr
    };
    let shifted = tecpiv::correlate::run(&engine, &fa, &fb, &fine, &offset).unwrap();
    for (name, f) in [
        ("single pass w=32 s=8", &single),
        ("single pass + window offset", &shifted),
    ] {
        let r = step_response(&column_profile(f, one_window_border(f)), 0.0, JUMP, centre);
        println!("  {name}: {r}");
    }
    println!("  (single pass: {single_s:.3} s)");

    use PredictorInterpolation::{Cubic, Limited};
    let no_validation = ValidationSettings { filters: vec![] };
    // (name, low-pass σ / w, interpolation onto finer grids, predictor validated, jump threshold)
    let mut variants: Vec<(String, f64, PredictorInterpolation, bool, f64)> = vec![
        (
            "previous default (cubic, no low-pass)".into(),
            0.0,
            Cubic,
            true,
            0.0,
        ),
        ("limited interpolation".into(), 0.0, Limited, true, 0.0),
        (
            "cubic, no predictor validation".into(),
            0.0,
            Cubic,
            false,
            0.0,
        ),
        ("cubic, low-pass σ = 0.1 w".into(), 0.1, Cubic, true, 0.0),
        ("cubic, low-pass σ = 0.25 w".into(), 0.25, Cubic, true, 0.0),
        (
            "limited, low-pass σ = 0.25 w".into(),
            0.25,
            Limited,
            true,
            0.0,
        ),
    ];
    for jt in [0.1, 0.15, 0.2, 0.3] {
        variants.push((
            format!("jumps > {jt} px re-measured (limited at jumps)"),
            0.0,
            Cubic,
            true,
            jt,
        ));
        variants.push((
            format!("limited everywhere, jumps > {jt} px re-measured"),
            0.0,
            Limited,
            true,
            jt,
        ));
    }
    variants.push((
        "cubic, σ = 0.25 w, jumps > 0.2 px".into(),
        0.25,
        Cubic,
        true,
        0.2,
    ));
    println!("| variant | overshoot below | overshoot above | 10–90 % rise (px) | fault time / single pass | Rankine RMS (px) | worst ring speed error |");
    println!("|---|---|---|---|---|---|---|");
    for (name, lp, interp, validate, jt) in &variants {
        let mut s = settings(&[64, 32, 32], 75.0, *lp, *interp);
        let mut v = settings(&[128, 64, 32], 50.0, *lp, *interp);
        s.jump_threshold = *jt;
        v.jump_threshold = *jt;
        if !validate {
            s.predictor_validation = no_validation.clone();
            v.predictor_validation = no_validation.clone();
        }
        let ((field, _), t) = timed(|| multipass::run(&engine, &fa, &fb, &s, &corr).unwrap());
        let r = step_response(
            &column_profile(&field, one_window_border(&field)),
            0.0,
            JUMP,
            centre,
        );
        let (vf, _) = multipass::run(&engine, &ra, &rb, &v, &corr).unwrap();
        let (rms, ring) = vortex_errors(&vf, &vortex, size);
        println!(
            "| {name} | {:.2} % | {:.2} % | {:.1} | {:.2}× | {rms:.4} | {:+.2} % |",
            100.0 * r.overshoot_low,
            100.0 * r.overshoot_high,
            r.rise_10_90,
            t / single_s,
            100.0 * ring
        );
    }

    println!("peak engineering shear strain of shear zones (along-strike mean of dv/dx, central differences), 64 → 32 → 32 at 75 %:");
    println!("| zone width (px) | exact peak | previous default | error | new default | error |");
    println!("|---|---|---|---|---|---|");
    let old = MultipassSettings {
        jump_threshold: 0.0,
        ..settings(&[64, 32, 32], 75.0, 0.0, Cubic)
    };
    let new = MultipassSettings::from_windows(&[64, 32, 32], 75.0, Predictors::Coarse).unwrap();
    for width in [8.0, 16.0, 32.0, 64.0, 128.0, 256.0] {
        let zone = Flow::ShearZone {
            centre,
            width,
            v_left: 0.0,
            v_right: JUMP,
            axis: Axis::X,
        };
        let (a, b) = render_pair(size, size, &ParticleSettings::default(), &zone, 2);
        let exact = zone.gradient(centre, 0.0).dv_dx;
        let peak = |s: &MultipassSettings| {
            let (f, _) = multipass::run(&engine, &a, &b, s, &corr).unwrap();
            peak_strain(&f)
        };
        let (po, pn) = (peak(&old), peak(&new));
        println!(
            "| {width} | {exact:.4} | {po:.4} | {:+.1} % | {pn:.4} | {:+.1} % |",
            100.0 * (po / exact - 1.0),
            100.0 * (pn / exact - 1.0)
        );
    }
}

/// RMS error and the largest |relative speed error| of the 32-px rings inside the image.
fn vortex_errors(field: &VectorField, vortex: &Flow, size: usize) -> (f64, f64) {
    let exact = exact_field(vortex, &field.grid);
    let border = one_window_border(field);
    let c = size as f64 / 2.0;
    let rings = ring_speed_errors(field, &exact, (c, c), 32.0, border);
    let worst = rings
        .iter()
        .filter(|(r, _, _)| *r < c - 64.0 && *r > 16.0)
        .map(|(_, e, _)| *e)
        .fold(0.0f64, |w, e| if e.abs() > w.abs() { e } else { w });
    (compare(field, &exact, border).rms, worst)
}

/// The largest along-strike mean of dv/dx by central differences.
fn peak_strain(field: &VectorField) -> f64 {
    let p = column_profile(field, one_window_border(field));
    p.windows(3)
        .map(|w| (w[2].1 - w[0].1) / (w[2].0 - w[0].0))
        .fold(f64::NEG_INFINITY, f64::max)
}
