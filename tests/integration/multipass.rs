//! Multi-pass correlation with window deformation against exact synthetic flows.

use tecpiv::accuracy::{compare, one_window_border};
use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::multipass::{
    self, Deformation, Interpolation, MultipassSettings, Predictors,
};
use tecpiv::correlate::{CorrelationSettings, Engine};
use tecpiv::field::Status;
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::synth::{exact_field, render_pair, Axis, Flow, ParticleSettings};

fn rankine() -> Flow {
    // DESIGN §5 at a quarter of the size: 1024², radius 256 px, 5 px maximum displacement.
    Flow::rankine((512.0, 512.0), 256.0, 5.0)
}

/// The CPU multi-pass field of `windows` at `overlap` % with symmetric deformation.
fn symmetric_multipass(
    a: &tecpiv::image::Image,
    b: &tecpiv::image::Image,
    windows: &[usize],
    overlap: f64,
) -> tecpiv::field::VectorField {
    let mut s = MultipassSettings::from_windows(windows, overlap, Predictors::Coarse).unwrap();
    s.deformation = Deformation::Symmetric;
    let (field, _) =
        multipass::run(&CpuEngine::new(), a, b, &s, &CorrelationSettings::default()).unwrap();
    field
}

#[test]
fn deformation_halves_the_rankine_error_of_a_single_pass() {
    let flow = rankine();
    let (a, b) = render_pair(1024, 1024, &ParticleSettings::default(), &flow, 31);
    let engine = CpuEngine::new();
    let corr = CorrelationSettings::default();

    let grid = Grid::new(&GridSpec::square(32, 16), a.width, a.height).unwrap();
    let single = engine.correlate(&a, &b, &grid, &corr).unwrap();
    let exact = exact_field(&flow, &grid);
    let border = one_window_border(&single);
    let e1 = compare(&single, &exact, border);

    for (predictors, deformation, interpolation) in [
        (
            Predictors::Coarse,
            Deformation::SecondFrame,
            Interpolation::Bspline,
        ),
        (
            Predictors::Overlapped,
            Deformation::SecondFrame,
            Interpolation::Bspline,
        ),
        (
            Predictors::Coarse,
            Deformation::Symmetric,
            Interpolation::Bspline,
        ),
        (
            Predictors::Coarse,
            Deformation::SecondFrame,
            Interpolation::Bspline5,
        ),
        (
            Predictors::Coarse,
            Deformation::SecondFrame,
            Interpolation::Bicubic,
        ),
        (
            Predictors::Coarse,
            Deformation::Symmetric,
            Interpolation::Bilinear,
        ),
    ] {
        let mut s = MultipassSettings::from_windows(&[128, 64, 32], 50.0, predictors).unwrap();
        s.deformation = deformation;
        s.interpolation = interpolation;
        let (field, reports) = multipass::run(&engine, &a, &b, &s, &corr).unwrap();
        assert_eq!(field.grid, grid, "final pass on the single-pass grid");
        let e = compare(&field, &exact, border);
        println!(
            "single pass w=32: {e1}\n{predictors:?}/{deformation:?}/{interpolation:?} 128→64→32: \
             {e}\n{reports:?}"
        );
        if interpolation == Interpolation::Bilinear {
            // Bilinear resampling blurs 3-px particles: better than one pass, not twice.
            assert!(e.rms < e1.rms, "bilinear: {} vs single {}", e.rms, e1.rms);
        } else {
            assert!(
                e.rms * 2.0 <= e1.rms,
                "{deformation:?}/{interpolation:?}: {} vs single {}",
                e.rms,
                e1.rms
            );
        }
        assert!(e.invalid == 0);
    }
}

#[test]
fn a_256_px_shear_zone_keeps_its_peak_strain_at_a_final_window_of_32() {
    let flow = Flow::ShearZone {
        centre: 384.0,
        width: 256.0,
        v_left: 0.0,
        v_right: 5.0,
        axis: Axis::default(),
    };
    let (a, b) = render_pair(768, 512, &ParticleSettings::default(), &flow, 41);
    let field = symmetric_multipass(&a, &b, &[128, 64, 32], 75.0);
    let g = field.grid;
    // dv/dx by central differences, averaged over the interior rows.
    let border = one_window_border(&field);
    let mut best = (0.0f64, 0.0f64);
    for ix in border.max(1)..g.nx - border.max(1) {
        let mut sum = 0.0;
        let mut n = 0;
        for iy in border..g.ny - border {
            let (l, r) = (field.index(ix - 1, iy), field.index(ix + 1, iy));
            assert_eq!(
                (field.status[l], field.status[r]),
                (Status::Valid, Status::Valid)
            );
            sum += (field.v[r] - field.v[l]) as f64 / (2.0 * g.step_x as f64);
            n += 1;
        }
        let mean = sum / n as f64;
        if mean > best.0 {
            best = (mean, g.x(ix));
        }
    }
    let analytic = flow.gradient(384.0, 256.0).dv_dx;
    println!(
        "peak dv/dx {:.5} at x = {} vs analytic {analytic:.5} at 384",
        best.0, best.1
    );
    assert!(
        (best.0 - analytic).abs() <= 0.10 * analytic,
        "{} vs {analytic}",
        best.0
    );
    // The zone's centre, where the row-averaged v crosses (V_l + V_r) / 2, is in place.
    let mean_v = |ix: usize| {
        (border..g.ny - border)
            .map(|iy| field.v[field.index(ix, iy)] as f64)
            .sum::<f64>()
            / (g.ny - 2 * border) as f64
    };
    let ix = (0..g.nx - 1)
        .find(|&ix| mean_v(ix) < 2.5 && mean_v(ix + 1) >= 2.5)
        .unwrap();
    let t = (2.5 - mean_v(ix)) / (mean_v(ix + 1) - mean_v(ix));
    let centre = g.x(ix) + t * g.step_x as f64;
    println!("zone centre at x = {centre:.2}");
    assert!((centre - 384.0).abs() < 1.0, "centre {centre}");
}

#[test]
fn a_uniform_shift_converges_and_the_repeats_stop() {
    let flow = Flow::Uniform { u: 6.3, v: -4.7 };
    let (a, b) = render_pair(384, 320, &ParticleSettings::default(), &flow, 43);
    let mut s = MultipassSettings::from_windows(&[64, 32], 50.0, Predictors::Coarse).unwrap();
    s.max_repeats = 5;
    s.refine_max_shift = 4;
    let (field, reports) = multipass::run(
        &CpuEngine::new(),
        &a,
        &b,
        &s,
        &CorrelationSettings::default(),
    )
    .unwrap();
    let e = compare(
        &field,
        &exact_field(&flow, &field.grid),
        one_window_border(&field),
    );
    println!("{e}\n{reports:?}");
    assert!(
        e.rms < 0.05 && e.mean_u.abs() < 0.01 && e.mean_v.abs() < 0.01,
        "{e}"
    );
    let last = reports.last().unwrap();
    assert!(last.mean_change.unwrap() < 0.025 || reports.len() == 2 + 5);
    assert!(
        reports.len() < 2 + 5,
        "a uniform shift settles before five repeats: {reports:?}"
    );
}

#[test]
fn bad_multipass_settings_are_errors() {
    let (a, b) = render_pair(
        64,
        64,
        &ParticleSettings::default(),
        &Flow::Uniform { u: 1.0, v: 1.0 },
        1,
    );
    let corr = CorrelationSettings::default();
    let empty = MultipassSettings::default();
    assert!(multipass::run(&CpuEngine::new(), &a, &b, &empty, &corr).is_err());
    let too_big = MultipassSettings::from_windows(&[128, 32], 50.0, Predictors::Coarse).unwrap();
    let e = multipass::run(&CpuEngine::new(), &a, &b, &too_big, &corr).unwrap_err();
    assert!(e.to_string().contains("larger than"), "{e}");
}

#[test]
fn symmetric_deformation_reports_displacements_of_frame_a_particles() {
    // Solid rotation by 0.02 rad: 5 px at r = 250. Measured halfway between the frames, the
    // displacement would differ from the frame-A one by (R − I)·d / 2, radial, about 0.05 px at
    // r = 250; converted to frame A, no radial bias is left.
    let (w, h) = (512usize, 512usize);
    let flow = Flow::SolidRotation {
        cx: 255.5,
        cy: 255.5,
        angle_rad: 0.02,
    };
    let (a, b) = render_pair(w, h, &ParticleSettings::default(), &flow, 53);
    let field = symmetric_multipass(&a, &b, &[64, 32], 50.0);
    let exact = exact_field(&flow, &field.grid);
    let g = field.grid;
    let (mut radial, mut n) = (0.0f64, 0usize);
    for k in 0..field.len() {
        let (dx, dy) = (g.x(k % g.nx) - 255.5, g.y(k / g.nx) - 255.5);
        let r = (dx * dx + dy * dy).sqrt();
        if (150.0..230.0).contains(&r) && field.status[k] == Status::Valid {
            let (eu, ev) = (
                (field.u[k] - exact.u[k]) as f64,
                (field.v[k] - exact.v[k]) as f64,
            );
            radial += (eu * dx + ev * dy) / r;
            n += 1;
        }
    }
    let radial = radial / n as f64;
    let e = compare(&field, &exact, one_window_border(&field));
    println!("rotation, symmetric 64→32: mean radial error {radial:+.4} px over {n} vectors; {e}");
    assert!(n > 100);
    assert!(radial.abs() < 0.01, "radial bias {radial}");
}

/// The sub-pixel bias of deforming frame B, which a steady flow repeats in every pair of a
/// cumulative series: uniform shifts of 1 + t px (t the fraction) with 5 px particles, mean
/// error of every vector after a converged last pass. The cubic B-spline's bias swings with t
/// by about ±0.001 px; the quintic one is several times smaller.
#[test]
fn the_quintic_spline_deforms_with_a_smaller_sub_pixel_bias() {
    let particles = ParticleSettings {
        diameter: 5.0,
        density: 0.045,
        ..ParticleSettings::default()
    };
    let engine = CpuEngine::new();
    let bias = |interpolation: Interpolation| {
        let mut worst = 0.0f64;
        for t in [0.125, 0.25, 0.625, 0.75] {
            let (mut sum, mut n) = (0.0f64, 0usize);
            for seed in [3u64, 4] {
                let flow = Flow::Uniform { u: 1.0 + t, v: 0.0 };
                let (a, b) = render_pair(384, 384, &particles, &flow, seed);
                let s = MultipassSettings {
                    passes: vec![
                        multipass::Pass {
                            window: (64, 64),
                            step: (16, 16),
                        },
                        multipass::Pass {
                            window: (24, 24),
                            step: (16, 16),
                        },
                    ],
                    deformation: Deformation::SecondFrame,
                    interpolation,
                    max_repeats: 4,
                    tolerance: 0.0,
                    ..MultipassSettings::default()
                };
                let corr = CorrelationSettings::default();
                let (f, _) = multipass::run(&engine, &a, &b, &s, &corr).unwrap();
                for k in 0..f.len() {
                    if f.status[k] == Status::Valid {
                        sum += f64::from(f.u[k]) - (1.0 + t);
                        n += 1;
                    }
                }
            }
            worst = worst.max((sum / n as f64).abs());
        }
        worst
    };
    let (cubic, quintic) = (bias(Interpolation::Bspline), bias(Interpolation::Bspline5));
    println!("largest mean error over the fractions: cubic {cubic:.5} px, quintic {quintic:.5} px");
    assert!(cubic > 0.0005, "the cubic bias this test is about: {cubic}");
    assert!(
        quintic < 0.6 * cubic && quintic < 0.0006,
        "quintic {quintic} vs cubic {cubic}"
    );
}
