//! Cumulative displacement and finite strain against analytic truths: a 300-frame shear-zone
//! series measured by PIV (Eulerian and Lagrangian sums, shear strain), material points in a
//! Rankine vortex, and the polar decomposition of simple shear and rotation.

use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::multipass::{self, Deformation, Interpolation as Deform, Pass};
use tecpiv::correlate::{CorrelationSettings, Engine};
use tecpiv::cumulative::{
    add_finite_strain, missing_increment, polar, write_cumulative_series, Cumulative, Eulerian,
    Interpolation, Lagrangian, SeriesOptions, Track,
};
use tecpiv::derivatives::Scheme;
use tecpiv::field::{Status, VectorField};
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::image::Image;
use tecpiv::output::read_series;
use tecpiv::synth::{exact_field, render_series, Axis, Flow, ParticleSettings};
use tecpiv::Result;

/// Two passes (64 px windows, then 24 px at a 16 px step) with window deformation of frame B
/// along the predictor: the measured increment is the forward displacement of the material at
/// each vector, as a [`Flow`] defines it. The small last window keeps the curvature and kinks
/// of the flows out of the windows (48 and 64 px windows double the Rankine error).
fn settings(first_step: usize, max_repeats: usize, tolerance: f64) -> multipass::MultipassSettings {
    multipass::MultipassSettings {
        passes: vec![
            Pass {
                window: (64, 64),
                step: (first_step, first_step),
            },
            Pass {
                window: (24, 24),
                step: (16, 16),
            },
        ],
        deformation: Deformation::SecondFrame,
        interpolation: Deform::Bspline,
        max_repeats,
        tolerance,
        ..Default::default()
    }
}

/// The passes of both series, converged: the first pass on the last pass's grid and six
/// repeats without a tolerance, so that no two-step oscillation of a coarser predictor is left
/// to sum over the series (docs/time-series.md, "Cumulative displacement and finite strain",
/// has the settings tried and their errors).
fn converged_settings() -> multipass::MultipassSettings {
    settings(16, 6, 0.0)
}

fn piv(
    engine: &dyn Engine,
    a: &Image,
    b: &Image,
    settings: &multipass::MultipassSettings,
) -> Result<VectorField> {
    Ok(multipass::run(engine, a, b, settings, &CorrelationSettings::default())?.0)
}

/// Increments of a rendered series, one pair at a time (frame i + 1 serves pairs i and i + 1).
fn increments(
    width: usize,
    height: usize,
    flow: &Flow,
    frames: usize,
    seed: u64,
    settings: multipass::MultipassSettings,
) -> impl Iterator<Item = Result<VectorField>> {
    let engine = CpuEngine::new();
    // 5 px particles, 0.045 per px²: the B-spline deformation of 3 px particles is biased by
    // a few thousandths of a pixel depending on the sub-pixel shift, which is the same at a
    // point in every pair and so adds up linearly; 5 px particles halve it.
    let mut particles = ParticleSettings::default();
    (particles.diameter, particles.density) = (5.0, 0.045);
    let mut series = render_series(width, height, &particles, flow, seed, frames).unwrap();
    let mut prev = series.next();
    std::iter::from_fn(move || {
        let a = prev.take()?;
        let b = series.next()?;
        let field = piv(&engine, &a, &b, &settings);
        prev = Some(b);
        Some(field)
    })
}

/// Errors of the last frame of a cumulative series of the shear zone `flow` (across y, motion
/// along x) after `pairs` pairs, relative to the largest exact value: max and RMS of the
/// Eulerian and Lagrangian displacement, the Eulerian shear strain and the Lagrangian F_xy.
fn shear_errors(last: &VectorField, flow: &Flow, pairs: usize, v_right: f64) -> [(f64, f64); 4] {
    let grid = last.grid;
    let n = pairs as f64;
    // Exact, analytic: material moves along x with u(y), so after N pairs each point has moved
    // N·u(y) (Eulerian and Lagrangian alike) and the shear strain du/dy is N times the
    // Gaussian slope, largest at the centre.
    let u_of = |y: f64| flow.displacement(0.0, y).0;
    let slope = |y: f64| flow.gradient(0.0, y).du_dy;
    let (d_max, g_max) = (
        n * v_right.abs(),
        n * slope((grid.image_height as f64 - 1.0) / 2.0),
    );
    let get = |name: &str| &last.extra(name).unwrap().values;
    let tracked = get("tracked_pairs");
    let inner = |k: usize| grid.inside(k, 2);
    // Eulerian: windows that never met the particle-free gaps, which after N pairs reach
    // N·u(y) from the left edge where u > 0 (the window's bottom row is its fastest) and
    // N·|u(y)| from the right edge where u < 0 (its top row).
    let eulerian: Vec<usize> = (0..grid.len())
        .filter(|&k| {
            let (c0, r0) = grid.window_origin(k);
            let fast = n * u_of((r0 + grid.window_y - 1) as f64);
            let slow = n * u_of(r0 as f64);
            inner(k)
                && c0 as f64 >= fast
                && (c0 + grid.window_x) as f64 <= grid.image_width as f64 + slow.min(0.0)
        })
        .collect();
    // Lagrangian: material points still followed, and their neighbours (the derivatives).
    let followed = |k: usize| tracked[k] as usize == pairs;
    let lagrangian: Vec<usize> = (0..grid.len())
        .filter(|&k| {
            inner(k)
                && [k, k - 1, k + 1, k - grid.nx, k + grid.nx]
                    .iter()
                    .all(|&j| followed(j))
        })
        .collect();
    assert!(
        eulerian.len() > 100 && lagrangian.len() > 100,
        "{} Eulerian and {} Lagrangian vectors to compare",
        eulerian.len(),
        lagrangian.len()
    );
    let stats = |keep: &[usize], err: &dyn Fn(usize, f64) -> f64| {
        let e: Vec<f64> = keep.iter().map(|&k| err(k, grid.y(k / grid.nx))).collect();
        let max = e.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        (
            max,
            (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt(),
        )
    };
    let disp = |un: &'static str, vn: &'static str| {
        move |k: usize, y: f64| {
            (f64::from(get(un)[k]) - n * u_of(y)).hypot(f64::from(get(vn)[k])) / d_max
        }
    };
    [
        stats(&eulerian, &disp("u_eul", "v_eul")),
        stats(&lagrangian, &disp("u_lag", "v_lag")),
        stats(&eulerian, &|k, y| {
            (2.0 * f64::from(get("eul_exy")[k]) - n * slope(y)) / g_max
        }),
        stats(&lagrangian, &|k, y| {
            (f64::from(get("f_xy")[k]) - n * slope(y)) / g_max
        }),
    ]
}

fn describe(e: &[(f64, f64); 4]) -> String {
    let names = [
        "Eulerian displacement",
        "Lagrangian displacement",
        "Eulerian shear strain",
        "Lagrangian F_xy",
    ];
    names
        .iter()
        .zip(e)
        .map(|(n, (max, rms))| format!("{n} {:.2} % / {:.2} %", max * 100.0, rms * 100.0))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Errors of a 300-frame shear-zone series measured by PIV (see [`shear_errors`]): increments
/// of seed 11 streamed into a series file and read back (second-order differences), and the
/// same increments through fourth-order differences.
struct ShearSeries {
    measured: [(f64, f64); 4],
    measured4: [(f64, f64); 4],
}

/// An erf profile across y (centre 191.5, width 384 of a 384 px high frame) from `v_left` to
/// `v_right` px per pair along x, 24 px windows at a 16 px step, no particles injected, so that
/// gaps N·|u(y)| wide open on the left where u > 0 and on the right where u < 0. Checks the
/// cumulative machinery on exact increments first.
fn shear_series(width: usize, v_left: f64, v_right: f64) -> ShearSeries {
    let (height, frames) = (384, 300);
    let pairs = frames - 1;
    let flow = Flow::ShearZone {
        centre: 191.5,
        width: 384.0,
        v_left,
        v_right,
        axis: Axis::Y,
    };
    let grid = Grid::new(&GridSpec::square(24, 16), width, height).unwrap();
    let options = SeriesOptions::default();
    let fourth = SeriesOptions {
        derivatives: Scheme::FourthOrder,
        ..options.clone()
    };

    // The cumulative machinery alone: exact increments.
    let exact_series = |options: &SeriesOptions| {
        let mut state = Cumulative::new(&grid, options);
        let mut last = None;
        for _ in 0..pairs {
            last = Some(state.push(exact_field(&flow, &grid)).unwrap());
        }
        shear_errors(&last.unwrap(), &flow, pairs, v_right)
    };
    let (exact, exact4) = (exact_series(&options), exact_series(&fourth));

    // Measured by PIV, streamed into a series file and read back.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("series.nc");
    let times: Vec<f64> = (1..=pairs).map(|i| i as f64).collect();
    let start = std::time::Instant::now();
    // The same increments through fourth-order differences, alongside.
    let mut state4 = Cumulative::new(&grid, &fourth);
    let mut last4 = None;
    let report = write_cumulative_series(
        &path,
        increments(width, height, &flow, frames, 11, converged_settings()).inspect(|inc| {
            if let Ok(inc) = inc {
                last4 = Some(state4.push(inc.clone()).unwrap());
            }
        }),
        &times,
        &options,
    )
    .unwrap();
    let elapsed = start.elapsed().as_secs_f64();
    let measured4 = shear_errors(&last4.unwrap(), &flow, pairs, v_right);
    assert_eq!(report.frames, pairs);
    let series = read_series(&path).unwrap();
    assert_eq!(series.fields.len(), pairs);
    assert_eq!(series.times, times);
    let measured = shear_errors(series.fields.last().unwrap(), &flow, pairs, v_right);
    println!(
        "shear zone {width}x{height}, {pairs} pairs from {v_left} to {v_right} px; max / RMS error relative to the largest exact value:\n  exact \
         increments: {}\n  PIV increments ({elapsed:.1} s): {}\n  fourth-order differences, \
         exact increments: {}\n  fourth-order differences, PIV increments: {}",
        describe(&exact),
        describe(&measured),
        describe(&exact4),
        describe(&measured4)
    );
    for (i, (max, _)) in exact.iter().chain(&exact4).enumerate() {
        assert!(*max < 0.01, "exact increments, quantity {i}: {max}");
    }
    // The fourth-order stencil removes the truncation error of the Eulerian strain (0.44 %).
    assert!(exact4[2].0 < 0.001, "fourth order: {:?}", exact4[2]);
    // The gap is real: at the fast side's left edge the Eulerian sum misses most of the motion.
    let last = series.fields.last().unwrap();
    let k = (grid.ny - 3) * grid.nx + 2;
    let want = pairs as f64 * flow.displacement(0.0, grid.y(grid.ny - 3)).0;
    let got = f64::from(last.extra("u_eul").unwrap().values[k]);
    assert!(got < 0.8 * want, "in the gap: {got} vs {want}");
    ShearSeries {
        measured,
        measured4,
    }
}

/// The paper's 300-frame shear zone (DESIGN §5: V_l = 0, V_r = 5 px per pair) at reduced size,
/// 2048 × 384 so that material crossing the frame in 299 pairs (1495 px) leaves vectors behind
/// the gap: with exact increments the cumulative fields are exact and the strain within 0.44 %
/// (the central difference's truncation on the 16 px grid; 0.01 % with the fourth-order
/// scheme); with PIV increments and the default cubic B-spline deformation the Eulerian
/// displacement is within 0.12 % and the Eulerian shear strain within 0.85 % (0.33 % RMS) of
/// the exact cumulative field, the 1 %; the quintic spline gives 0.50 % (0.18 % RMS).
/// Errors are relative to the largest exact value (N·V_r; the peak exact strain N·du/dy at the
/// centre) at every vector outside the gaps and two vectors from the image edges.
#[test]
fn shear_zone_series_cumulative_displacement_and_strain() {
    let e = shear_series(2048, 0.0, 5.0);
    for (max, _) in &e.measured[..2] {
        assert!(*max < 0.01, "PIV cumulative displacement: max error {max}");
    }
    let (max, rms) = e.measured[2];
    assert!(
        max < 0.01 && rms < 0.005,
        "PIV Eulerian shear strain: {max} / {rms}"
    );
    // Not bounded by the issue, and larger: the Lagrangian F_xy (2.3 % at worst, 0.54 % RMS)
    // and the fourth-order Eulerian strain (1.34 %, 0.45 % RMS; it amplifies the PIV noise).
    let [(f_max, f_rms), (s4_max, s4_rms)] = [e.measured[3], e.measured4[2]];
    assert!(f_max < 0.03 && f_rms < 0.008, "F_xy: {f_max} / {f_rms}");
    assert!(
        s4_max < 0.02 && s4_rms < 0.008,
        "fourth order: {s4_max} / {s4_rms}"
    );
}

/// A harder series than the paper's: −1.5 to +1.5 px per pair (768 × 384), so that the peak
/// strain lies on rows that barely move and keep their particles for the whole series. The
/// displacement stays within 1 %, the strain does not (1.25 % Eulerian, 2.4 % Lagrangian F_xy
/// at worst, 0.5–0.65 % RMS): docs/time-series.md explains why and lists what was tried.
#[test]
fn shear_zone_with_a_stationary_centre() {
    let e = shear_series(768, -1.5, 1.5);
    for (max, _) in &e.measured[..2] {
        assert!(*max < 0.01, "PIV cumulative displacement: max error {max}");
    }
    // The strain differentiates the summed PIV error of neighbouring rows, and in this steady
    // flow a point's error is much the same in every pair, so it adds up linearly over 299
    // pairs: the bounds hold the errors docs/time-series.md reports, not the 1 %.
    let bounds = [(0.015, 0.008), (0.03, 0.008)];
    for ((max, rms), (bound, rms_bound)) in e.measured[2..].iter().zip(bounds) {
        assert!(
            *rms < rms_bound && *max < bound,
            "PIV shear strain: {max} / {rms}"
        );
    }
}

/// Material points in a Rankine vortex over 100 pairs: with exact increments the sampling
/// ends within 0.05 px of the exact paths; measured by PIV, with the converged passes, within
/// 0.5 px (the bound) for each of four particle patterns (docs/time-series.md has the
/// errors of each and of other settings). Points start in the core and outside it, at least 40 px from the kink of the profile at the core's
/// edge (which no window of PIV resolves: the bicubic stencil reaches 1.5 steps and each
/// window half its 24 px beyond, 36 px), and where particles stay (the corners empty as they
/// turn).
#[test]
fn rankine_material_points_follow_exact_paths() {
    let (size, pairs) = (384, 100);
    let (c, radius) = (191.5, 96.0);
    let flow = Flow::rankine((c, c), radius, 1.0);
    let grid = Grid::new(&GridSpec::square(24, 16), size, size).unwrap();
    let points: Vec<(f64, f64)> = (0..grid.ny)
        .flat_map(|iy| (0..grid.nx).map(move |ix| (ix, iy)))
        .map(|(ix, iy)| (grid.x(ix), grid.y(iy)))
        .filter(|p| {
            let r = (p.0 - c).hypot(p.1 - c);
            (r - radius).abs() >= 40.0 && r <= 150.0
        })
        .collect();
    let exact: Vec<(f64, f64)> = points
        .iter()
        .map(|p| flow.advect(p.0, p.1, pairs))
        .collect();
    let worst = |l: &Lagrangian| {
        l.positions()
            .iter()
            .zip(&exact)
            .map(|(p, e)| (p.0 - e.0).hypot(p.1 - e.1))
            .fold(0.0, f64::max)
    };

    let mut exact_inc = Lagrangian::from_points(points.clone());
    let mut bilinear =
        Lagrangian::from_points(points.clone()).with_interpolation(Interpolation::Bilinear);
    let inc = exact_field(&flow, &grid);
    for _ in 0..pairs {
        exact_inc.advance(&inc).unwrap();
        bilinear.advance(&inc).unwrap();
    }
    let (e_cubic, e_lin) = (worst(&exact_inc), worst(&bilinear));

    let turned = {
        let (p, e) = (points[0], exact[0]);
        (e.1 - c).atan2(e.0 - c) - (p.1 - c).atan2(p.0 - c)
    };
    println!(
        "Rankine: {} points over {pairs} pairs (outermost turned {:.1} deg); end error with \
         exact increments: bicubic {e_cubic:.4} px, bilinear {e_lin:.4} px",
        points.len(),
        turned.to_degrees().abs()
    );
    assert!(e_cubic < 0.05, "bicubic sampling alone: {e_cubic} px");
    // Four particle patterns: the bound must hold for each, not for a chosen one.
    let mut measured = None;
    for seed in 5..=8 {
        let mut tracked = Lagrangian::from_points(points.clone());
        for inc in increments(size, size, &flow, pairs + 1, seed, converged_settings()) {
            tracked.advance(&inc.unwrap()).unwrap();
        }
        assert_eq!(tracked.increments(), pairs);
        assert!(tracked.tracks().iter().all(|t| *t == Track::Tracking));
        let e_piv = worst(&tracked);
        let rms = (tracked
            .positions()
            .iter()
            .zip(&exact)
            .map(|(p, e)| (p.0 - e.0).powi(2) + (p.1 - e.1).powi(2))
            .sum::<f64>()
            / points.len() as f64)
            .sqrt();
        println!("  seed {seed}: PIV increments {e_piv:.3} px largest, {rms:.3} px RMS");
        // The PIV error of one pair is nearly the same in the next pairs, which see the same
        // particles moved a little: it adds up almost linearly.
        assert!(
            e_piv < 0.5 && rms < 0.3,
            "seed {seed}: PIV-tracked points end {e_piv} px (RMS {rms} px) from their exact paths"
        );
        measured.get_or_insert(tracked);
    }
    let measured = measured.unwrap();
    // Path length: the exact path's polyline length.
    let k = 0;
    let mut exact_len = 0.0;
    let (mut x, mut y) = points[k];
    for _ in 0..pairs {
        let (u, v) = flow.displacement(x, y);
        exact_len += u.hypot(v);
        x += u;
        y += v;
    }
    let got = measured.path_lengths()[k];
    assert!(
        (got - exact_len).abs() < 0.01 * exact_len,
        "path {got} vs {exact_len}"
    );
}

/// A field u = (F − I)·X on a grid: the displacement of a homogeneous deformation F.
fn homogeneous(f: [[f64; 2]; 2]) -> VectorField {
    let grid = Grid::new(&GridSpec::square(16, 8), 96, 80).unwrap();
    let mut field = VectorField::zeros(grid);
    for iy in 0..grid.ny {
        for ix in 0..grid.nx {
            let (x, y) = (grid.x(ix) - 40.0, grid.y(iy) - 30.0);
            let k = field.index(ix, iy);
            field.u[k] = ((f[0][0] - 1.0) * x + f[0][1] * y) as f32;
            field.v[k] = (f[1][0] * x + (f[1][1] - 1.0) * y) as f32;
        }
    }
    field
}

fn close(got: f32, want: f64, tol: f64, what: &str) {
    assert!(
        (f64::from(got) - want).abs() <= tol,
        "{what}: {got} instead of {want}"
    );
}

/// Simple shear u = γ·y: the textbook polar decomposition (Ramsay & Huber 1983): rotation
/// −atan(γ/2), U = [[2, γ], [γ, 2 + γ²]] / √(4 + γ²), s1 = γ/2 + √(1 + γ²/4) = 1/s2,
/// long axis at ½·atan(2/γ) from the shear direction, γ_max = γ·√(γ² + 4)/2, no area change.
#[test]
fn finite_strain_of_simple_shear_is_the_analytic_polar_decomposition() {
    for gamma in [0.1, 1.0, 2.5] {
        let mut field = homogeneous([[1.0, gamma], [0.0, 1.0]]);
        add_finite_strain(&mut field).unwrap();
        let k = field.index(3, 4);
        let e = |n: &str| field.extra(n).unwrap().values[k];
        let root = (4.0 + gamma * gamma).sqrt();
        let s1 = gamma / 2.0 + (1.0 + gamma * gamma / 4.0).sqrt();
        let tol = 2e-5 * (1.0 + gamma * gamma);
        close(
            e("rotation"),
            -(gamma / 2.0).atan().to_degrees(),
            1e-3,
            "rotation",
        );
        close(e("u_xx"), 2.0 / root, tol, "U_xx");
        close(e("u_xy"), gamma / root, tol, "U_xy");
        close(e("u_yy"), (2.0 + gamma * gamma) / root, tol, "U_yy");
        close(e("s1"), s1, tol, "s1");
        close(e("s2"), 1.0 / s1, tol, "s2");
        close(
            e("s1_azimuth"),
            0.5 * (2.0 / gamma).atan().to_degrees(),
            1e-3,
            "axis",
        );
        close(
            e("s1_azimuth_ref"),
            90.0 - 0.5 * (2.0 / gamma).atan().to_degrees(),
            1e-3,
            "reference axis",
        );
        close(e("gamma_max"), gamma * root / 2.0, tol, "gamma_max");
        close(e("ellipticity"), s1 * s1, tol * 4.0, "ellipticity");
        close(e("area_change"), 0.0, tol, "area change");
        close(e("f_xy"), gamma, tol, "F_xy");
    }
}

/// Rigid rotation from the synthetic flow (counter-clockwise on screen, i.e. negative in image
/// axes), rotation after stretching, and an area change.
#[test]
fn finite_strain_of_rotation_stretch_and_dilation() {
    let grid = Grid::new(&GridSpec::square(16, 8), 96, 80).unwrap();
    let a: f64 = 0.4;
    let mut field = exact_field(
        &Flow::SolidRotation {
            cx: 40.0,
            cy: 30.0,
            angle_rad: a,
        },
        &grid,
    );
    add_finite_strain(&mut field).unwrap();
    let k = field.index(4, 3);
    let e = |f: &VectorField, n: &str| f.extra(n).unwrap().values[k];
    close(e(&field, "rotation"), -a.to_degrees(), 1e-3, "rotation");
    close(e(&field, "s1"), 1.0, 1e-5, "s1");
    close(e(&field, "s2"), 1.0, 1e-5, "s2");
    close(e(&field, "gamma_max"), 0.0, 1e-5, "gamma_max");

    // F = R(β)·diag(1.5, 0.8): rotation β, stretches 1.5 and 0.8 along x and y of the
    // reference, long axis at β in the deformed state, area ratio 1.2.
    let b: f64 = 0.3;
    let (s, c) = b.sin_cos();
    let f = [[1.5 * c, -0.8 * s], [1.5 * s, 0.8 * c]];
    let mut field = homogeneous(f);
    add_finite_strain(&mut field).unwrap();
    close(e(&field, "rotation"), b.to_degrees(), 1e-3, "rotation");
    close(e(&field, "s1"), 1.5, 1e-5, "s1");
    close(e(&field, "s2"), 0.8, 1e-5, "s2");
    close(e(&field, "u_xy"), 0.0, 1e-5, "U_xy");
    close(
        e(&field, "s1_azimuth"),
        b.to_degrees(),
        1e-3,
        "deformed axis",
    );
    close(e(&field, "s1_azimuth_ref"), 0.0, 1e-3, "reference axis");
    close(e(&field, "area_change"), 0.2, 1e-5, "area change");
    // A fold-over (det F < 0) has no polar decomposition.
    assert!(polar(&[[1.0, 0.0], [0.0, -0.5]]).is_none());
    let mut field = homogeneous([[1.0, 0.0], [0.0, -0.5]]);
    add_finite_strain(&mut field).unwrap();
    assert!(e(&field, "s1").is_nan());
}

/// The closed form against a naive reference: R = W·Vᵀ and U = V·Σ·Vᵀ from the SVD F = W·Σ·Vᵀ.
#[test]
fn polar_decomposition_matches_the_svd() {
    let mut state = 0x2545F4914F6CDD1Du64;
    let mut rand = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..200 {
        let f = [[1.0 + rand(), rand()], [rand(), 1.0 + rand()]];
        let m = nalgebra::Matrix2::new(f[0][0], f[0][1], f[1][0], f[1][1]);
        let Some(p) = polar(&f) else {
            assert!(m.determinant() <= 0.0);
            continue;
        };
        let svd = m.svd(true, true);
        let (w, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
        let r = w * vt;
        let u = vt.transpose() * nalgebra::Matrix2::from_diagonal(&svd.singular_values) * vt;
        assert!((r[(1, 0)].atan2(r[(0, 0)]) - p.rotation).abs() < 1e-9);
        for (i, j) in [(0, 0), (0, 1), (1, 1)] {
            assert!((u[(i, j)] - p.stretch[i][j]).abs() < 1e-9);
        }
        let sv = svd.singular_values;
        assert!((sv.max() - p.s1).abs() < 1e-9 && (sv.min() - p.s2).abs() < 1e-9);
    }
}

/// Invalid increments are counted and flagged, not summed silently; the wrong grid is an error.
#[test]
fn missing_increments_are_counted_and_grids_checked() {
    let grid = Grid::new(&GridSpec::square(32, 16), 128, 128).unwrap();
    let flow = Flow::Uniform { u: 0.5, v: 0.25 };
    let mut eul = Eulerian::new(grid);
    let mut inc = exact_field(&flow, &grid);
    eul.add(&inc).unwrap();
    inc.status[7] = Status::Median;
    eul.add(&inc).unwrap();
    eul.add(&missing_increment(&grid)).unwrap();
    let t = eul.total();
    assert_eq!((t.u[0], t.v[0]), (1.0, 0.5));
    assert_eq!((t.u[7], t.status[7]), (0.5, Status::NoCorrelation));
    assert_eq!(t.extra("eul_missing").unwrap().values[7], 2.0);
    assert_eq!(eul.missing()[0], 1);
    let other = Grid::new(&GridSpec::square(32, 32), 128, 128).unwrap();
    assert!(eul.add(&exact_field(&flow, &other)).is_err());

    // A series whose increments stop early, or that yields an error, writes nothing.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("short.nc");
    let incs = (0..2).map(|_| Ok(exact_field(&flow, &grid)));
    let err = write_cumulative_series(&path, incs, &[1.0, 2.0, 3.0], &SeriesOptions::default())
        .unwrap_err();
    assert!(err.to_string().contains("3 times"), "{err}");
    assert!(!path.exists());
    let incs = vec![
        Ok(exact_field(&flow, &grid)),
        Err(tecpiv::Error::bad_image("pair_0001.nc", "truncated")),
    ];
    let err =
        write_cumulative_series(&path, incs, &[1.0, 2.0], &SeriesOptions::default()).unwrap_err();
    assert!(err.to_string().contains("pair_0001.nc"), "{err}");
    assert!(!path.exists());
}
