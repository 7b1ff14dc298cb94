//! Post-processing on fields whose truth is known independently: analytic smooth fields with
//! planted outliers, linear fields, an erf shear zone measured by the CPU engine, and
//! degenerate fields (all invalid, one vector, NaN).

use tecpiv::cli::post::{DerivativeSettings, PostSettings, SmoothSettings};
use tecpiv::correlate::{cpu::CpuEngine, CorrelationSettings, Engine};
use tecpiv::derivatives;
use tecpiv::field::{Status, VectorField};
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::replace::{replace, Replacement};
use tecpiv::synth::{render_pair, Axis, Flow, ParticleSettings};
use tecpiv::validate::{validate, Filter, ValidationSettings};

/// splitmix64: a seeded generator independent of the code under test.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A smooth analytic field (|d| ≤ 2.5 px, wavelengths ≥ 1200 px) on a 64 px / 16 px grid.
fn smooth_truth() -> VectorField {
    let grid = Grid::new(&GridSpec::square(64, 16), 1024, 768).unwrap();
    let mut f = VectorField::zeros(grid);
    let tau = std::f64::consts::TAU;
    for iy in 0..grid.ny {
        for ix in 0..grid.nx {
            let (x, y) = (grid.x(ix), grid.y(iy));
            let k = f.index(ix, iy);
            f.u[k] = (1.5 * (tau * x / 1400.0).sin() + 0.6 * (tau * y / 1200.0).cos()) as f32;
            f.v[k] = (-0.8 + 1.2 * (tau * (x + y) / 1600.0).cos()) as f32;
        }
    }
    f
}

/// Replaces 10 % of the vectors by random vectors of 5–20 px in a random direction.
fn plant_outliers(f: &mut VectorField, seed: u64) -> Vec<usize> {
    let mut rng = Rng(seed);
    let mut order: Vec<usize> = (0..f.len()).collect();
    for i in (1..order.len()).rev() {
        let j = (rng.next() * (i + 1) as f64) as usize;
        order.swap(i, j);
    }
    let mut planted: Vec<usize> = order[..f.len() / 10].to_vec();
    planted.sort_unstable();
    for &k in &planted {
        let mag = 5.0 + 15.0 * rng.next();
        let angle = std::f64::consts::TAU * rng.next();
        f.u[k] = (mag * angle.cos()) as f32;
        f.v[k] = (mag * angle.sin()) as f32;
    }
    planted
}

#[test]
fn planted_outliers_are_all_caught_and_replaced_close_to_the_truth() {
    let truth = smooth_truth();
    for seed in [1, 2, 3] {
        let mut f = truth.clone();
        let planted = plant_outliers(&mut f, seed);
        let settings = ValidationSettings {
            filters: vec![Filter::median_default()],
        };
        let report = validate(&mut f, &settings).unwrap();
        for k in 0..f.len() {
            let is_planted = planted.binary_search(&k).is_ok();
            assert_eq!(
                f.status[k] == Status::Median,
                is_planted,
                "seed {seed}, vector {k}: planted {is_planted}, status {:?}",
                f.status[k]
            );
        }
        assert_eq!(report.filters[0].rejected, planted.len());
        for method in [
            Replacement::Laplacian,
            Replacement::Springs,
            Replacement::LocalMedian { radius: 1 },
        ] {
            let mut g = f.clone();
            let r = replace(&mut g, &method).unwrap();
            assert_eq!((r.filled, r.unfilled), (planted.len(), 0));
            let error = |k: usize| {
                let du = f64::from(g.u[k] - truth.u[k]);
                let dv = f64::from(g.v[k] - truth.v[k]);
                du.abs().max(dv.abs())
            };
            let on_edge = |k: usize| {
                let (ix, iy) = (k % g.grid.nx, k / g.grid.nx);
                ix == 0 || iy == 0 || ix + 1 == g.grid.nx || iy + 1 == g.grid.ny
            };
            let worst = planted.iter().map(|&k| error(k)).fold(0.0, f64::max);
            let worst_inside = planted
                .iter()
                .filter(|&&k| !on_edge(k))
                .map(|&k| error(k))
                .fold(0.0, f64::max);
            eprintln!(
                "seed {seed} {}: worst replacement error {worst:.4} px, {worst_inside:.4} px off the edge",
                method.name()
            );
            // Springs extrapolate flat across the border (zero normal derivative), so a
            // filled edge vector misses the local gradient; off the edge they meet the bound.
            // The local median is biased by up to half a grid step of gradient (0.3 px here)
            // when the neighbourhood is lopsided, beside another outlier or at the edge.
            let (checked, bound) = match method {
                Replacement::Laplacian => (worst, 0.05),
                Replacement::Springs => (worst_inside, 0.05),
                Replacement::LocalMedian { .. } => (worst, 0.15),
            };
            assert!(
                checked < bound,
                "seed {seed} {method:?}: worst error {worst} px, {worst_inside} px off the edge"
            );
            assert!(planted
                .iter()
                .all(|&k| g.interpolated[k] && g.status[k] == Status::Median));
        }
    }
}

/// e1, e2 of a symmetric 2×2 tensor from its characteristic polynomial.
fn eigenvalues(exx: f64, eyy: f64, exy: f64) -> (f64, f64) {
    let tr = exx + eyy;
    let det = exx * eyy - exy * exy;
    let disc = (tr * tr - 4.0 * det).sqrt();
    ((tr + disc) / 2.0, (tr - disc) / 2.0)
}

#[test]
fn derivatives_are_exact_on_a_linear_field_including_edges_and_beside_holes() {
    let grid = Grid::new(&GridSpec::square(32, 8), 32 + 8 * 14, 32 + 8 * 10).unwrap();
    let mut f = VectorField::zeros(grid);
    let (a, b, c, d) = (0.012, -0.004, 0.007, 0.003);
    for iy in 0..grid.ny {
        for ix in 0..grid.nx {
            let (x, y) = (grid.x(ix), grid.y(iy));
            let k = f.index(ix, iy);
            f.u[k] = (0.4 + a * x + b * y) as f32;
            f.v[k] = (-0.9 + c * x + d * y) as f32;
        }
    }
    let holes = [f.index(7, 5), f.index(0, 4), f.index(14, 0), f.index(3, 10)];
    for &k in &holes {
        f.status[k] = Status::Snr;
    }
    derivatives::compute(&mut f, None, None).unwrap();
    let exy = 0.5 * (b + c);
    let (e1, e2) = eigenvalues(a, d, exy);
    // Direction of e1: the eigenvector (exy, e1 − exx), angle from +x towards +y.
    let mut theta = (e1 - a).atan2(exy).to_degrees();
    if theta > 90.0 {
        theta -= 180.0;
    } else if theta <= -90.0 {
        theta += 180.0;
    }
    let want = [
        ("du_dx", a),
        ("du_dy", b),
        ("dv_dx", c),
        ("dv_dy", d),
        ("exx", a),
        ("eyy", d),
        ("exy", exy),
        ("omega", c - b),
        ("div", a + d),
        ("gmax", e1 - e2),
        ("e1", e1),
        ("e2", e2),
        ("theta_p", theta),
        ("i1", a + d),
        ("i2", a * d - exy * exy),
    ];
    for (name, value) in want {
        let e = f.extra(name).unwrap_or_else(|| panic!("{name} missing"));
        for k in 0..f.len() {
            let got = f64::from(e.values[k]);
            if holes.contains(&k) {
                assert!(got.is_nan(), "{name} at hole {k}: {got}");
            } else {
                let tol = if name == "theta_p" { 1e-3 } else { 2e-6 };
                assert!((got - value).abs() < tol, "{name} at {k}: {got} vs {value}");
            }
        }
    }
}

/// Full width at half maximum of a sampled profile, by linear interpolation.
fn fwhm(xs: &[f64], ys: &[f64]) -> f64 {
    let (imax, &peak) = ys
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .unwrap();
    let half = peak / 2.0;
    let cross = |range: Box<dyn Iterator<Item = usize>>, step: isize| -> f64 {
        for i in range {
            let j = (i as isize + step) as usize;
            if ys[j] < half {
                let t = (ys[i] - half) / (ys[i] - ys[j]);
                return xs[i] + t * (xs[j] - xs[i]);
            }
        }
        panic!("profile does not fall to half its maximum");
    };
    let right = cross(Box::new(imax..ys.len() - 1), 1);
    let left = cross(Box::new((1..=imax).rev()), -1);
    right - left
}

#[test]
fn shear_zone_peak_strain_and_width_match_the_analytic_gaussian() {
    // v(x) = 5 px · (1 + erf((x − 512)/s)) / 2 across a zone of 95 % width 384 px.
    let (width, height) = (1024, 512);
    let (centre, zone, v_right) = (512.0, 384.0, 5.0);
    let flow = Flow::ShearZone {
        centre,
        width: zone,
        v_left: 0.0,
        v_right,
        axis: Axis::X,
    };
    let (a, b) = render_pair(width, height, &ParticleSettings::default(), &flow, 11);
    let grid = Grid::new(&GridSpec::square(64, 16), width, height).unwrap();
    let mut field = CpuEngine::new()
        .correlate(&a, &b, &grid, &CorrelationSettings::default())
        .unwrap();
    let post = PostSettings {
        validation: ValidationSettings {
            filters: vec![Filter::median_default()],
        },
        replacement: Some(Replacement::Laplacian),
        smoothing: None,
        derivatives: Some(DerivativeSettings::default()),
    };
    let report = post.apply(&mut field).unwrap();
    eprintln!("{report}");

    // Analytic: dv/dx = V · exp(−((x − c)/s)²) / (s √π), s = zone / (2 erfinv 0.95).
    let s = zone / (2.0 * 1.385_903_824_349_677_7);
    let peak_true = v_right / (s * std::f64::consts::PI.sqrt());
    let fwhm_true = 2.0 * s * std::f64::consts::LN_2.sqrt();

    // Column means of the engineering maximum shear strain (|dv/dx| in simple shear).
    let gmax = &field.extra("gmax").unwrap().values;
    let xs = grid.xs();
    let profile: Vec<f64> = (0..grid.nx)
        .map(|ix| {
            let col: Vec<f64> = (0..grid.ny)
                .map(|iy| f64::from(gmax[iy * grid.nx + ix]))
                .filter(|g| g.is_finite())
                .collect();
            col.iter().sum::<f64>() / col.len() as f64
        })
        .collect();
    let peak = profile.iter().copied().fold(f64::MIN, f64::max);
    let measured_fwhm = fwhm(&xs, &profile);
    eprintln!(
        "peak {peak:.5} vs {peak_true:.5} ({:+.2} %), FWHM {measured_fwhm:.1} vs {fwhm_true:.1} px ({:+.2} %)",
        100.0 * (peak / peak_true - 1.0),
        100.0 * (measured_fwhm / fwhm_true - 1.0)
    );
    assert!(
        (peak / peak_true - 1.0).abs() < 0.05,
        "peak {peak} vs {peak_true}"
    );
    assert!(
        (measured_fwhm / fwhm_true - 1.0).abs() < 0.05,
        "FWHM {measured_fwhm} vs {fwhm_true}"
    );
}

fn every_stage() -> PostSettings {
    PostSettings {
        validation: ValidationSettings {
            filters: vec![
                Filter::MinMax {
                    umin: -10.0,
                    umax: 10.0,
                    vmin: -10.0,
                    vmax: 10.0,
                },
                Filter::GlobalStd { k: 2.0 },
                Filter::median_default(),
                Filter::Snr { min: 1.5 },
            ],
        },
        replacement: Some(Replacement::Laplacian),
        smoothing: Some(SmoothSettings { s: None }),
        derivatives: Some(DerivativeSettings {
            scale_px_per_mm: Some(10.0),
            dt: Some(60.0),
            ..DerivativeSettings::default()
        }),
    }
}

#[test]
fn all_invalid_field_gives_a_clear_report_and_nan_derivatives() {
    let grid = Grid::new(&GridSpec::square(32, 16), 256, 256).unwrap();
    let mut f = VectorField::zeros(grid);
    f.status.iter_mut().for_each(|s| *s = Status::NoCorrelation);
    f.u.iter_mut().for_each(|u| *u = f32::NAN);
    let report = every_stage().apply(&mut f).unwrap();
    let text = report.to_string();
    assert!(text.contains("0 of 225 vectors valid"), "{text}");
    assert!(
        text.contains("225 left unfilled (no valid vector"),
        "{text}"
    );
    assert!(
        text.contains("smoothing skipped: no usable vector"),
        "{text}"
    );
    assert!(f.interpolated.iter().all(|i| !i));
    for e in &f.extra {
        assert!(e.values.iter().all(|x| x.is_nan()), "{}", e.name);
    }
}

#[test]
fn single_vector_field_passes_every_stage() {
    let grid = Grid::new(&GridSpec::square(32, 16), 32, 32).unwrap();
    assert_eq!(grid.len(), 1);
    let mut f = VectorField::zeros(grid);
    f.u[0] = 1.25;
    f.v[0] = -0.5;
    f.snr[0] = 9.0;
    let report = every_stage().apply(&mut f).unwrap();
    assert_eq!(f.status[0], Status::Valid, "{report}");
    assert_eq!((f.u[0], f.v[0]), (1.25, -0.5));
    assert!(f.extra("exx").unwrap().values[0].is_nan());
    let mag = f.extra("mag").unwrap();
    assert_eq!(mag.units, "mm/s");
    assert!((f64::from(mag.values[0]) - 1.25f64.hypot(0.5) / 10.0 / 60.0).abs() < 1e-7);
}

#[test]
fn nan_inputs_never_spread() {
    let mut f = smooth_truth();
    let n = f.len();
    for k in (0..n).step_by(7) {
        f.u[k] = f32::NAN;
    }
    f.v[3] = f32::INFINITY;
    f.snr.iter_mut().for_each(|s| *s = 5.0);
    f.snr[10] = f32::NAN;
    let report = every_stage().apply(&mut f).unwrap();
    let v = report.validation.as_ref().unwrap();
    assert_eq!(v.non_finite, n.div_ceil(7) + 1, "{report}");
    let r = report.replacement.as_ref().unwrap();
    assert_eq!(r.unfilled, 0, "{report}");
    assert!(f.u.iter().chain(&f.v).all(|x| x.is_finite()), "{report}");
    for e in &f.extra {
        assert!(
            e.values.iter().all(|x| x.is_finite()),
            "{}: {report}",
            e.name
        );
    }
}
