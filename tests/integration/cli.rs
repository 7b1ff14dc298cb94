//! The `tecpiv` binary end to end: the demo, a real pair, and bad input that must fail clearly
//! without leaving output behind.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use tecpiv::correlate::reference::ReferenceEngine;
use tecpiv::correlate::{CorrelationSettings, Engine};
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::image_io::read_image;

pub fn tecpiv(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tecpiv"))
        .args(args)
        .output()
        .expect("run tecpiv")
}

pub(crate) fn data(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
        .display()
        .to_string()
}

fn temp_dir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

pub(crate) fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Nothing but `keep` may be left in `dir` (no partial output, no temporary files).
fn assert_only(dir: &Path, keep: &[&str]) {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !keep.contains(&n.as_str()))
        .collect();
    names.sort();
    assert!(names.is_empty(), "unexpected files left: {names:?}");
}

#[test]
fn demo_reports_a_small_error_against_the_exact_field() {
    let dir = temp_dir();
    let out_dir = dir.path().join("demo");
    let out = tecpiv(&["demo", "-o", out_dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    let rms: f64 = text
        .split("RMS error ")
        .nth(1)
        .and_then(|t| t.split_whitespace().next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("no RMS in {text}"));
    assert!(rms < 0.1, "demo RMS {rms}");
    for f in [
        "frame_a.tif",
        "frame_b.tif",
        "field.nc",
        "field.csv",
        "exact.csv",
    ] {
        assert!(out_dir.join(f).is_file(), "{f} missing");
    }
}

#[test]
fn a_real_pair_through_the_command_line_matches_the_direct_correlation() {
    let dir = temp_dir();
    let csv = dir.path().join("b001.csv");
    let (a, b) = (data("B001_1.tif"), data("B001_2.tif"));
    let out = tecpiv(&[
        "piv",
        &a,
        &b,
        "-o",
        csv.to_str().unwrap(),
        "--window",
        "32",
        "--step",
        "32",
        "--no-window-offset",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));

    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[..7],
        &["x", "y", "u", "v", "status", "snr", "peak_ratio"]
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();

    let (ia, ib) = (
        read_image(Path::new(&a)).unwrap(),
        read_image(Path::new(&b)).unwrap(),
    );
    let grid = Grid::new(&GridSpec::square(32, 32), ia.width, ia.height).unwrap();
    let truth = ReferenceEngine
        .correlate(&ia, &ib, &grid, &CorrelationSettings::default())
        .unwrap();
    assert_eq!(rows.len(), grid.len());
    for (k, row) in rows.iter().enumerate() {
        let (ix, iy) = (k % grid.nx, k / grid.nx);
        assert_eq!(
            (row[0], row[1]),
            (grid.x(ix), grid.y(iy)),
            "row {k}: x varies fastest"
        );
        assert!(
            (row[2] - truth.u[k] as f64).abs() < 1e-3,
            "u[{k}] {} vs {}",
            row[2],
            truth.u[k]
        );
        assert!(
            (row[3] - truth.v[k] as f64).abs() < 1e-3,
            "v[{k}] {} vs {}",
            row[3],
            truth.v[k]
        );
        assert_eq!(row[4] as u8, truth.status[k].code());
    }
    // The case-B vortex moves particles by a few pixels: most vectors are valid and non-zero.
    assert!(truth.valid_count() > grid.len() * 9 / 10);
}

fn assert_fails_cleanly(args: &[&str], dir: &Path, expect_in_message: &[&str], keep: &[&str]) {
    let out = tecpiv(args);
    let msg = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {msg}");
    for m in expect_in_message {
        assert!(msg.contains(m), "{args:?}: message {msg:?} lacks {m:?}");
    }
    assert!(!msg.contains("panicked"), "{msg}");
    assert_only(dir, keep);
}

#[test]
fn bad_input_fails_with_the_file_named_and_no_output() {
    let dir = temp_dir();
    let d = dir.path();
    let p = |n: &str| -> PathBuf { d.join(n) };
    let good = std::fs::read(data("B001_1.tif")).unwrap();
    std::fs::write(p("truncated.tif"), &good[..good.len() / 2]).unwrap();
    // The header's pointer to the first directory points past the end of the file.
    let mut corrupt = good.clone();
    corrupt[4..8].iter_mut().for_each(|b| *b = 0x7F);
    std::fs::write(p("corrupt.tif"), &corrupt).unwrap();
    std::fs::write(p("notes.txt"), "not an image at all\n").unwrap();
    let inputs = ["truncated.tif", "corrupt.tif", "notes.txt"];
    let out = p("out.nc");
    let out = out.to_str().unwrap();
    let b = data("B001_2.tif");

    for bad in inputs {
        let path = p(bad);
        assert_fails_cleanly(
            &["piv", path.to_str().unwrap(), &b, "-o", out],
            d,
            &[bad],
            &inputs,
        );
    }
    assert_fails_cleanly(
        &[
            "piv",
            &data("B001_1.tif"),
            &data("Fuerteventura_000000.jpeg"),
            "-o",
            out,
        ],
        d,
        &["B001_1.tif", "Fuerteventura_000000.jpeg"],
        &inputs,
    );
    assert_fails_cleanly(
        &[
            "piv",
            &data("B001_1.tif"),
            &b,
            "-o",
            out,
            "--window",
            "1024",
        ],
        d,
        &["larger than", "512×512"],
        &inputs,
    );
    assert_fails_cleanly(
        &["piv", &data("B001_1.tif"), &b, "-o", out, "--no-such-flag"],
        d,
        &["--no-such-flag"],
        &inputs,
    );
    assert_fails_cleanly(
        &[
            "piv",
            &data("B001_1.tif"),
            &b,
            "-o",
            &p("out.xyz").display().to_string(),
        ],
        d,
        &["out.xyz"],
        &inputs,
    );
}

#[test]
fn blank_frames_give_flagged_vectors_not_an_error() {
    let dir = temp_dir();
    let img = tecpiv::image::Image::from_vec(128, 96, vec![40.0; 128 * 96]).unwrap();
    let blank = dir.path().join("blank.tif");
    tecpiv::image_io::write_image(&blank, &img, tecpiv::image_io::BitDepth::U8).unwrap();
    let csv = dir.path().join("blank.csv");
    let blank = blank.to_str().unwrap();
    let out = tecpiv(&[
        "piv",
        blank,
        blank,
        "-o",
        csv.to_str().unwrap(),
        "--window",
        "32",
        "--step",
        "16",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = std::fs::read_to_string(&csv).unwrap();
    let statuses: Vec<&str> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(4).unwrap())
        .collect();
    assert_eq!(statuses.len(), 7 * 5);
    assert!(statuses.iter().all(|&s| s == "6"), "{statuses:?}");
}

#[test]
fn help_documents_the_flags_and_exits_zero() {
    let out = tecpiv(&["piv", "--help"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    for flag in [
        "--window",
        "--step",
        "--roi",
        "--subpixel",
        "--threads",
        "--invert",
        "--background",
        "[default: 128]",
    ] {
        assert!(text.contains(flag), "--help lacks {flag}");
    }
}
