//! The temporal background of a series (`[enhance] temporal_background`): a static bright
//! pattern with sharp edges (a reflection, stripes, a shadow) over moving synthetic particles
//! is removed before correlation; the saved background equals a naive per-pixel min, mean and
//! median computed here; a rerun reuses it and a grown series recomputes it; bad input is a
//! clear error before any pair is correlated.

use crate::bin::{command, succeed};
use crate::fixtures;
use std::path::{Path, PathBuf};
use tecpiv::batch::background::{Origin, BACKGROUND_NAME};
use tecpiv::batch::{self, BatchOptions, BatchReport};
use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::image::Image;
use tecpiv::image_io::{read_image, write_image, write_tiff_f32, BitDepth};
use tecpiv::output::read_field;
use tecpiv::project::Project;
use tecpiv::synth::{render_series, Flow, ParticleSettings};

const SIZE: usize = 256;
const FRAMES: usize = 12;
/// Displacement per frame (px): non-integer, different in x and y, larger than a particle so
/// that a pixel is covered by particles in few of the frames.
const U: f64 = 2.35;
const V: f64 = -1.6;
const FULL: f32 = 65535.0;

/// The static scene: a dim model, a strong reflection with sharp edges, a band of hard-edged
/// stripes and a dark shadow, in 16-bit grey levels.
fn pattern(x: usize, y: usize) -> f32 {
    let (xf, yf) = (x as f32, y as f32);
    let mut v = 0.08 * FULL;
    if (70..150).contains(&x) && (40..200).contains(&y) {
        v += 0.30 * FULL;
    }
    if y >= 150 && ((xf + 0.5 * yf) / 6.5).floor() as i64 % 2 == 0 {
        v += 0.12 * FULL;
    }
    if (xf - 190.0).powi(2) + (yf - 90.0).powi(2) < 40.0f32.powi(2) {
        v -= 0.07 * FULL;
    }
    v
}

fn particles() -> ParticleSettings {
    ParticleSettings {
        peak_min: 0.25,
        peak_max: 0.45,
        noise: 150.0,
        bits: 16,
        ..ParticleSettings::default()
    }
}

/// `n` frames of `size` in `dir/frames/f<i>.tif` (16-bit), the pattern added when asked; the
/// frames as written (read back).
fn write_series(dir: &Path, size: usize, n: usize, with_pattern: bool) -> Vec<Image> {
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let flow = Flow::Uniform { u: U, v: V };
    render_series(size, size, &particles(), &flow, 11, n)
        .unwrap()
        .enumerate()
        .map(|(i, mut img)| {
            if with_pattern {
                for y in 0..size {
                    for x in 0..size {
                        img.data[y * size + x] += pattern(x, y);
                    }
                }
            }
            let p = frames.join(format!("f{i:03}.tif"));
            write_image(&p, &img, BitDepth::U16).unwrap();
            read_image(&p).unwrap()
        })
        .collect()
}

/// A project over `dir/frames/*.tif` with the `[enhance]` lines given, results in `dir/out`.
fn project(dir: &Path, name: &str, out: &str, enhance: &str) -> PathBuf {
    let path = dir.join(format!("{name}.toml"));
    let text = format!(
        "[images]\nglob = \"frames/*.tif\"\n[enhance]\n{enhance}\n[piv]\nwindow = 32\n\
         step = 16\n[output]\ndirectory = \"{out}\"\n"
    );
    std::fs::write(&path, text).unwrap();
    path
}

fn run(project: &Path) -> tecpiv::Result<BatchReport> {
    let project = Project::load(project)?;
    batch::run(&project, &CpuEngine::new(), BatchOptions::default())
}

fn pair_files(out: &Path) -> Vec<PathBuf> {
    fixtures::files_with_extension(&out.join("pairs"), "nc")
}

/// RMS error (px) against the exact displacement over every pair and the fraction of vectors
/// with no measurement (NaN), vectors at least 48 px from the edges (the synthetic series
/// seeds no particle behind its inflow edges, so a gap grows there by one step per frame).
fn rms_error(out: &Path) -> (f64, f64) {
    let (mut sum, mut n, mut lost) = (0.0, 0usize, 0usize);
    for file in pair_files(out) {
        let f = read_field(&file).unwrap();
        let g = &f.grid;
        for iy in 0..g.ny {
            for ix in 0..g.nx {
                let (x, y) = (g.x(ix), g.y(iy));
                let inside = |c: f64| (48.0..=(SIZE as f64 - 48.0)).contains(&c);
                if !(inside(x) && inside(y)) {
                    continue;
                }
                let k = iy * g.nx + ix;
                let (du, dv) = (f.u[k] as f64 - U, f.v[k] as f64 - V);
                n += 1;
                if du.is_finite() && dv.is_finite() {
                    sum += du * du + dv * dv;
                } else {
                    lost += 1;
                }
            }
        }
    }
    assert!(n > 1000, "{n} vectors compared");
    (
        (sum / (n - lost).max(1) as f64).sqrt(),
        lost as f64 / n as f64,
    )
}

#[test]
fn a_static_pattern_is_removed_by_the_temporal_background() {
    // The same particles without the pattern: the correlation's own error on this series.
    let clean_dir = tempfile::tempdir().unwrap();
    write_series(clean_dir.path(), SIZE, FRAMES, false);
    run(&project(clean_dir.path(), "clean", "out", "")).unwrap();
    let clean = rms_error(&clean_dir.path().join("out"));

    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_series(d, SIZE, FRAMES, true);
    let exact = Image::from_vec(
        SIZE,
        SIZE,
        (0..SIZE * SIZE)
            .map(|i| pattern(i % SIZE, i / SIZE))
            .collect(),
    )
    .unwrap();
    write_tiff_f32(&d.join("scene.tif"), &exact, None).unwrap();
    let mut rms = Vec::new();
    for (name, enhance) in [
        ("none", ""),
        ("min", "temporal_background = \"min\""),
        ("mean", "temporal_background = \"mean\""),
        ("median", "temporal_background = \"median\""),
        ("given", "temporal_background = \"scene.tif\""),
    ] {
        let report = run(&project(d, name, name, enhance)).unwrap();
        assert_eq!(report.computed.len(), FRAMES - 1, "{name}");
        assert_eq!(report.background.is_some(), name != "none", "{name}");
        rms.push((name, rms_error(&d.join(name))));
    }
    println!("RMS error (px), fraction of vectors lost: clean {clean:?}, {rms:?}");
    let of = |n: &str| rms.iter().find(|(m, _)| *m == n).unwrap().1;
    // Measured: 0.0606 px on the series without the pattern; with it 1.61 px and 18 % of the
    // vectors lost without a background, 0.0606 (min), 0.0625 (mean), 0.0604 (median) and
    // 0.0606 px (the exact scene given). Subtraction leaves the particles and their noise as
    // they were; the mean keeps faint ghosts of the particles of twelve frames (+3 %), so the
    // bound is 10 % over the series without the pattern.
    for mode in ["min", "mean", "median", "given"] {
        let (e, lost) = of(mode);
        assert!(
            e <= 1.1 * clean.0 && lost == 0.0,
            "{mode}: {e} px, {lost} lost, against {} px without the pattern",
            clean.0
        );
    }
    // Without it the edges of the pattern lock windows at zero displacement.
    let (e, lost) = of("none");
    assert!(
        e > 0.5 && lost > 0.05,
        "without a background: {e} px, {lost} lost"
    );
}

/// A naive per-pixel background of `frames`: numpy's min, mean and median.
fn naive(frames: &[&Image], mode: &str) -> Vec<f32> {
    let n = frames[0].data.len();
    (0..n)
        .map(|p| {
            let mut v: Vec<f64> = frames.iter().map(|f| f.data[p] as f64).collect();
            v.sort_by(f64::total_cmp);
            let k = v.len();
            match mode {
                "min" => v[0] as f32,
                "mean" => (v.iter().sum::<f64>() / k as f64) as f32,
                _ if k % 2 == 1 => v[k / 2] as f32,
                _ => ((v[k / 2 - 1] + v[k / 2]) / 2.0) as f32,
            }
        })
        .collect()
}

#[test]
fn the_saved_background_is_the_naive_min_mean_and_median() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let frames = write_series(d, SIZE, FRAMES, true);
    let all: Vec<&Image> = frames.iter().collect();
    let odd: Vec<&Image> = frames.iter().skip(1).step_by(2).collect();
    // 256 × 256 frames are 256 KiB as f32: 2 MiB leaves room for 3 in flight and 5 kept, an
    // even subsample of the 12 frames (i · 11/4 rounded).
    let sub: Vec<&Image> = [0, 3, 6, 8, 11].iter().map(|&i| &frames[i]).collect();
    for (name, enhance, used, expected) in [
        (
            "min",
            "temporal_background = \"min\"",
            12,
            naive(&all, "min"),
        ),
        (
            "mean",
            "temporal_background = \"mean\"",
            12,
            naive(&all, "mean"),
        ),
        (
            "median",
            "temporal_background = \"median\"",
            12,
            naive(&all, "median"),
        ),
        (
            "odd",
            "temporal_background = \"median\"\ntemporal_frames = \"1:12:2\"",
            6,
            naive(&odd, "median"),
        ),
        (
            "sub",
            "temporal_background = \"median\"\ntemporal_memory_mib = 2",
            5,
            naive(&sub, "median"),
        ),
    ] {
        let report = run(&project(d, name, name, enhance)).unwrap();
        let bg = report.background.unwrap();
        assert_eq!(bg.frames.len(), used, "{name}: {}", bg.line());
        let saved = read_image(&d.join(name).join(BACKGROUND_NAME)).unwrap();
        assert_eq!((saved.width, saved.height), (SIZE, SIZE));
        let worst = saved
            .data
            .iter()
            .zip(&expected)
            .map(|(a, b)| (a - b).abs() / b.abs().max(1.0))
            .fold(0.0f32, f32::max);
        assert!(worst <= 1e-6, "{name}: relative difference {worst}");
        if name == "sub" {
            assert_eq!(bg.frames, vec![0, 3, 6, 8, 11]);
            assert!(
                bg.line().contains("subsample of the 12 frames"),
                "{}",
                bg.line()
            );
        }
    }
    // Not even three frames of a median fit 1 MiB: refused before any pair, nothing written.
    let err = run(&project(
        d,
        "tiny",
        "tiny",
        "temporal_background = \"median\"\ntemporal_memory_mib = 1",
    ))
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("enhance.temporal_memory_mib = 1 MiB") && err.contains("needs 2 MiB"),
        "{err}"
    );
    assert!(pair_files(&d.join("tiny")).is_empty());
    assert!(!d.join("tiny").join(BACKGROUND_NAME).exists());
}

fn modified(path: &Path) -> std::time::SystemTime {
    std::fs::metadata(path).unwrap().modified().unwrap()
}

#[test]
fn a_rerun_reuses_the_background_and_a_grown_series_recomputes_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_series(d, 96, 7, true);
    // The seventh frame arrives later.
    let late = d.join("late.tif");
    std::fs::rename(d.join("frames/f006.tif"), &late).unwrap();
    let proj = project(d, "p", "out", "temporal_background = \"median\"");
    let first = run(&proj).unwrap().background.unwrap();
    assert!(
        matches!(&first.origin, Origin::Computed { reason } if reason == "no saved background"),
        "{:?}",
        first.origin
    );
    let bg = d.join("out").join(BACKGROUND_NAME);
    let stamp = modified(&bg);
    let pairs = pair_files(&d.join("out"));
    let field = read_field(&pairs[0]).unwrap();
    let settings = &field.provenance.settings;
    assert!(
        settings.contains("temporal_background = \"median\"")
            && settings.contains(&format!("temporal_background_used = \"{}", bg.display()))
            && settings.contains(&format!("sha256:{}", first.sha256)),
        "{settings}"
    );

    // One pair to redo: the background is reused, as the log says.
    std::fs::remove_file(&pairs[2]).unwrap();
    std::thread::sleep(std::time::Duration::from_millis(20));
    let out = succeed(
        command()
            .args(["run", "--backend", "cpu", "--threads", "1", "-q"])
            .arg(&proj),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&format!("temporal background: reusing {}", bg.display()))
            && stderr.contains("same frames, files and settings"),
        "{stderr}"
    );
    assert_eq!(modified(&bg), stamp);

    // The series grew by a frame: computed again over seven frames.
    std::fs::rename(&late, d.join("frames/f006.tif")).unwrap();
    let again = run(&proj).unwrap();
    assert_eq!(again.computed.len(), 1);
    let bg_report = again.background.unwrap();
    assert!(
        matches!(&bg_report.origin, Origin::Computed { reason } if reason.contains("frames changed")),
        "{:?}",
        bg_report.origin
    );
    assert_eq!(bg_report.frames.len(), 7);
    assert_ne!(bg_report.sha256, first.sha256);
}

#[test]
fn a_background_of_another_size_is_an_error_before_any_pair() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_series(d, 64, 3, false);
    write_tiff_f32(&d.join("bg.tif"), &Image::zeros(100, 80), None).unwrap();
    let err = run(&project(d, "p", "out", "temporal_background = \"bg.tif\""))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("bg.tif") && err.contains("100×80") && err.contains("64×64"),
        "{err}"
    );
    assert!(err.contains("f000.tif"), "{err}");
    assert!(pair_files(&d.join("out")).is_empty());
    // A file that is not there is named too.
    let err = run(&project(
        d,
        "q",
        "out_q",
        "temporal_background = \"nothere.tif\"",
    ))
    .unwrap_err()
    .to_string();
    assert!(err.contains("nothere.tif"), "{err}");
}

#[test]
fn bad_keys_are_errors_naming_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_series(d, 64, 3, false);
    let err = |enhance: &str| {
        Project::load(&project(d, "p", "out", enhance))
            .unwrap_err()
            .to_string()
    };
    // Each bad `[enhance]` text and what its error must say.
    let cases: [(&str, &[&str]); 6] = [
        (
            "temporal_background = \"medain\"",
            &[
                "key `enhance.temporal_background`",
                "'medain'",
                "min, mean, median",
            ],
        ),
        (
            "temporal_background = \"min\"\ntemporal_frames = \"0:9\"",
            &["key `enhance.temporal_frames`", "frames 0:3"],
        ),
        (
            "temporal_background = \"min\"\ntemporal_frames = \"2:1\"",
            &["enhance.temporal_frames"],
        ),
        (
            "temporal_frames = \"0:2\"",
            &["key `enhance.temporal_frames`", "only used with"],
        ),
        (
            "temporal_background = \"mean\"\ntemporal_memory_mib = 0",
            &["enhance.temporal_memory_mib"],
        ),
        (
            "temporal_background_used = \"x\"",
            &["temporal_background_used"],
        ),
    ];
    for (enhance, says) in cases {
        let e = err(enhance);
        for s in says {
            assert!(e.contains(s), "{enhance}: {e}");
        }
    }
}
