//! Synthetic images and flows checked against analytic truths: particle counts, the mass and
//! centroid of an integrated Gaussian spot, exact shifts, advection and the flows' formulas.

use tecpiv::grid::{Grid, GridSpec};
use tecpiv::synth::{
    exact_cumulative_field, exact_field, render_pair, render_series, seeding_margin,
    splat_particles, try_render_pair, Axis, Flow, Particle, ParticleSettings,
};

fn in_image(p: &Particle, w: usize, h: usize) -> bool {
    p.x >= -0.5 && p.x < w as f64 - 0.5 && p.y >= -0.5 && p.y < h as f64 - 0.5
}

fn one_particle(x: f64, y: f64, sigma: f32, peak: f32) -> Vec<Particle> {
    vec![Particle { x, y, sigma, peak }]
}

#[test]
fn particle_count_matches_density() {
    let (w, h) = (300, 200);
    let s = ParticleSettings::default();
    let flow = Flow::Uniform { u: 2.0, v: -1.0 };
    for seed in 0..4 {
        let series = render_series(w, h, &s, &flow, seed, 1).unwrap();
        let inside = series
            .particles()
            .iter()
            .filter(|p| in_image(p, w, h))
            .count() as f64;
        let mean = s.density * (w * h) as f64;
        // Binomial count: 5 standard deviations.
        assert!(
            (inside - mean).abs() < 5.0 * mean.sqrt(),
            "seed {seed}: {inside} particles in the image, expected {mean}"
        );
        // All seeded particles: exactly round(ρ · area of image + margin).
        let m = seeding_margin(w, h, &s, &flow);
        let total = (s.density * (w as f64 + 2.0 * m) * (h as f64 + 2.0 * m)).round() as usize;
        assert_eq!(series.particles().len(), total);
    }
}

#[test]
fn spot_mass_is_amplitude_times_two_pi_sigma_squared() {
    for &(x, y, sigma) in &[
        (15.0, 16.0, 0.75f32),
        (15.3, 16.7, 0.75),
        (15.5, 15.49, 0.875),
        (14.21, 17.9, 1.0),
        (16.05, 15.5, 1.6),
        (15.8, 16.2, 0.6),
    ] {
        let peak = 200.0f32;
        let img = splat_particles(32, 32, &one_particle(x, y, sigma, peak));
        let total: f64 = img.data.iter().map(|&v| v as f64).sum();
        let expected = peak as f64 * 2.0 * std::f64::consts::PI * (sigma as f64).powi(2);
        assert!(
            (total / expected - 1.0).abs() < 1e-3,
            "spot at ({x}, {y}) σ {sigma}: total {total}, expected {expected}"
        );
        // The brightest pixel is the one containing the centre.
        let k = img
            .data
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap()
            .0;
        assert!(((k % 32) as f64 - x).abs() <= 0.5 && ((k / 32) as f64 - y).abs() <= 0.5);
    }
}

#[test]
fn spot_centroid_is_the_sub_pixel_centre() {
    for &(x, y, sigma) in &[
        (15.27, 16.61, 0.75f32),
        (15.5, 15.5, 0.75),
        (16.49, 15.01, 0.75),
        (15.9, 16.3, 0.6),
        (15.13, 15.77, 1.2),
    ] {
        let img = splat_particles(32, 32, &one_particle(x, y, sigma, 1000.0));
        let (mut m, mut mx, mut my) = (0.0f64, 0.0f64, 0.0f64);
        for r in 0..32 {
            for c in 0..32 {
                let v = img.get(c, r) as f64;
                m += v;
                mx += v * c as f64;
                my += v * r as f64;
            }
        }
        let (cx, cy) = (mx / m, my / m);
        assert!(
            (cx - x).abs() < 0.01 && (cy - y).abs() < 0.01,
            "σ {sigma}: centroid ({cx}, {cy}) for a particle at ({x}, {y})"
        );
    }
}

#[test]
fn spots_are_clipped_at_the_image_border_without_wrapping() {
    // Half a spot at the left edge, one beyond the top-left corner: only visible parts count.
    let img = splat_particles(16, 16, &one_particle(-0.5, 8.0, 0.75, 100.0));
    let total: f64 = img.data.iter().map(|&v| v as f64).sum();
    let full = 100.0 * 2.0 * std::f64::consts::PI * 0.75f64.powi(2);
    assert!(
        (total / full - 0.5).abs() < 1e-3,
        "{total} vs {}",
        full / 2.0
    );
    assert!(img.row(8)[15] == 0.0);
    let img = splat_particles(16, 16, &one_particle(-20.0, -20.0, 0.75, 100.0));
    assert!(img.data.iter().all(|&v| v == 0.0));
}

#[test]
fn same_seed_same_images_for_any_thread_count() {
    let s = ParticleSettings {
        noise: 4.0,
        background: 0.1,
        bits: 16,
        ..ParticleSettings::default()
    };
    let flow = Flow::rankine((100.0, 70.0), 40.0, 3.0);
    let render = |threads: usize, seed: u64| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| render_pair(211, 150, &s, &flow, seed))
    };
    let one = render(1, 42);
    let three = render(3, 42);
    assert_eq!(one, three);
    assert_eq!(one, render(1, 42));
    let other = render(2, 43);
    assert_ne!(one.0, other.0);
    // The two frames carry independent noise: a pixel-wise difference exists even where no
    // particle moves.
    assert_ne!(one.0, one.1);
}

#[test]
fn grey_values_are_whole_numbers_of_the_bit_depth() {
    for bits in [8u32, 16] {
        let s = ParticleSettings {
            bits,
            noise: 2.0,
            density: 0.1,
            ..ParticleSettings::default()
        };
        let (a, _) = render_pair(64, 64, &s, &Flow::Uniform { u: 0.3, v: 0.2 }, 1);
        let full = if bits == 8 { 255.0 } else { 65535.0 };
        assert!(a
            .data
            .iter()
            .all(|&v| v.fract() == 0.0 && (0.0..=full).contains(&v)));
        // Dense bright particles saturate at full scale.
        assert_eq!(a.min_max().1, full);
    }
}

#[test]
fn noise_and_background_have_the_requested_level() {
    let s = ParticleSettings {
        bits: 16,
        background: 0.5,
        noise: 20.0,
        peak_min: 0.0,
        peak_max: 0.0,
        ..ParticleSettings::default()
    };
    let (a, b) = render_pair(200, 200, &s, &Flow::Uniform { u: 0.0, v: 0.0 }, 5);
    for img in [&a, &b] {
        let n = img.data.len() as f64;
        let mean = img.data.iter().map(|&v| v as f64).sum::<f64>() / n;
        let var = img
            .data
            .iter()
            .map(|&v| (v as f64 - mean).powi(2))
            .sum::<f64>()
            / n;
        assert!((mean - 0.5 * 65535.0).abs() < 0.5, "mean {mean}");
        // Rounding adds 1/12 grey level² of variance.
        assert!(
            (var.sqrt() - (400.0f64 + 1.0 / 12.0).sqrt()).abs() < 0.3,
            "std {}",
            var.sqrt()
        );
    }
}

#[test]
fn integer_uniform_shift_moves_frame_a_exactly() {
    for bits in [8u32, 16] {
        let s = ParticleSettings {
            bits,
            ..ParticleSettings::default()
        };
        let (du, dv) = (3i64, -2i64);
        let (w, h) = (96usize, 80usize);
        let (a, b) = render_pair(
            w,
            h,
            &s,
            &Flow::Uniform {
                u: du as f64,
                v: dv as f64,
            },
            11,
        );
        let mut compared = 0;
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let (xb, yb) = (x + du, y + dv);
                if xb < 0 || yb < 0 || xb >= w as i64 || yb >= h as i64 {
                    continue;
                }
                assert_eq!(
                    b.get(xb as usize, yb as usize),
                    a.get(x as usize, y as usize),
                    "B({xb}, {yb}) ≠ A({x}, {y})"
                );
                compared += 1;
            }
        }
        assert_eq!(compared, (w - 3) * (h - 2));
        // Particles entering from the margin light B's inflow border (x < 3 and y ≥ h − 2).
        let inflow: f32 = (0..h).map(|y| b.row(y)[..3].iter().sum::<f32>()).sum();
        assert!(inflow > 0.0);
    }
}

#[test]
fn series_advects_and_leaves_a_growing_gap() {
    let s = ParticleSettings::default();
    let flow = Flow::Uniform { u: 2.0, v: 0.0 };
    let (w, h) = (120, 60);
    let margin = seeding_margin(w, h, &s, &flow);
    let mut series = render_series(w, h, &s, &flow, 3, 12).unwrap();
    let start: Vec<Particle> = series.particles().to_vec();
    let frames: Vec<_> = series.by_ref().collect();
    assert_eq!(frames.len(), 12);
    for (p0, p) in start.iter().zip(series.particles()) {
        assert!((p.x - (p0.x + 22.0)).abs() < 1e-9 && p.y == p0.y && p.sigma == p0.sigma);
    }
    // The first two frames are the pair of the same seed.
    let (a, b) = render_pair(w, h, &s, &flow, 3);
    assert_eq!((&a, &b), (&frames[0], &frames[1]));
    // No particle is injected: after k steps nothing lies left of −½ − margin + 2k, so the
    // columns further left than that minus the largest spot radius are black.
    let spot = s.max_spot_radius();
    for (k, f) in frames.iter().enumerate() {
        let leftmost = -0.5 - margin + 2.0 * k as f64;
        let black = (leftmost - spot - 1.0).floor();
        for x in 0..w {
            let column: f32 = (0..h).map(|y| f.get(x, y)).sum();
            if (x as f64) <= black {
                assert_eq!(column, 0.0, "frame {k}: column {x} should be empty");
            }
        }
    }
    // Frame 11: the gap is at least 22 − margin − spot − 1 columns wide, and what follows is lit.
    let last = &frames[11];
    let lit: f32 = (0..h).map(|y| last.row(y)[40..].iter().sum::<f32>()).sum();
    assert!(lit > 0.0);
    let first_column: f32 = (0..h).map(|y| last.get(0, y)).sum();
    assert_eq!(first_column, 0.0);
}

#[test]
fn series_in_a_rotation_follows_the_exact_map() {
    let flow = Flow::SolidRotation {
        cx: 50.0,
        cy: 40.0,
        angle_rad: 0.02,
    };
    let mut series = render_series(100, 80, &ParticleSettings::default(), &flow, 9, 6).unwrap();
    let start = series.particles().to_vec();
    for _ in series.by_ref() {}
    for (p0, p) in start.iter().zip(series.particles()) {
        let (x, y) = flow.advect(p0.x, p0.y, 5);
        assert!((p.x - x).abs() < 1e-9 && (p.y - y).abs() < 1e-9);
        let r0 = (p0.x - 50.0).hypot(p0.y - 40.0);
        assert!(((p.x - 50.0).hypot(p.y - 40.0) - r0).abs() < 1e-9);
    }
    // Cumulative exact field over 5 pairs = rotation by 0.1 rad about the centre.
    let grid = Grid::new(&GridSpec::square(16, 16), 100, 80).unwrap();
    let cum = exact_cumulative_field(&flow, &grid, 5);
    let (s, c) = 0.1f64.sin_cos();
    for k in 0..grid.len() {
        let (x, y) = (grid.x(k % grid.nx) - 50.0, grid.y(k / grid.nx) - 40.0);
        let (u, v) = (x * c + y * s - x, -x * s + y * c - y);
        assert!((cum.u[k] as f64 - u).abs() < 1e-4 && (cum.v[k] as f64 - v).abs() < 1e-4);
    }
}

#[test]
fn extreme_densities_work() {
    // Sparse: ρ = 0.001.
    let sparse = ParticleSettings {
        density: 0.001,
        ..ParticleSettings::default()
    };
    let (w, h) = (512, 512);
    let series = render_series(w, h, &sparse, &Flow::Uniform { u: 1.0, v: 1.0 }, 2, 1).unwrap();
    let inside = series
        .particles()
        .iter()
        .filter(|p| in_image(p, w, h))
        .count() as f64;
    assert!(
        (inside - 262.144).abs() < 5.0 * 262.144f64.sqrt(),
        "{inside}"
    );
    let (a, _) = render_pair(w, h, &sparse, &Flow::Uniform { u: 1.0, v: 1.0 }, 2);
    let lit = a.data.iter().filter(|&&v| v > 0.0).count();
    assert!(lit > 200 && lit < 262 * 81, "{lit} lit pixels");

    // Dense: ρ = 1, faint particles so that nothing saturates. The mean grey level is then
    // ρ · E[peak] · 2π · E[σ²] with σ = d / 4.
    let dense = ParticleSettings {
        density: 1.0,
        bits: 16,
        peak_min: 0.01,
        peak_max: 0.02,
        ..ParticleSettings::default()
    };
    let (a, b) = render_pair(128, 128, &dense, &Flow::Uniform { u: 0.5, v: -0.5 }, 4);
    let e_sigma2 = (3.0f64 * 3.0 + 0.5 * 0.5) / 16.0;
    let expected = 0.015 * 65535.0 * 2.0 * std::f64::consts::PI * e_sigma2;
    for img in [&a, &b] {
        assert!(img.min_max().1 < 65535.0);
        let mean = img.data.iter().map(|&v| v as f64).sum::<f64>() / img.data.len() as f64;
        assert!(
            (mean / expected - 1.0).abs() < 0.03,
            "mean {mean}, expected {expected}"
        );
    }
}

#[test]
fn rankine_vortex_values() {
    let (cx, cy, radius, smax) = (200.0, 150.0, 64.0, 5.0);
    let flow = Flow::rankine((cx, cy), radius, smax);
    for k in 0..16 {
        let phi = k as f64 * std::f64::consts::TAU / 16.0 + 0.1;
        for (r, expected) in [
            (radius, smax),
            (radius / 2.0, smax / 2.0),
            (radius / 8.0, smax / 8.0),
            (2.0 * radius, smax / 2.0),
            (5.0 * radius, smax / 5.0),
        ] {
            let (dx, dy) = (r * phi.cos(), r * phi.sin());
            let (u, v) = flow.displacement(cx + dx, cy + dy);
            assert!(
                (u.hypot(v) - expected).abs() < 1e-12,
                "r {r}: |d| = {}",
                u.hypot(v)
            );
            // Tangential, counter-clockwise on screen: cross product (screen frame) positive.
            assert!((u * dx + v * dy).abs() < 1e-9);
            assert!(dx * (-v) - (-dy) * u > 0.0);
        }
    }
    assert_eq!(flow.displacement(cx, cy), (0.0, 0.0));
}

#[test]
fn shear_zone_values() {
    let (c, w, vl, vr) = (2000.0, 300.0, 1.0, 6.0);
    for axis in [Axis::X, Axis::Y] {
        let flow = Flow::ShearZone {
            centre: c,
            width: w,
            v_left: vl,
            v_right: vr,
            axis,
        };
        let at = |s: f64| match axis {
            Axis::X => flow.displacement(s, 17.0),
            Axis::Y => flow.displacement(17.0, s),
        };
        let along = |d: (f64, f64)| match axis {
            Axis::X => {
                assert_eq!(d.0, 0.0);
                d.1
            }
            Axis::Y => {
                assert_eq!(d.1, 0.0);
                d.0
            }
        };
        assert!((along(at(c)) - (vl + vr) / 2.0).abs() < 1e-12);
        // 95 % of the change within centre ± width / 2.
        assert!((along(at(c - w / 2.0)) - (vl + 0.025 * (vr - vl))).abs() < 1e-9);
        assert!((along(at(c + w / 2.0)) - (vl + 0.975 * (vr - vl))).abs() < 1e-9);
        assert!((along(at(c - 10.0 * w)) - vl).abs() < 1e-12);
        assert!((along(at(c + 10.0 * w)) - vr).abs() < 1e-12);
        // The shear strain is a Gaussian whose integral across the zone is the change v_r − v_l.
        let strain = |s: f64| match axis {
            Axis::X => flow.shear_strain(s, 3.0),
            Axis::Y => flow.shear_strain(3.0, s),
        };
        let n = 20_000;
        let (a, b) = (c - 3.0 * w, c + 3.0 * w);
        let h = (b - a) / n as f64;
        let integral: f64 = (0..n).map(|i| strain(a + (i as f64 + 0.5) * h) * h).sum();
        assert!((integral - (vr - vl)).abs() < 1e-6, "{integral}");
        assert!(strain(c) > strain(c + 50.0) && strain(c) > strain(c - 50.0));
    }
}

#[test]
fn gradients_match_finite_differences() {
    let flows = [
        Flow::Uniform { u: 1.0, v: -2.0 },
        Flow::rankine((10.0, -5.0), 30.0, 4.0),
        Flow::rankine((10.0, -5.0), 30.0, -2.5),
        Flow::ShearZone {
            centre: 12.0,
            width: 40.0,
            v_left: -1.0,
            v_right: 3.0,
            axis: Axis::X,
        },
        Flow::ShearZone {
            centre: -4.0,
            width: 25.0,
            v_left: 2.0,
            v_right: 0.0,
            axis: Axis::Y,
        },
        Flow::SolidRotation {
            cx: 3.0,
            cy: 7.0,
            angle_rad: 0.3,
        },
    ];
    let points = [
        (0.0, 0.0),
        (15.0, -2.0),
        (50.0, 30.0),
        (-40.0, 9.0),
        (10.0, 20.0),
        (3.0, -70.0),
    ];
    let h = 1e-5;
    for flow in &flows {
        for &(x, y) in &points {
            let g = flow.gradient(x, y);
            let (uxp, vxp) = flow.displacement(x + h, y);
            let (uxm, vxm) = flow.displacement(x - h, y);
            let (uyp, vyp) = flow.displacement(x, y + h);
            let (uym, vym) = flow.displacement(x, y - h);
            let fd = [
                (uxp - uxm) / (2.0 * h),
                (uyp - uym) / (2.0 * h),
                (vxp - vxm) / (2.0 * h),
                (vyp - vym) / (2.0 * h),
            ];
            let an = [g.du_dx, g.du_dy, g.dv_dx, g.dv_dy];
            for (f, a) in fd.iter().zip(an) {
                assert!(
                    (f - a).abs() < 1e-7,
                    "{flow:?} at ({x}, {y}): fd {fd:?} analytic {an:?}"
                );
            }
        }
    }
}

#[test]
fn exact_field_samples_the_flow_at_vector_positions() {
    let flow = Flow::rankine((90.0, 60.0), 30.0, 5.0);
    let grid = Grid::new(&GridSpec::square(32, 16), 190, 130).unwrap();
    let field = exact_field(&flow, &grid);
    assert_eq!(field.len(), grid.len());
    assert_eq!(field.valid_count(), grid.len());
    for iy in 0..grid.ny {
        for ix in 0..grid.nx {
            let (u, v) = flow.displacement(grid.x(ix), grid.y(iy));
            let k = field.index(ix, iy);
            assert_eq!((field.u[k], field.v[k]), (u as f32, v as f32));
        }
    }
    assert!(field.provenance.settings.contains("rankine"));
}

#[test]
fn invalid_settings_are_errors_not_panics() {
    let flow = Flow::Uniform { u: 1.0, v: 0.0 };
    let bad_bits = ParticleSettings {
        bits: 12,
        ..ParticleSettings::default()
    };
    let e = try_render_pair(32, 32, &bad_bits, &flow, 0).unwrap_err();
    assert!(e.to_string().contains("bit depth 12"), "{e}");
    let no_particles = ParticleSettings {
        density: 0.0,
        ..ParticleSettings::default()
    };
    assert!(try_render_pair(32, 32, &no_particles, &flow, 0).is_err());
    assert!(try_render_pair(0, 32, &ParticleSettings::default(), &flow, 0).is_err());
    let bad_flow = Flow::rankine((0.0, 0.0), -1.0, 1.0);
    let e = try_render_pair(32, 32, &ParticleSettings::default(), &bad_flow, 0).unwrap_err();
    assert!(e.to_string().contains("radius"), "{e}");
}

#[test]
fn settings_and_flows_round_trip_through_toml() {
    let s = ParticleSettings {
        noise: 1.5,
        bits: 16,
        ..ParticleSettings::default()
    };
    let text = toml::to_string(&s).unwrap();
    assert_eq!(toml::from_str::<ParticleSettings>(&text).unwrap(), s);
    let partial: ParticleSettings = toml::from_str("density = 0.1").unwrap();
    assert_eq!(partial.diameter, 3.0);
    let flow = Flow::ShearZone {
        centre: 1.0,
        width: 2.0,
        v_left: 0.0,
        v_right: 5.0,
        axis: Axis::Y,
    };
    let text = toml::to_string(&flow).unwrap();
    assert_eq!(toml::from_str::<Flow>(&text).unwrap(), flow);
}
