//! Bad input answered at once: each case runs the binary and checks the exit code, that the
//! message names the file or option and what is wrong, and that nothing was written under the
//! final output name.

use crate::board_common;
use crate::cli::{data, stderr};
use crate::fixtures::names;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use tecpiv::calibration::homography::Homography;
use tecpiv::calibration::models::Model;
use tecpiv::field::Status;

/// The binary, without a display session (as on a cluster node or in CI).
fn tecpiv(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tecpiv"))
        .args(args)
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .expect("run tecpiv")
}

/// `tecpiv piv A B -o OUT --backend BACKEND EXTRA…`
fn piv(backend: &str, a: &str, b: &str, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["piv", a, b, "-o", s(out), "--backend", backend];
    args.extend_from_slice(extra);
    tecpiv(&args)
}

/// Exit code 2 and a message holding every one of `words`.
fn assert_refused(out: &Output, words: &[&str]) {
    let text = stderr(out);
    assert_eq!(out.status.code(), Some(2), "{text}");
    for w in words {
        assert!(text.contains(w), "'{w}' missing from: {text}");
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Item 1: a window too small to hold a peak is refused; with the smallest accepted window no
/// valid vector claims more than half a window.
#[test]
fn tiny_windows_are_refused_and_small_ones_never_claim_the_impossible() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (data("B001_1.tif"), data("B001_2.tif"));
    for w in ["1", "3"] {
        let out_nc = dir.path().join(format!("w{w}.nc"));
        let out = piv("cpu", &a, &b, &out_nc, &["--window", w]);
        assert_refused(&out, &[&format!("window {w}×{w} px"), "smallest of 4 px"]);
    }
    assert!(names(dir.path()).is_empty());
    for w in [4usize, 8, 12] {
        let nc = dir.path().join(format!("w{w}.nc"));
        let ws = w.to_string();
        let out = piv(
            "cpu",
            &a,
            &b,
            &nc,
            &["--window", &ws, "--step", &ws, "--no-window-offset"],
        );
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        let field = tecpiv::output::read_field(&nc).unwrap();
        let half = w as f32 / 2.0;
        for k in 0..field.len() {
            if field.status[k] == Status::Valid {
                assert!(
                    field.u[k].abs() <= half && field.v[k].abs() <= half,
                    "window {w}: vector {k} ({}, {}) valid",
                    field.u[k],
                    field.v[k]
                );
            }
        }
    }
}

/// Item 2: counts and sizes have upper bounds, checked before any work or output.
#[test]
fn counts_and_sizes_have_bounds() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (data("B001_1.tif"), data("B001_2.tif"));
    let nc = dir.path().join("x.nc");
    let out = piv("auto", &a, &b, &nc, &["--threads", "10000"]);
    assert_refused(&out, &["--threads 10000", "at most"]);
    let out = piv("auto", &a, &b, &nc, &["--threads", "0"]);
    assert_refused(&out, &["--threads 0", "at least one"]);
    let started = std::time::Instant::now();
    let out = piv("cpu", &a, &b, &nc, &["--background", "100000,10"]);
    assert_refused(&out, &["background window 100000 px", "largest"]);
    assert!(started.elapsed().as_secs_f64() < 5.0);
    let synth = dir.path().join("synth");
    let out = tecpiv(&["synth", "--size", "100000x100000", "-o", s(&synth)]);
    assert_refused(&out, &["--size 100000x100000", "Gpixel"]);
    assert!(!synth.exists());
    assert!(names(dir.path()).is_empty());
}

/// Item 3: the output is checked before any frame is read: a missing directory, a directory,
/// or an input frame as the output.
#[test]
fn unwritable_outputs_are_refused_before_the_frames_are_read() {
    let dir = tempfile::tempdir().unwrap();
    // The frames do not exist: the output's error comes first.
    let missing = dir.path().join("missing.tif");
    let nodir = dir.path().join("nodir/x.nc");
    let out = piv("cpu", s(&missing), s(&missing), &nodir, &[]);
    assert_refused(&out, &["nodir", "does not exist"]);
    let folder = dir.path().join("out.nc");
    std::fs::create_dir(&folder).unwrap();
    let out = piv("cpu", s(&missing), s(&missing), &folder, &[]);
    assert_refused(&out, &["out.nc", "is a directory"]);
    std::fs::remove_dir(&folder).unwrap();
    // An input frame as the output is never overwritten.
    let frame = dir.path().join("A.tif");
    std::fs::copy(data("B001_1.tif"), &frame).unwrap();
    let before = std::fs::read(&frame).unwrap();
    let out = piv(
        "cpu",
        s(&frame),
        &data("B001_2.tif"),
        &frame,
        &["--format", "csv"],
    );
    assert_refused(&out, &["A.tif", "is the input"]);
    assert_eq!(std::fs::read(&frame).unwrap(), before);
    assert_eq!(names(dir.path()), ["A.tif"]);
}

/// A calibration of the synthetic board (homography) whose image-to-world map is all zeros.
fn singular_calibration(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let view = Homography([1.2, 0.1, 60.0, 0.05, -1.2, 250.0, 2e-4, -1e-4, 1.0]);
    let good = dir.join("good.toml");
    let mut cal = board_common::board_calibration(&good, &view, 420, 310);
    board_common::write_board_frames(dir, &cal, &|w, _| w, 2, 7);
    match &mut cal.model {
        Model::Homography { image_to_world, .. } => image_to_world.0 = [0.0; 9],
        other => panic!("expected a homography, got {other:?}"),
    }
    let bad = dir.join("singular.toml");
    cal.save(&bad).unwrap();
    (
        bad,
        dir.join("frames/f000.tif"),
        dir.join("frames/f001.tif"),
    )
}

/// Item 4: a calibration whose maps are singular is refused by `piv --calib` and `rectify`.
#[test]
fn singular_calibrations_are_refused_when_loaded() {
    let dir = tempfile::tempdir().unwrap();
    let (bad, a, b) = singular_calibration(dir.path());
    let out_dir = dir.path().join("out");
    std::fs::create_dir(&out_dir).unwrap();
    let nc = out_dir.join("x.nc");
    let out = piv("cpu", s(&a), s(&b), &nc, &["--calib", s(&bad)]);
    assert_refused(&out, &["singular.toml", "image-to-world map", "singular"]);
    let out = tecpiv(&["rectify", "--calib", s(&bad), s(&a), "-o", s(&out_dir)]);
    assert_refused(&out, &["singular.toml", "image-to-world map"]);
    assert!(names(&out_dir).is_empty());
}

/// Item 6: a killed run's temporary is removed by the next write of the same output.
#[test]
fn a_killed_runs_temporary_is_removed_by_the_next_run() {
    let dir = tempfile::tempdir().unwrap();
    let dead = (4_000_000u32..).find(|p| !Path::new(&format!("/proc/{p}")).exists());
    let stale = dir.path().join(format!(".x.csv.{}.0.tmp", dead.unwrap()));
    std::fs::write(&stale, b"half a field").unwrap();
    let csv = dir.path().join("x.csv");
    let out = piv("cpu", &data("B001_1.tif"), &data("B001_2.tif"), &csv, &[]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(names(dir.path()), ["x.csv", "x.csv.json"]);
}

/// Item 6: figures are PNG and say so; a profile that misses the field fails.
#[test]
fn figures_need_png_names_and_profiles_need_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let nc = dir.path().join("f.nc");
    let out = piv(
        "cpu",
        &data("B001_1.tif"),
        &data("B001_2.tif"),
        &nc,
        &["--window", "64"],
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let jpg = dir.path().join("x.jpg");
    let out = tecpiv(&["render", s(&nc), "-o", s(&jpg)]);
    assert_refused(&out, &["x.jpg", "PNG"]);
    let png = dir.path().join("p.png");
    let out = tecpiv(&[
        "profile",
        s(&nc),
        "--from",
        "5000,5000",
        "--to",
        "6000,5200",
        "-o",
        s(&png),
    ]);
    assert_refused(
        &out,
        &["profile from 5000,5000 to 6000,5200", "no sample falls"],
    );
    assert_eq!(names(dir.path()), ["f.nc"]);
}

/// Item 6: a multi-page TIFF is refused instead of read as its first page.
#[test]
fn multi_page_tiffs_are_refused() {
    use tiff::encoder::{colortype, TiffEncoder};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pages.tif");
    {
        let file = std::fs::File::create(&path).unwrap();
        let mut enc = TiffEncoder::new(std::io::BufWriter::new(file)).unwrap();
        let page: Vec<u8> = (0..64 * 48).map(|i| (i % 251) as u8).collect();
        for _ in 0..3 {
            enc.write_image::<colortype::Gray8>(64, 48, &page).unwrap();
        }
    }
    let out_csv = dir.path().join("x.csv");
    let out = piv("cpu", s(&path), s(&path), &out_csv, &["--window", "16"]);
    assert_refused(&out, &["pages.tif", "3 pages"]);
    assert_eq!(names(dir.path()), ["pages.tif"]);
}

/// Item 7: commands that never use a GPU do not probe one, and no graphics-loader noise
/// reaches the terminal.
#[test]
fn no_graphics_loader_noise() {
    let dir = tempfile::tempdir().unwrap();
    let synth = dir.path().join("s");
    let out = tecpiv(&[
        "synth",
        "--size",
        "96x64",
        "--window",
        "32",
        "--step",
        "16",
        "-o",
        s(&synth),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let a = synth.join("frame_0000.tif");
    let b = synth.join("frame_0001.tif");
    let csv = dir.path().join("x.csv");
    for backend in ["cpu", "auto"] {
        let out = piv(backend, s(&a), s(&b), &csv, &["--window", "32"]);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        assert!(
            !stderr(&out).contains("XDG_RUNTIME_DIR"),
            "{}",
            stderr(&out)
        );
    }
    assert!(!stderr(&out).contains("XDG_RUNTIME_DIR"));
}

/// Item 8: a run that rejects many vectors says so with the likely cause.
#[test]
fn a_high_rejection_rate_is_reported_with_its_cause() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("x.csv");
    // Sparse particles in small windows: most windows hold no particle pair.
    for (density, window, warns) in [("0.002", "16", true), ("0.028", "64", false)] {
        let synth = dir.path().join(format!("s{density}"));
        let out = tecpiv(&[
            "synth",
            "--flow",
            "uniform",
            "--u",
            "1.3",
            "--v",
            "-0.7",
            "--density",
            density,
            "--size",
            "256x192",
            "-o",
            s(&synth),
        ]);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        let (a, b) = (synth.join("frame_0000.tif"), synth.join("frame_0001.tif"));
        let out = piv("cpu", s(&a), s(&b), &csv, &["--window", window]);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        let text = stderr(&out);
        let warned = text.contains("% of the vectors are not valid")
            && text.contains("particles too sparse")
            && text.contains("16×16 px window");
        assert_eq!(warned, warns, "density {density}, window {window}: {text}");
    }
}

/// Item 5: lossless-JPEG data damaged inside intact tiles is caught where the drift it causes
/// leaves the data's bit depth; the import then fails naming the file and writes nothing.
#[test]
fn damaged_lossless_jpeg_data_is_refused() {
    let original = std::fs::read(data("karman_rggb12_lj92.dng")).unwrap();
    // Tiles start with SOI (FF D8); flips land well inside their entropy-coded data.
    let starts: Vec<usize> = (0..original.len() - 1)
        .filter(|&i| original[i] == 0xFF && original[i + 1] == 0xD8)
        .collect();
    assert!(starts.len() >= 4, "{} tiles", starts.len());
    let dir = tempfile::tempdir().unwrap();
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = |n: usize| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % n as u64) as usize
    };
    let (mut caught, cases) = (0, 32);
    let mut example = None;
    for case in 0..cases {
        let mut bytes = original.clone();
        for _ in 0..3 {
            let t = next(starts.len() - 1);
            let (lo, hi) = (starts[t] + 1000, starts[t + 1] - 1000);
            bytes[lo + next(hi - lo)] ^= 1 << next(8);
        }
        let path = dir.path().join(format!("damaged{case}.dng"));
        std::fs::write(&path, &bytes).unwrap();
        match tecpiv::image_io::read_image(&path) {
            Err(e) => {
                assert!(e.to_string().contains(&format!("damaged{case}.dng")), "{e}");
                caught += 1;
                example.get_or_insert(path);
            }
            Ok(_) => std::fs::remove_file(&path).unwrap(),
        }
    }
    println!("damaged lossless-JPEG data: {caught} of {cases} caught");
    assert!(caught * 2 >= cases, "{caught} of {cases} caught");
    let bad = example.unwrap();
    let out_dir = dir.path().join("imported");
    let out = tecpiv(&["import", s(&bad), "-o", s(&out_dir)]);
    let text = stderr(&out);
    assert_ne!(out.status.code(), Some(0), "{text}");
    assert!(
        text.contains(bad.file_name().unwrap().to_str().unwrap()) && text.contains("corrupt"),
        "{text}"
    );
    assert!(!text.contains("panicked"), "{text}");
    assert!(!out_dir.exists() || names(&out_dir).is_empty());
}

/// Item 6: a batch whose every pair fails stops with the reason of the first, not with the
/// series' "run the batch first".
#[test]
fn a_batch_where_every_pair_fails_says_why() {
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    for k in 0..3 {
        std::fs::write(frames.join(format!("f{k}.tif")), b"not an image").unwrap();
    }
    let project = dir.path().join("project.toml");
    std::fs::write(&project, include_str!("../../src/project/template.toml")).unwrap();
    let out = tecpiv(&["run", s(&project), "--backend", "cpu", "--quiet"]);
    assert_refused(&out, &["every one of the 2 pairs failed", "f0.tif"]);
    assert!(
        !stderr(&out).contains("run the batch first"),
        "{}",
        stderr(&out)
    );
    assert!(!dir.path().join("results/series.nc").exists());
}

/// Item 6: a truncated field file, a calibration that is not TOML, a window larger than the
/// frame and `--threads 0` are each refused with the file or option named, and write nothing.
#[test]
fn truncated_fields_garbage_calibrations_and_oversized_windows_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (data("B001_1.tif"), data("B001_2.tif"));
    let field = dir.path().join("f.nc");
    assert_eq!(piv("cpu", &a, &b, &field, &[]).status.code(), Some(0));
    let bytes = std::fs::read(&field).unwrap();
    let trunc = dir.path().join("trunc.nc");
    std::fs::write(&trunc, &bytes[..bytes.len() / 3]).unwrap();
    let fig = dir.path().join("fig.png");
    let out = tecpiv(&["render", s(&trunc), "-o", s(&fig)]);
    assert_refused(&out, &["trunc.nc", "truncated"]);
    assert!(!fig.exists());

    let garbage = dir.path().join("garbage.toml");
    std::fs::write(&garbage, "model = [[[\nfoo = 3\n").unwrap();
    let nc = dir.path().join("g.nc");
    let out = piv("cpu", &a, &b, &nc, &["--calib", s(&garbage)]);
    assert_refused(&out, &["garbage.toml", "line "]);

    let out = piv("cpu", &a, &b, &nc, &["--window", "1024"]);
    assert_refused(
        &out,
        &[
            "window 1024×1024",
            "larger than the 512×512 image",
            "B001_1.tif",
        ],
    );
    let out = piv("cpu", &a, &b, &nc, &["--threads", "0"]);
    assert_refused(&out, &["--threads 0"]);
    assert!(!nc.exists());
    let mut left = names(dir.path());
    left.sort();
    assert_eq!(left, ["f.nc", "garbage.toml", "trunc.nc"].map(String::from));
}

/// Item 6: a CSV never appears without its sidecar: when the sidecar cannot be written, the
/// CSV is not written either.
#[test]
fn no_csv_without_its_sidecar() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("x.csv");
    std::fs::create_dir(dir.path().join("x.csv.json")).unwrap();
    let out = piv("cpu", &data("B001_1.tif"), &data("B001_2.tif"), &csv, &[]);
    assert_refused(&out, &["x.csv.json"]);
    assert_eq!(names(dir.path()), ["x.csv.json"]);
}

/// Item 6: a JPEG of full length whose structure is damaged is corrupt, one cut short is
/// truncated; neither writes anything.
#[test]
fn damaged_jpegs_are_named_corrupt_and_cut_ones_truncated() {
    let dir = tempfile::tempdir().unwrap();
    let photo = std::fs::read(data("Fuerteventura_000000.jpeg")).unwrap();
    // The first segment after SOI claims a length of 1, which no segment can have.
    let mut damaged = photo.clone();
    assert_eq!(damaged[2], 0xFF);
    damaged[4..6].copy_from_slice(&[0, 1]);
    let (bad, cut) = (dir.path().join("bad.jpeg"), dir.path().join("cut.jpeg"));
    std::fs::write(&bad, &damaged).unwrap();
    std::fs::write(&cut, &photo[..photo.len() / 2]).unwrap();
    let png = dir.path().join("out.png");
    let out = tecpiv(&["pre", s(&bad), "--pre", "invert", "-o", s(&png)]);
    assert_refused(&out, &["bad.jpeg", "corrupt JPEG"]);
    assert!(!stderr(&out).contains("truncated"), "{}", stderr(&out));
    let out = tecpiv(&["pre", s(&cut), "--pre", "invert", "-o", s(&png)]);
    assert_refused(&out, &["cut.jpeg", "truncated JPEG"]);
    assert!(!png.exists());
}
