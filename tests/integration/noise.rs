//! Grain-scale decorrelation: the jitter model of the synthetic generator, real sand texture
//! warped by a smooth field plus its grains' own motion (exact smooth truth), and the default
//! validation on a real sand series (docs/noise.md).

use crate::texture_common::{photo, quantised, smooth_field, warp};
use std::path::Path;
use tecpiv::accuracy::{compare, one_window_border};
use tecpiv::cli::advise::piv_settings;
use tecpiv::cli::{main_with_args, EXIT_OK};
use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::hart::HartCorrection;
use tecpiv::correlate::multipass::{self, MultipassSettings, Predictors};
use tecpiv::correlate::{CorrelationSettings, Engine};
use tecpiv::field::{Status, VectorField};
use tecpiv::image::Image;
use tecpiv::image_io::read_image;
use tecpiv::synth::{
    exact_field, render_pair, render_series, Flow, Jitter, JitterField, ParticleSettings,
};
use tecpiv::validate::{validate, Filter, ValidationSettings};

/// Passes 64 → 32 → 16 at 50 % (final window 16, step 8) with the defaults: the
/// correlation-based correction over 5 × 5 windows and the predictor denoising at one window,
/// both behind the noise gate (docs/noise.md).
fn passes() -> MultipassSettings {
    MultipassSettings::from_windows(&[64, 32, 16], 50.0, Predictors::Coarse).unwrap()
}

/// The same passes without either noise method.
fn without_noise_methods() -> MultipassSettings {
    MultipassSettings {
        hart: HartCorrection::Off,
        predictor_denoise: 0.0,
        ..passes()
    }
}

fn measure(a: &Image, b: &Image, settings: &MultipassSettings) -> VectorField {
    let corr = CorrelationSettings::default();
    multipass::run(&CpuEngine::new(), a, b, settings, &corr)
        .unwrap()
        .0
}

/// RMS error (px) against the smooth field over the vectors 24 px or more inside the frame
/// (the interior of benches/noise_compare.py); every one of them must be valid.
fn rms(field: &VectorField) -> f64 {
    let g = &field.grid;
    let (mut s2, mut n) = (0.0, 0usize);
    for iy in 0..g.ny {
        for ix in 0..g.nx {
            let (x, y) = field.position(ix, iy);
            let inside = x.min(y) >= 24.0
                && x <= (g.image_width - 25) as f64
                && y <= (g.image_height - 25) as f64;
            if !inside {
                continue;
            }
            let k = field.index(ix, iy);
            if field.status[k] != Status::Valid {
                return f64::INFINITY;
            }
            let (u, v) = smooth_field(x, y);
            s2 += (field.u[k] as f64 - u).powi(2) + (field.v[k] as f64 - v).powi(2);
            n += 1;
        }
    }
    (s2 / n as f64).sqrt()
}

/// The photo and its warp by the smooth field plus the grains' own motion.
fn warped_pair(jitter: Option<Jitter>, seed: u64) -> (Image, Image) {
    let a = photo();
    let field = jitter.map(|j| JitterField::new(&j, seed, 0));
    let b = warp(&a, smooth_field, field.as_ref());
    (a.clone(), quantised(a.width, a.height, &b))
}

#[test]
fn jittered_particles_move_by_the_flow_plus_a_correlated_field_of_the_asked_size() {
    let jitter = Jitter {
        sigma: 0.4,
        length: 2.5,
    };
    let settings = ParticleSettings {
        jitter: Some(jitter),
        ..ParticleSettings::default()
    };
    let flow = Flow::Uniform { u: 1.3, v: -0.7 };
    let mut series = render_series(256, 192, &settings, &flow, 4, 2).unwrap();
    series.next();
    let before = series.particles().to_vec();
    series.next();
    let after = series.particles();
    // Own motion = displacement − flow: zero mean, σ per component.
    let own: Vec<(f64, f64)> = before
        .iter()
        .zip(after)
        .map(|(p, q)| (q.x - p.x - 1.3, q.y - p.y + 0.7))
        .collect();
    let n = own.len() as f64;
    let (mu, mv) = own.iter().fold((0.0, 0.0), |s, o| (s.0 + o.0, s.1 + o.1));
    let var = own.iter().map(|o| o.0 * o.0 + o.1 * o.1).sum::<f64>() / (2.0 * n);
    assert!(
        (mu / n).abs() < 0.05 && (mv / n).abs() < 0.05,
        "mean {mu} {mv}"
    );
    assert!((var.sqrt() - 0.4).abs() < 0.06, "σ {}", var.sqrt());
    // Particles within ℓ / 2.5 of each other move almost together, those 4ℓ apart
    // independently: E[(a − b)²] = 2σ²(1 − ρ(r)), ρ(r) = exp(−r²/(2ℓ²)) is above 0.92 under
    // 1 px and below 10⁻³ at 10 px.
    let (mut near, mut far) = ((0.0, 0usize), (0.0, 0usize));
    for (i, p) in before.iter().enumerate() {
        for (j, q) in before.iter().enumerate().skip(i + 1) {
            let r = (p.x - q.x).hypot(p.y - q.y);
            let d = (own[i].0 - own[j].0).powi(2);
            if r < 1.0 {
                near = (near.0 + d, near.1 + 1);
            } else if (9.5..10.5).contains(&r) {
                far = (far.0 + d, far.1 + 1);
            }
        }
    }
    assert!(
        near.1 > 50 && far.1 > 1000,
        "{} near, {} far pairs",
        near.1,
        far.1
    );
    let (near, far) = (near.0 / near.1 as f64, far.0 / far.1 as f64);
    assert!(near < 0.15 * far, "near {near}, far {far}");
    assert!((far / (2.0 * 0.16) - 1.0).abs() < 0.2, "far {far}");
}

#[test]
fn jitter_in_synth_keeps_the_exact_field_and_records_the_setting() {
    let dir = tempfile::tempdir().unwrap();
    let run = |jitter: Option<&str>, out: &str| {
        let mut args = vec![
            "tecpiv", "synth", "--flow", "uniform", "--size", "96x64", "--seed", "3", "-o",
        ];
        let path = dir.path().join(out);
        let path_s = path.to_str().unwrap().to_string();
        args.push(&path_s);
        if let Some(j) = jitter {
            args.extend(["--jitter", j]);
        }
        let code = main_with_args(args.iter().map(|s| s.to_string()));
        assert_eq!(code, EXIT_OK);
        path
    };
    let plain = run(None, "plain");
    let jittered = run(Some("0.3,2"), "jittered");
    let read = |p: &Path, f: &str| std::fs::read(p.join(f)).unwrap();
    // The truth stays the flow's; the particles of frame B have moved on their own.
    assert!(read(&plain, "exact.csv") == read(&jittered, "exact.csv"));
    assert!(read(&plain, "frame_0001.tif") != read(&jittered, "frame_0001.tif"));
    let record = String::from_utf8(read(&jittered, "synth.toml")).unwrap();
    assert!(
        record.contains("sigma = 0.3") && record.contains("length = 2.0"),
        "{record}"
    );
    let bad = main_with_args(
        ["tecpiv", "synth", "--jitter", "0.3,-1", "-o"]
            .iter()
            .map(|s| s.to_string())
            .chain([dir.path().join("bad").to_str().unwrap().to_string()]),
    );
    assert_ne!(bad, EXIT_OK);
}

/// OpenPIV 0.26 windef's RMS error (px) on the same warp of the same photo, final window 16,
/// step 8 (passes 64 → 32 → 16 at 50 %, its defaults between passes), mean over two seeds of
/// the jitter field, measured with benches/noise_compare.py on the 2-core Xeon VM
/// (docs/noise.md). The bounds below are 0.8 × these; openpiv is not needed to run the test.
const WINDEF_RMS: [(f64, f64, f64); 4] = [
    (0.3, 2.0, 0.1242),
    (0.3, 4.0, 0.1933),
    (0.6, 2.0, 0.2586),
    (0.6, 4.0, 0.4137),
];

#[test]
fn real_texture_with_grain_jitter_beats_windef_by_a_fifth() {
    let settings = passes();
    for (sigma, length, windef) in WINDEF_RMS {
        let (a, b) = warped_pair(Some(Jitter { sigma, length }), 1);
        let error = rms(&measure(&a, &b, &settings));
        println!(
            "jitter {sigma} px, ℓ {length} px: {error:.4} px ({:.2} × windef's {windef})",
            error / windef
        );
        assert!(
            error <= 0.8 * windef,
            "σ {sigma}, ℓ {length}: {error} > 0.8 × {windef}"
        );
    }
}

#[test]
fn real_texture_without_jitter_is_no_worse_than_without_the_noise_methods() {
    let (a, b) = warped_pair(None, 0);
    let settings = passes();
    let error = rms(&measure(&a, &b, &settings));
    let plain = rms(&measure(&a, &b, &without_noise_methods()));
    println!("no jitter: {error:.4} px (without correction and denoising {plain:.4})");
    assert!(error <= plain, "{error} > {plain}");
    assert!(error <= 0.012, "{error}");
}

#[test]
fn clean_particles_stay_under_the_noise_gate_and_measure_as_without_the_methods() {
    // A clean shear and a uniform shift, final window 16. (A vortex of radius 70 px opens
    // the gate: docs/noise.md.)
    let flows = [
        Flow::ShearZone {
            centre: 150.3,
            width: 60.0,
            v_left: -1.2,
            v_right: 1.6,
            axis: tecpiv::synth::Axis::X,
        },
        Flow::Uniform { u: 2.35, v: -1.7 },
    ];
    for (i, flow) in flows.iter().enumerate() {
        let (a, b) = render_pair(304, 288, &ParticleSettings::default(), flow, 60 + i as u64);
        let gated = measure(&a, &b, &passes());
        let plain = measure(&a, &b, &without_noise_methods());
        assert_eq!(gated.u, plain.u, "{flow:?}");
        assert_eq!(gated.v, plain.v, "{flow:?}");
        assert_eq!(gated.status, plain.status, "{flow:?}");
        assert!(!gated.provenance.adapter.contains("correction"));
        // Forced on, the methods change the same field: the gate is what kept them off.
        let forced = measure(
            &a,
            &b,
            &MultipassSettings {
                noise_gate: 0.0,
                ..passes()
            },
        );
        assert_ne!(forced.u, plain.u, "{flow:?}");
        assert!(forced
            .provenance
            .adapter
            .contains("correlation-based correction (scatter"));
    }
}

/// RMS error (px) of a field against a flow's exact field, one window in from the edges.
fn error_of(field: &VectorField, flow: &Flow) -> f64 {
    compare(
        field,
        &exact_field(flow, &field.grid),
        one_window_border(field),
    )
    .rms
}

#[test]
fn small_curved_vortices_stay_under_the_noise_gate_and_measure_as_without_the_methods() {
    // Clean Rankine vortices whose kink, sampled at the final window's first grid, reads as
    // scatter above the gate (0.06–0.09 px at 32-px steps): that scatter falls from the
    // coarser window's, so the gate stays shut. Forced on, the methods made the first of
    // them worse than a single pass (docs/noise.md).
    let cases = [
        (256, 256, (128.0, 128.0), 96.0, 4.0, 17, vec![64, 32]),
        (256, 256, (128.0, 128.0), 50.0, 3.0, 7, vec![64, 32, 16]),
        (304, 288, (152.0, 144.0), 70.0, 5.0, 61, vec![64, 32, 16]),
    ];
    for (w, h, centre, radius, speed, seed, windows) in cases {
        let flow = Flow::rankine(centre, radius, speed);
        let (a, b) = render_pair(w, h, &ParticleSettings::default(), &flow, seed);
        let gated_settings =
            MultipassSettings::from_windows(&windows, 50.0, Predictors::Coarse).unwrap();
        let gated = measure(&a, &b, &gated_settings);
        let plain = measure(
            &a,
            &b,
            &MultipassSettings {
                hart: HartCorrection::Off,
                predictor_denoise: 0.0,
                ..gated_settings.clone()
            },
        );
        assert_eq!(gated.u, plain.u, "radius {radius}");
        assert_eq!(gated.v, plain.v, "radius {radius}");
        assert!(!gated.provenance.adapter.contains("correction"));
        let last = *windows.last().unwrap();
        let grid = tecpiv::grid::Grid::new(
            &tecpiv::grid::GridSpec::square(last, last / 2),
            a.width,
            a.height,
        )
        .unwrap();
        let single = CpuEngine::new()
            .correlate(&a, &b, &grid, &CorrelationSettings::default())
            .unwrap();
        let (e_multi, e_single) = (error_of(&gated, &flow), error_of(&single, &flow));
        let forced = measure(
            &a,
            &b,
            &MultipassSettings {
                noise_gate: 0.0,
                ..gated_settings
            },
        );
        println!(
            "radius {radius} px in {w}×{h}: multi-pass {e_multi:.4} px, single pass {e_single:.4} \
             px, methods forced on {:.4} px",
            error_of(&forced, &flow)
        );
        assert!(
            e_multi < e_single,
            "radius {radius}: {e_multi} ≥ {e_single}"
        );
    }
}

#[test]
fn tecpiv_piv_and_the_project_file_run_the_noise_methods_by_default() {
    let expect = |m: &MultipassSettings, what: &str| {
        assert_eq!(m.hart, HartCorrection::Wide, "{what}");
        assert_eq!(m.predictor_denoise, 1.0, "{what}");
        assert_eq!(m.noise_gate, multipass::DEFAULT_NOISE_GATE, "{what}");
    };
    expect(&MultipassSettings::default(), "library");
    let cli = piv_settings(&["--passes".into(), "64,32,16".into()]).unwrap();
    expect(&cli.multipass.unwrap(), "tecpiv piv");
    let project = tecpiv::project::Project::parse(
        "[images]\nlist = [\"a\", \"b\"]\n[piv]\npasses = [64, 32, 16]\n",
        Path::new("/data/project.toml"),
    )
    .unwrap();
    expect(&project.settings.multipass.unwrap(), "project file");
    let off = piv_settings(&[
        "--passes".into(),
        "64,32,16".into(),
        "--hart".into(),
        "off".into(),
        "--predictor-denoise".into(),
        "0".into(),
    ])
    .unwrap()
    .multipass
    .unwrap();
    assert_eq!(
        (off.hart, off.predictor_denoise),
        (HartCorrection::Off, 0.0)
    );
}

#[test]
fn jittered_texture_passes_the_gate_and_its_provenance_says_so() {
    let (a, b) = warped_pair(
        Some(Jitter {
            sigma: 0.3,
            length: 2.0,
        }),
        2,
    );
    let field = measure(&a, &b, &passes());
    let note = "correlation-based correction (scatter ";
    let adapter = &field.provenance.adapter;
    let noise: f64 = adapter[adapter.find(note).expect(adapter) + note.len()..]
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(noise > 2.0 * multipass::DEFAULT_NOISE_GATE, "{adapter}");
}

fn sand_series() -> Vec<Image> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/sand_series");
    (0..6)
        .map(|i| read_image(&dir.join(format!("Fuerteventura_00000{i}.jpeg"))).unwrap())
        .collect()
}

fn median_validation() -> ValidationSettings {
    ValidationSettings {
        filters: vec![Filter::median_default()],
    }
}

#[test]
fn the_default_validation_keeps_real_sand_and_catches_planted_outliers() {
    let frames = sand_series();
    let settings = passes();
    let (mut rejected, mut total) = (0, 0);
    for (i, pair) in frames.windows(2).enumerate() {
        let field = measure(&pair[0], &pair[1], &settings);
        let mut checked = field.clone();
        let report = validate(&mut checked, &median_validation()).unwrap();
        let r = report.valid_before - report.valid_after;
        println!("pair {i}: {report}");
        rejected += r;
        total += report.valid_before;
        // Planted outliers: every 37th valid vector moved by 2–6 px in a varying direction.
        let mut planted = field.clone();
        let mut marks = vec![];
        for k in (11..planted.len()).step_by(37) {
            if planted.status[k] != Status::Valid {
                continue;
            }
            let angle = k as f32 * 2.4;
            let size = 2.0 + 4.0 * ((k * 7919) % 100) as f32 / 100.0;
            planted.u[k] += size * angle.cos();
            planted.v[k] += size * angle.sin();
            marks.push(k);
        }
        validate(&mut planted, &median_validation()).unwrap();
        let missed: Vec<usize> = marks
            .iter()
            .copied()
            .filter(|&k| planted.status[k] == Status::Valid)
            .collect();
        assert!(
            missed.is_empty(),
            "pair {i}: planted outliers kept: {missed:?}"
        );
    }
    let rate = rejected as f64 / total as f64;
    println!("real sand, 5 pairs: {:.2} % rejected", 100.0 * rate);
    assert!(rate <= 0.05, "{rate}");
}
