//! The CPU correlation engine against truths it did not produce: the naive direct correlation,
//! exact synthetic flows, and statistics of sub-pixel estimates.

use tecpiv::accuracy::{compare, one_window_border};
use tecpiv::correlate::cpu::{correlation_plane, linear_correlation_plane, CpuEngine};
use tecpiv::correlate::reference::{
    direct_correlation, direct_linear_correlation, ReferenceEngine,
};
use tecpiv::correlate::{CorrelationSettings, Engine, SubPixel};
use tecpiv::field::Status;
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::image::Image;
use tecpiv::synth::{exact_field, render_pair, Flow, ParticleSettings};

/// A small deterministic generator, independent of the crate's own.
fn lcg(seed: &mut u64) -> f32 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 40) as f32) / (1u64 << 24) as f32
}

/// Three pairs of windows of random grey levels for each of a few sizes, odd and uneven ones
/// included: (nx, ny, a, b).
fn random_window_pairs(mut seed: u64) -> Vec<(usize, usize, Vec<f32>, Vec<f32>)> {
    let mut pairs = Vec::new();
    for &(nx, ny) in &[(16usize, 16usize), (32, 16), (8, 24), (17, 12)] {
        for _ in 0..3 {
            let a: Vec<f32> = (0..nx * ny).map(|_| 255.0 * lcg(&mut seed)).collect();
            let b: Vec<f32> = (0..nx * ny).map(|_| 255.0 * lcg(&mut seed)).collect();
            pairs.push((nx, ny, a, b));
        }
    }
    pairs
}

/// The largest difference between an FFT plane and its direct sum, relative to the sum's peak.
fn relative_difference(fft: &[f32], direct: &[f64]) -> f64 {
    let scale = direct.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    fft.iter()
        .zip(direct)
        .map(|(&f, &d)| (f as f64 - d).abs() / scale)
        .fold(0.0, f64::max)
}

fn settings(subpixel: SubPixel) -> CorrelationSettings {
    CorrelationSettings {
        subpixel,
        ..CorrelationSettings::default()
    }
}

#[test]
fn fft_plane_equals_direct_correlation_on_random_windows() {
    for (nx, ny, a, b) in random_window_pairs(42) {
        let fft = correlation_plane(&a, &b, nx, ny);
        let direct = direct_correlation(&a, &b, nx, ny);
        let worst = relative_difference(&fft, &direct);
        assert!(worst < 1e-4, "{nx}×{ny}: relative difference {worst}");
        let argmax = |v: &[f64]| (0..v.len()).max_by(|&i, &j| v[i].total_cmp(&v[j])).unwrap();
        let fft64: Vec<f64> = fft.iter().map(|&v| v as f64).collect();
        assert_eq!(argmax(&fft64), argmax(&direct), "{nx}×{ny}: peaks differ");
    }
}

#[test]
fn fft_engine_equals_reference_engine_on_a_synthetic_pair() {
    let flow = Flow::Uniform { u: 2.37, v: -1.61 };
    let (a, b) = render_pair(112, 96, &ParticleSettings::default(), &flow, 3);
    for subpixel in [SubPixel::Gauss3, SubPixel::Gauss2d] {
        let grid = Grid::new(&GridSpec::square(16, 16), a.width, a.height).unwrap();
        let s = settings(subpixel);
        let fast = CpuEngine::new().correlate(&a, &b, &grid, &s).unwrap();
        let slow = ReferenceEngine.correlate(&a, &b, &grid, &s).unwrap();
        assert_eq!(fast.status, slow.status);
        for k in 0..fast.len() {
            assert!(
                (fast.u[k] - slow.u[k]).abs() < 1e-3,
                "u[{k}]: {} vs {}",
                fast.u[k],
                slow.u[k]
            );
            assert!(
                (fast.v[k] - slow.v[k]).abs() < 1e-3,
                "v[{k}]: {} vs {}",
                fast.v[k],
                slow.v[k]
            );
            assert!((fast.snr[k] - slow.snr[k]).abs() < 1e-3 * slow.snr[k]);
        }
    }
}

/// Bias and RMS of a uniform shift over a 512² pair at w = 32, s = 16.
fn uniform_error(
    u: f64,
    v: f64,
    settings: &CorrelationSettings,
    seed: u64,
) -> (f64, f64, f64, f64) {
    let flow = Flow::Uniform { u, v };
    let (a, b) = render_pair(512, 512, &ParticleSettings::default(), &flow, seed);
    let grid = Grid::new(&GridSpec::square(32, 16), a.width, a.height).unwrap();
    let field = tecpiv::correlate::run(&CpuEngine::new(), &a, &b, &grid, settings).unwrap();
    let e = compare(&field, &exact_field(&flow, &grid), 0);
    assert_eq!(e.invalid, 0);
    (e.mean_u, e.mean_v, e.rms_u, e.rms_v)
}

/// |bias| ≤ 0.02 px and RMS ≤ 0.05 px for every case, with both Gaussian sub-pixel fits.
fn assert_uniform_accuracy(cases: &[(f64, f64)], window_offset: bool) {
    let mut bad = vec![];
    for (i, &(u, v)) in cases.iter().enumerate() {
        for subpixel in [SubPixel::Gauss3, SubPixel::Gauss2d] {
            let s = CorrelationSettings {
                window_offset,
                ..settings(subpixel)
            };
            let (bu, bv, ru, rv) = uniform_error(u, v, &s, 100 + i as u64);
            println!("u={u} v={v} {subpixel:?} offset={window_offset}: bias {bu:+.4} {bv:+.4}, rms {ru:.4} {rv:.4}");
            if !(bu.abs() <= 0.02 && bv.abs() <= 0.02 && ru <= 0.05 && rv <= 0.05) {
                bad.push((u, v, subpixel, bu, bv, ru, rv));
            }
        }
    }
    assert!(bad.is_empty(), "outside |bias| ≤ 0.02, RMS ≤ 0.05: {bad:?}");
}

#[test]
fn small_non_integer_shifts_are_unbiased_and_precise_in_one_pass() {
    assert_uniform_accuracy(
        &[(2.37, -1.61), (0.23, -0.41), (-0.37, 0.18), (-0.08, 0.46)],
        false,
    );
}

#[test]
fn shifts_up_to_a_quarter_window_are_precise_with_window_offset() {
    // A single pass loses up to 40 % of the particle pairs at d ≈ w/4 (RMS ≈ 0.09 px here);
    // the offset pass follows the particles and recovers the small-shift precision.
    assert_uniform_accuracy(
        &[(7.6, -6.3), (-5.45, 3.7), (2.37, -1.61), (0.23, -0.41)],
        true,
    );
}

#[test]
fn shifted_windows_match_the_reference_engine() {
    let flow = Flow::Uniform { u: 5.3, v: -3.8 };
    let (a, b) = render_pair(96, 96, &ParticleSettings::default(), &flow, 21);
    let grid = Grid::new(&GridSpec::square(16, 16), a.width, a.height).unwrap();
    let s = CorrelationSettings::default();
    let first = CpuEngine::new().correlate(&a, &b, &grid, &s).unwrap();
    let offsets = tecpiv::correlate::offset::integer_offsets(&first);
    assert!(offsets.iter().any(|o| o[0] != 0 && o[1] != 0));
    let fast = CpuEngine::new()
        .correlate_shifted(&a, &b, &grid, &s, &offsets)
        .unwrap();
    let slow = ReferenceEngine
        .correlate_shifted(&a, &b, &grid, &s, &offsets)
        .unwrap();
    assert_eq!(fast.status, slow.status);
    for k in 0..fast.len() {
        assert!((fast.u[k] - slow.u[k]).abs() < 1e-3 && (fast.v[k] - slow.v[k]).abs() < 1e-3);
    }
    let bad = vec![[40, 0]; grid.len()];
    assert!(CpuEngine::new()
        .correlate_shifted(&a, &b, &grid, &s, &bad)
        .is_err());
}

#[test]
fn no_peak_locking_in_the_fractional_displacements() {
    // Forty shifts whose fractional parts sweep [0, 1): a locked estimator piles them up near
    // integers. The histogram of measured fractional parts must stay flat.
    const BINS: usize = 10;
    let mut hist = [0usize; BINS];
    let mut total = 0;
    for k in 0..40 {
        let u = 1.0 + k as f64 / 40.0 + 0.0125;
        let v = -0.5 - 0.9 * k as f64 / 40.0;
        let flow = Flow::Uniform { u, v };
        let (a, b) = render_pair(256, 256, &ParticleSettings::default(), &flow, 500 + k);
        let grid = Grid::new(&GridSpec::square(32, 16), a.width, a.height).unwrap();
        let field = CpuEngine::new()
            .correlate(&a, &b, &grid, &CorrelationSettings::default())
            .unwrap();
        for &m in &field.u {
            let frac = (m as f64).rem_euclid(1.0);
            hist[((frac * BINS as f64) as usize).min(BINS - 1)] += 1;
            total += 1;
        }
    }
    let expected = total as f64 / BINS as f64;
    println!("fractional-part histogram {hist:?}, expected {expected} per bin");
    for (i, &h) in hist.iter().enumerate() {
        assert!(
            (h as f64) > 0.75 * expected && (h as f64) < 1.25 * expected,
            "bin {i}: {h} of {expected}"
        );
    }
}

/// Error of one CPU pass (w = 32, s = 16) on a `size`² pair of `flow` against the exact field,
/// one window from the edges.
fn single_pass_error(flow: &Flow, size: usize, seed: u64) -> tecpiv::accuracy::ErrorStats {
    let (a, b) = render_pair(size, size, &ParticleSettings::default(), flow, seed);
    let grid = Grid::new(&GridSpec::square(32, 16), a.width, a.height).unwrap();
    let field = CpuEngine::new()
        .correlate(&a, &b, &grid, &CorrelationSettings::default())
        .unwrap();
    compare(&field, &exact_field(flow, &grid), one_window_border(&field))
}

#[test]
fn rankine_vortex_error_is_bounded() {
    // DESIGN §5 scaled by 1/4: 1024², radius 256, maximum displacement 5 px.
    let flow = Flow::rankine((512.0, 512.0), 256.0, 5.0);
    let e = single_pass_error(&flow, 1024, 11);
    println!("Rankine 1024², w=32 s=16: {e}");
    assert!(e.count > 3000);
    assert!(e.rms < 0.1, "{e}");
    assert!(e.mean_u.abs() < 0.02 && e.mean_v.abs() < 0.02, "{e}");
}

#[test]
fn shear_zone_error_is_bounded() {
    // A 128 px wide zone with V_r = 5 px: w = 32 smooths the erf profile a little.
    let flow = Flow::ShearZone {
        centre: 256.0,
        width: 128.0,
        v_left: 0.0,
        v_right: 5.0,
        axis: Default::default(),
    };
    let e = single_pass_error(&flow, 512, 12);
    println!("shear zone 512², width 128, w=32 s=16: {e}");
    assert!(e.rms < 0.1, "{e}");
}

#[test]
fn blank_and_half_blank_frames_are_flagged_not_nan() {
    let blank = Image::from_vec(128, 128, vec![17.0; 128 * 128]).unwrap();
    let grid = Grid::new(&GridSpec::square(32, 16), 128, 128).unwrap();
    let field = CpuEngine::new()
        .correlate(&blank, &blank, &grid, &CorrelationSettings::default())
        .unwrap();
    assert!(field.status.iter().all(|&s| s == Status::NoCorrelation));
    assert!(field.snr.iter().all(|v| v.is_finite()));

    // Left half textured, right half blank: only windows entirely on the right are flagged.
    let (a, b) = render_pair(
        128,
        128,
        &ParticleSettings::default(),
        &Flow::Uniform { u: 1.2, v: 0.4 },
        9,
    );
    let cut = |img: &Image| {
        let mut img = img.clone();
        for y in 0..128 {
            for x in 64..128 {
                img.data[y * 128 + x] = 0.0;
            }
        }
        img
    };
    let field = CpuEngine::new()
        .correlate(&cut(&a), &cut(&b), &grid, &CorrelationSettings::default())
        .unwrap();
    for k in 0..field.len() {
        let (c0, _) = grid.window_origin(k);
        let expect_blank = c0 >= 64;
        assert_eq!(
            field.status[k] == Status::NoCorrelation,
            expect_blank,
            "window {k} at column {c0}"
        );
    }
}

#[test]
fn mismatched_frames_are_an_error() {
    let a = Image::zeros(64, 64);
    let b = Image::zeros(64, 48);
    let grid = Grid::new(&GridSpec::square(32, 16), 64, 64).unwrap();
    let e = CpuEngine::new()
        .correlate(&a, &b, &grid, &CorrelationSettings::default())
        .unwrap_err();
    assert!(e.to_string().contains("64×48"), "{e}");
}

#[test]
fn thread_count_does_not_change_results() {
    let flow = Flow::Uniform { u: 0.8, v: 1.9 };
    let (a, b) = render_pair(160, 128, &ParticleSettings::default(), &flow, 5);
    let grid = Grid::new(&GridSpec::square(32, 8), a.width, a.height).unwrap();
    let s = CorrelationSettings::default();
    let one = CpuEngine::with_threads(1)
        .correlate(&a, &b, &grid, &s)
        .unwrap();
    let two = CpuEngine::with_threads(2)
        .correlate(&a, &b, &grid, &s)
        .unwrap();
    assert_eq!(one.u, two.u);
    assert_eq!(one.v, two.v);
}

#[test]
fn linear_fft_plane_equals_direct_linear_correlation_on_random_windows() {
    for (nx, ny, a, b) in random_window_pairs(7) {
        let fft = linear_correlation_plane(&a, &b, nx, ny);
        let direct = direct_linear_correlation(&a, &b, nx, ny);
        assert_eq!(
            fft.len(),
            4 * nx * ny,
            "{nx}×{ny}: plane of twice the window"
        );
        let worst = relative_difference(&fft, &direct);
        assert!(worst < 1e-4, "{nx}×{ny}: relative difference {worst}");
        // No wrap-around: the linear plane differs from the circular one.
        let scale = direct.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let circular = direct_correlation(&a, &b, nx, ny);
        assert!((circular[1] - direct[1]).abs() > 1e-3 * scale);
    }
}

#[test]
fn linear_fft_engine_equals_linear_reference_engine() {
    let flow = Flow::Uniform { u: 3.41, v: -1.73 };
    let (a, b) = render_pair(112, 96, &ParticleSettings::default(), &flow, 5);
    let grid = Grid::new(&GridSpec::square(16, 16), a.width, a.height).unwrap();
    for subpixel in [SubPixel::Gauss3, SubPixel::Gauss2d] {
        let s = CorrelationSettings {
            linear: true,
            ..settings(subpixel)
        };
        let fast = CpuEngine::new().correlate(&a, &b, &grid, &s).unwrap();
        let slow = ReferenceEngine.correlate(&a, &b, &grid, &s).unwrap();
        assert_eq!(fast.status, slow.status);
        for k in 0..fast.len() {
            assert!(
                (fast.u[k] - slow.u[k]).abs() < 1e-3 && (fast.v[k] - slow.v[k]).abs() < 1e-3,
                "{subpixel:?} window {k}: ({}, {}) vs ({}, {})",
                fast.u[k],
                fast.v[k],
                slow.u[k],
                slow.v[k]
            );
            assert!((fast.snr[k] - slow.snr[k]).abs() < 1e-3 * slow.snr[k]);
        }
    }
}

/// Largest |bias| and RMS per component of one pass on a uniform shift over a 512² pair.
fn uniform_error_at(u: f64, v: f64, window: usize, settings: &CorrelationSettings) -> (f64, f64) {
    let flow = Flow::Uniform { u, v };
    let (a, b) = render_pair(512, 512, &ParticleSettings::default(), &flow, 77);
    let grid = Grid::new(&GridSpec::square(window, window / 2), a.width, a.height).unwrap();
    let field = CpuEngine::new().correlate(&a, &b, &grid, settings).unwrap();
    let e = compare(&field, &exact_field(&flow, &grid), 0);
    assert_eq!(e.invalid, 0);
    (e.mean_u.abs().max(e.mean_v.abs()), e.rms_u.max(e.rms_v))
}

#[test]
fn linear_correlation_recovers_non_integer_shifts_different_in_u_and_v() {
    let linear = CorrelationSettings {
        linear: true,
        ..CorrelationSettings::default()
    };
    for &(u, v) in &[(2.63, -1.37), (-0.41, 0.18)] {
        let (bias, rms) = uniform_error_at(u, v, 32, &linear);
        println!("linear w=32 u={u} v={v}: |bias| {bias:.4}, RMS {rms:.4} px");
        assert!(bias <= 0.02 && rms <= 0.05, "u={u} v={v}: {bias} {rms}");
    }
    // Beyond half a window in u: outside the circular plane, inside the linear one.
    let (u, v) = (35.3, -6.6);
    let (bias, rms) = uniform_error_at(u, v, 64, &linear);
    let (_, circular_rms) = uniform_error_at(u, v, 64, &CorrelationSettings::default());
    println!("w=64 u={u} v={v}: linear |bias| {bias:.4}, RMS {rms:.4} px; circular RMS {circular_rms:.2} px");
    assert!(bias <= 0.05 && rms <= 0.1, "linear: {bias} {rms}");
    assert!(
        circular_rms > 5.0,
        "circular correlation cannot see {u} px in 64"
    );
}

/// The correlation plane of a window and its exact circular shift by (sx, sy): frame A's
/// auto-correlation read at k − s through its Fourier series, by a naive DFT (f64) of a random
/// texture blurred over three pixels (a narrow, non-Gaussian peak, like a real texture's).
fn shifted_autocorrelation(n: usize, (sx, sy): (f64, f64), seed: u64) -> Vec<f64> {
    use std::f64::consts::TAU;
    let mut s = seed;
    let noise: Vec<f64> = (0..n * n).map(|_| lcg(&mut s) as f64).collect();
    let at = |x: usize, y: usize| noise[(y % n) * n + x % n];
    let img: Vec<f64> = (0..n * n)
        .map(|i| {
            let (x, y) = (i % n + n, i / n + n);
            at(x, y)
                + 0.5 * (at(x + 1, y) + at(x - 1, y) + at(x, y + 1) + at(x, y - 1))
                + 0.3 * at(x + 1, y + 1)
        })
        .collect();
    let mean = img.iter().sum::<f64>() / (n * n) as f64;
    // |Â(ω)|² per frequency.
    let mut power = vec![0.0; n * n];
    for (f, p) in power.iter_mut().enumerate() {
        let (fx, fy) = ((f % n) as f64, (f / n) as f64);
        let (mut re, mut im) = (0.0, 0.0);
        for (i, v) in img.iter().enumerate() {
            let ph = -TAU * (fx * (i % n) as f64 + fy * (i / n) as f64) / n as f64;
            re += (v - mean) * ph.cos();
            im += (v - mean) * ph.sin();
        }
        *p = re * re + im * im;
    }
    // Signed frequency of index f, the Nyquist term split evenly (a real interpolant).
    let freq = |f: usize| {
        if 2 * f > n {
            f as f64 - n as f64
        } else {
            f as f64
        }
    };
    (0..n * n)
        .map(|k| {
            let (kx, ky) = (freq(k % n), freq(k / n));
            let mut c = 0.0;
            for (f, p) in power.iter().enumerate() {
                let (fx, fy) = (freq(f % n), freq(f / n));
                c += p * (TAU * (fx * (kx - sx) + fy * (ky - sy)) / n as f64).cos();
            }
            c
        })
        .collect()
}

#[test]
fn the_smoothed_fit_is_not_locked_on_a_narrow_non_gaussian_peak() {
    use tecpiv::kernels_cpu::peak_fit::{gauss3, smoothed_peak, SMOOTH_N, SMOOTH_RADIUS};
    let n = 16;
    let (mut worst_smooth, mut worst_gauss3) = (0.0f64, 0.0f64);
    for (i, &s) in [(0.12, -0.31), (0.27, 0.41), (-0.45, 0.05), (0.38, -0.18)]
        .iter()
        .enumerate()
    {
        let c = shifted_autocorrelation(n, s, 77 + i as u64);
        let r = SMOOTH_RADIUS as i64;
        let at = |dx: i64, dy: i64| {
            c[((dy + n as i64) as usize % n) * n + (dx + n as i64) as usize % n] as f32
        };
        let mut wide = [[0.0f32; SMOOTH_N]; SMOOTH_N];
        let mut nb = [[0.0f32; 3]; 3];
        for j in 0..SMOOTH_N as i64 {
            for i in 0..SMOOTH_N as i64 {
                wide[j as usize][i as usize] = at(i - r, j - r);
            }
        }
        for j in 0..3i64 {
            for i in 0..3i64 {
                nb[j as usize][i as usize] = at(i - 1, j - 1);
            }
        }
        let (gx, gy) = gauss3(&nb);
        let (hx, hy) = smoothed_peak(&wide, (gx, gy)).unwrap();
        let err = |x: f32, y: f32| (x as f64 - s.0).abs().max((y as f64 - s.1).abs());
        println!("shift {s:?}: smoothed ({hx:.4}, {hy:.4}), gauss3 ({gx:.4}, {gy:.4})");
        worst_smooth = worst_smooth.max(err(hx, hy));
        worst_gauss3 = worst_gauss3.max(err(gx, gy));
    }
    println!("worst error: smoothed {worst_smooth:.4} px, gauss3 {worst_gauss3:.4} px");
    // The three-point fit of this peak is drawn to whole pixels by hundredths of a pixel.
    assert!(worst_gauss3 > 0.03, "{worst_gauss3}");
    assert!(worst_smooth < 0.005, "{worst_smooth}");
}
