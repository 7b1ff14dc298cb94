//! Displacements measured at given points ([`measure_at_points`]): a uniform shift, and
//! material points next to the radius of a Rankine vortex (the kink of its speed profile)
//! over a 20-pair series with the project template's passes (128, 64, 32 px at 50 %
//! overlap), against the same points moved by the fields interpolated between their vectors.

use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::multipass::{self, MultipassSettings, Predictors};
use tecpiv::correlate::points::{measure_at_points, measure_at_points_with, PointSettings};
use tecpiv::correlate::CorrelationSettings;
use tecpiv::cumulative::{Cumulative, Lagrangian, SeriesOptions, Track};
use tecpiv::grid::Grid;
use tecpiv::synth::{render_pair, render_series, Flow, ParticleSettings};

const SIZE: usize = 512;
const CENTRE: (f64, f64) = (256.3, 255.6);
const RADIUS: f64 = 128.0;

/// 2.5 px at a radius of 128 px: the slope of the speed jumps by 2 × 2.5 / 128 ≈ 0.039 px per
/// px at the radius, as on the 5-px vortex of radius 256 px of docs/sharp-features.md.
fn vortex() -> Flow {
    Flow::rankine(CENTRE, RADIUS, 2.5)
}

/// The passes of the project template's multi-pass example.
fn template_passes() -> MultipassSettings {
    MultipassSettings::from_windows(&[128, 64, 32], 50.0, Predictors::Coarse).unwrap()
}

/// Points 1, 3 and 6 px inside and outside the radius, at eight angles.
fn points_next_to_radius() -> Vec<(f64, f64)> {
    let mut points = Vec::new();
    for k in 0..8 {
        let angle = 0.3 + k as f64 * std::f64::consts::FRAC_PI_4;
        for dr in [-6.0, -3.0, -1.0, 1.0, 3.0, 6.0] {
            let r = RADIUS + dr;
            points.push((CENTRE.0 + r * angle.cos(), CENTRE.1 + r * angle.sin()));
        }
    }
    points
}

/// Worst and RMS distance (px) between two sets of points.
fn errors(got: &[(f64, f64)], exact: &[(f64, f64)]) -> (f64, f64) {
    let d: Vec<f64> = got
        .iter()
        .zip(exact)
        .map(|(g, e)| (g.0 - e.0).hypot(g.1 - e.1))
        .collect();
    let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
    (d.iter().copied().fold(0.0, f64::max), rms)
}

#[test]
fn a_uniform_shift_is_measured_at_any_point_and_bad_requests_are_refused() {
    let flow = Flow::Uniform { u: 1.3, v: -0.7 };
    let (a, b) = render_pair(256, 256, &ParticleSettings::default(), &flow, 9);
    let engine = CpuEngine::new();
    let s = MultipassSettings::from_windows(&[64, 32], 50.0, Predictors::Coarse).unwrap();
    let corr = CorrelationSettings::default();
    let (field, _) = multipass::run(&engine, &a, &b, &s, &corr).unwrap();
    let points = [(100.3, 57.8), (128.0, 128.0), (171.6, 203.2), (3.0, 128.0)];
    let at = measure_at_points(&engine, (&a, &b), &field, &points, &s, &corr).unwrap();
    for (p, m) in points.iter().zip(&at).take(3) {
        let (u, v) = m.unwrap_or_else(|| panic!("no displacement at {p:?}"));
        assert!((u - 1.3).hypot(v + 0.7) < 0.03, "{p:?}: ({u}, {v})");
    }
    // A point whose window would leave the frame has none.
    assert_eq!(at[3], None);
    let symmetric = MultipassSettings {
        deformation: multipass::Deformation::Symmetric,
        ..s.clone()
    };
    assert!(measure_at_points(&engine, (&a, &b), &field, &points, &symmetric, &corr).is_err());
    let bad = PointSettings {
        window: 0.0,
        ..PointSettings::default()
    };
    assert!(measure_at_points_with(&engine, (&a, &b), &field, &points, &s, &corr, &bad).is_err());
}

/// The points followed through a 20-pair series of the vortex: worst and RMS distance from
/// their exact paths (the 20-fold iterate of the per-pair map x → x + d(x)) with the
/// displacements measured at the points and, for the same fields, interpolated (bicubic).
fn series_errors(seed: u64) -> ((f64, f64), (f64, f64)) {
    let flow = vortex();
    let pairs = 20;
    let points = points_next_to_radius();
    let exact: Vec<(f64, f64)> = points
        .iter()
        .map(|p| flow.advect(p.0, p.1, pairs))
        .collect();
    let engine = CpuEngine::new();
    let s = template_passes();
    let corr = CorrelationSettings::default();
    let mut measured = Lagrangian::from_points(points.clone());
    let mut sampled = Lagrangian::from_points(points.clone());
    let mut frames = render_series(
        SIZE,
        SIZE,
        &ParticleSettings::default(),
        &flow,
        seed,
        pairs + 1,
    )
    .unwrap();
    let mut a = frames.next().unwrap();
    for b in frames {
        let (field, _) = multipass::run(&engine, &a, &b, &s, &corr).unwrap();
        let at = measure_at_points(&engine, (&a, &b), &field, measured.positions(), &s, &corr);
        measured.advance_measured(&field, &at.unwrap()).unwrap();
        sampled.advance(&field).unwrap();
        a = b;
    }
    assert_eq!(measured.increments(), pairs);
    assert!(measured.tracks().iter().all(|t| *t == Track::Tracking));
    let (m, i) = (
        errors(measured.positions(), &exact),
        errors(sampled.positions(), &exact),
    );
    println!(
        "seed {seed}: {} points after {pairs} pairs: measured at the points max {:.3} RMS \
         {:.3} px; interpolated (bicubic) max {:.3} RMS {:.3} px",
        points.len(),
        m.0,
        m.1,
        i.0,
        i.1
    );
    (m, i)
}

/// Measured at the points, the drift next to the radius is less than half the interpolated
/// one, worst point and RMS, for each of three particle patterns; interpolated, it is the
/// 2–3.4 px of docs/sharp-features.md. The bound (every point within 0.5 px) is not
/// met: the points' own windows still average the kink (0.9–1.2 px worst, 0.4 px RMS).
#[test]
fn points_next_to_the_radius_drift_less_measured_than_interpolated() {
    for seed in [11, 12, 13] {
        let (measured, interpolated) = series_errors(seed);
        assert!(interpolated.0 >= 2.0, "seed {seed}: {interpolated:?}");
        assert!(
            measured.0 <= 0.55 * interpolated.0 && measured.1 <= 0.45 * interpolated.1,
            "seed {seed}: measured {measured:?}, interpolated {interpolated:?}"
        );
    }
}

#[test]
fn a_series_pushed_pair_by_pair_moves_its_points_by_the_measured_shift() {
    let flow = Flow::Uniform { u: 1.3, v: -0.7 };
    let s = MultipassSettings::from_windows(&[64, 32], 50.0, Predictors::Coarse).unwrap();
    let corr = CorrelationSettings::default();
    let engine = CpuEngine::new();
    let last = s.passes.last().unwrap();
    let spec = tecpiv::grid::GridSpec::new(last.window, last.step);
    let grid = Grid::new(&spec, 256, 256).unwrap();
    let mut series = Cumulative::new(&grid, &SeriesOptions::default());
    let frames: Vec<_> = render_series(256, 256, &ParticleSettings::default(), &flow, 5, 4)
        .unwrap()
        .collect();
    let mut last_frame = None;
    for pair in frames.windows(2) {
        last_frame = Some(
            series
                .push_pair(&engine, (&pair[0], &pair[1]), &s, &corr)
                .unwrap(),
        );
    }
    let frame = last_frame.unwrap();
    let (u, v) = (frame.extra("u_lag").unwrap(), frame.extra("v_lag").unwrap());
    // The same points moved one pair at a time by the library's two steps.
    let mut points = Lagrangian::on_grid(&grid);
    let mut vectors = (0.0, 0.0);
    for pair in frames.windows(2) {
        let (field, _) = multipass::run(&engine, &pair[0], &pair[1], &s, &corr).unwrap();
        for k in 0..grid.len() {
            vectors.0 += (field.u[k] as f64 - 1.3) / grid.len() as f64;
            vectors.1 += (field.v[k] as f64 + 0.7) / grid.len() as f64;
        }
        let at = measure_at_points(
            &engine,
            (&pair[0], &pair[1]),
            &field,
            points.positions(),
            &s,
            &corr,
        );
        points.advance_measured(&field, &at.unwrap()).unwrap();
    }
    let steps = points.displacements();
    // Points two vectors from the edges, which no window leaves and no particle gap reaches,
    // each within the noise of three half-size windows, on average as the vectors.
    let inner: Vec<usize> = (0..grid.len())
        .filter(|&k| {
            let (ix, iy) = (k % grid.nx, k / grid.nx);
            (2..grid.nx - 2).contains(&ix) && (2..grid.ny - 2).contains(&iy)
        })
        .collect();
    let (mut mean, mut sq) = ((0.0, 0.0), 0.0);
    for &k in &inner {
        assert_eq!(
            (u.values[k], v.values[k]),
            (steps[k].0 as f32, steps[k].1 as f32)
        );
        let (du, dv) = (u.values[k] as f64 - 3.9, v.values[k] as f64 + 2.1);
        mean = (mean.0 + du, mean.1 + dv);
        sq += du * du + dv * dv;
    }
    let n = inner.len() as f64;
    let rms = (sq / n).sqrt();
    println!(
        "uniform shift, 3 pairs: points' mean error ({:+.4}, {:+.4}) px, RMS {rms:.4} px over \
         {n} points; the vectors' mean error summed over the pairs ({:+.4}, {:+.4}) px",
        mean.0 / n,
        mean.1 / n,
        vectors.0,
        vectors.1
    );
    assert!(rms < 0.05, "{rms}");
    // What bias there is, is the correlation's own, which the vectors share.
    let off = (mean.0 / n - vectors.0).hypot(mean.1 / n - vectors.1);
    assert!(off < 0.005, "{off}");
}
