//! `tecpiv run` as a batch: a corrupt frame fails only its pairs, and one pair steps over it; a killed run resumes without
//! recomputing finished pairs and ends byte-identical to an uninterrupted run; shards together
//! make the same files as one whole run.

use crate::board_common;
use crate::fixtures;

use std::collections::BTreeMap;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use tecpiv::image_io::{write_image, BitDepth};
use tecpiv::synth::Flow;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tecpiv"))
}

/// `n` frames of a uniform flow in `dir/frames/f<i>.tif`.
fn write_frames(dir: &Path, n: usize, size: usize) -> Vec<PathBuf> {
    let flow = Flow::Uniform { u: 1.25, v: -0.5 };
    fixtures::write_frames(dir, (size, size), &flow, 5, n, |i| format!("f{i:03}.tif"))
}

/// A project `name` over the frames in `dir/frames`, results in `dir/<out>`.
fn write_project(dir: &Path, name: &str, out: &str, piv: &str) -> PathBuf {
    let path = dir.join(name);
    let text = format!(
        "dt = 2.0\n[images]\nglob = \"frames/*.tif\"\n[piv]\n{piv}\n\
         [[filters]]\nfilter = \"normalised_median\"\n[replacement]\nmethod = \"laplacian\"\n\
         [output]\ndirectory = \"{out}\"\nseries = true\ncumulative = true\n"
    );
    std::fs::write(&path, text).unwrap();
    path
}

fn run(args: &[&str], project: &Path) -> Output {
    bin()
        .args(["run", "--backend", "cpu", "--threads", "1"])
        .args(args)
        .arg(project)
        .output()
        .unwrap()
}

/// Runs `tecpiv run` and asserts its exit code; its stderr, for the report it prints.
fn run_expecting(args: &[&str], project: &Path, code: i32) -> String {
    let out = run(args, project);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(code), "{stderr}");
    stderr
}

/// Every file under `dir` (relative name → bytes).
pub(crate) fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

fn pair_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir.join("pairs"))
        .map(|r| r.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    v.retain(|p| {
        let n = p.file_name().unwrap().to_string_lossy();
        n.starts_with("pair_") && n.ends_with(".nc")
    });
    v.sort();
    v
}

pub(crate) fn assert_same_files(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    assert_eq!(
        fa.keys().collect::<Vec<_>>(),
        fb.keys().collect::<Vec<_>>(),
        "file lists differ"
    );
    for (name, bytes) in &fa {
        assert!(bytes == &fb[name], "{name} differs between {a:?} and {b:?}");
    }
}

#[test]
fn corrupt_frame_fails_only_its_pairs() {
    let dir = tempfile::tempdir().unwrap();
    let frames = write_frames(dir.path(), 6, 128);
    // Truncate frame 3 to half its length: a TIFF whose strips end early.
    let bytes = std::fs::read(&frames[3]).unwrap();
    std::fs::write(&frames[3], &bytes[..bytes.len() / 2]).unwrap();
    let project = write_project(dir.path(), "p.toml", "out", "window = 32\nstep = 16");
    let stderr = run_expecting(&[], &project, 1);
    assert!(
        stderr.contains("f003.tif"),
        "the bad frame is named: {stderr}"
    );
    assert!(
        stderr.contains("failed pair 2-3") && stderr.contains("failed pair 3-4"),
        "{stderr}"
    );
    // Frames 2 and 4 are good: one pair steps over the bad frame.
    assert!(
        stderr.contains("4 computed") && stderr.contains("2 failed"),
        "{stderr}"
    );
    assert!(
        stderr.contains("bridged frames 2-4 by pair 2-4"),
        "{stderr}"
    );
    let results = dir.path().join("out");
    let written: Vec<String> = pair_files(&results)
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        written,
        [
            "pair_00000_00001.nc",
            "pair_00001_00002.nc",
            "pair_00002_00004.nc",
            "pair_00004_00005.nc"
        ]
    );
    for p in pair_files(&results) {
        let f = tecpiv::output::read_field(&p).unwrap();
        let steps = if p.ends_with("pair_00002_00004.nc") {
            2.0
        } else {
            1.0
        };
        let mid = f.len() / 2;
        assert!(
            (f.u[mid] - 1.25 * steps).abs() < 0.1 && (f.v[mid] + 0.5 * steps).abs() < 0.1,
            "{p:?}: ({}, {})",
            f.u[mid],
            f.v[mid]
        );
        assert_eq!(f.delta_t, Some(2.0 * f64::from(steps)));
    }
    // The series steps over frame 3 (time 6): four time steps, none missing, and the
    // cumulative fields reach the whole motion of the five frame steps.
    let series = tecpiv::output::read_series(&results.join("series.nc")).unwrap();
    assert_eq!(series.times, [2.0, 4.0, 8.0, 10.0]);
    assert!(series
        .fields
        .iter()
        .all(|f| f.u.iter().all(|u| u.is_finite())));
    let last = series.fields.last().unwrap();
    let mid = last.len() / 2;
    let get = |name: &str| last.extra(name).unwrap().values[mid];
    assert!((get("u_eul") - 5.0 * 1.25).abs() < 0.2, "{}", get("u_eul"));
    assert!((get("v_lag") + 5.0 * 0.5).abs() < 0.2, "{}", get("v_lag"));
    assert_eq!(get("tracked_pairs"), 4.0);
    // A rerun skips the three finished pairs, fails the same two again and keeps the bridge.
    let stderr = run_expecting(&[], &project, 1);
    assert!(
        stderr.contains("0 computed") && stderr.contains("3 already finished"),
        "{stderr}"
    );
    assert!(stderr.contains("bridged frames 2-4"), "{stderr}");
}

#[test]
fn killed_run_resumes_to_identical_results_without_recomputing() {
    let dir = tempfile::tempdir().unwrap();
    let n = 24;
    write_frames(dir.path(), n, 256);
    // Multi-pass pairs take long enough to kill the run between them.
    let piv = "passes = [64, 32, 16]\noverlap = 75";
    let whole = write_project(dir.path(), "whole.toml", "whole", piv);
    let killed = write_project(dir.path(), "killed.toml", "killed", piv);

    let mut child = bin()
        .args(["run", "--backend", "cpu", "--threads", "1", "-q"])
        .arg(&killed)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let out_killed = dir.path().join("killed");
    let t0 = Instant::now();
    while pair_files(&out_killed).len() < 3 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it was killed"
        );
        assert!(t0.elapsed() < Duration::from_secs(300));
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before: Vec<(PathBuf, u64, i64, i64)> = pair_files(&out_killed)
        .into_iter()
        .map(|p| {
            let m = std::fs::metadata(&p).unwrap();
            (p, m.ino(), m.mtime(), m.mtime_nsec())
        })
        .collect();
    let done = before.len();
    assert!(
        done >= 3 && done < n - 1,
        "killed half way: {done} of {} pairs",
        n - 1
    );
    eprintln!("killed after {done} of {} pairs", n - 1);
    assert!(!out_killed.join("series.nc").exists());

    let stderr = run_expecting(&[], &killed, 0);
    assert!(
        stderr.contains(&format!("{} computed", n - 1 - done))
            && stderr.contains(&format!("{done} already finished")),
        "{stderr}"
    );
    for (p, ino, mtime, nsec) in &before {
        let m = std::fs::metadata(p).unwrap();
        assert_eq!(
            (m.ino(), m.mtime(), m.mtime_nsec()),
            (*ino, *mtime, *nsec),
            "{p:?} was rewritten"
        );
    }

    run_expecting(&[], &whole, 0);
    assert_same_files(&dir.path().join("whole"), &out_killed);
    // No temporary is left behind.
    assert!(files(&out_killed).keys().all(|k| !k.ends_with(".tmp")));
}

#[test]
fn shards_together_equal_one_whole_run() {
    let dir = tempfile::tempdir().unwrap();
    write_frames(dir.path(), 11, 128);
    let piv = "window = 32\nstep = 16";
    let whole = write_project(dir.path(), "whole.toml", "whole", piv);
    let sharded = write_project(dir.path(), "sharded.toml", "sharded", piv);
    assert_eq!(run(&[], &whole).status.code(), Some(0));
    let mut seen = 0;
    for k in 1..=3 {
        let stderr = run_expecting(&["--shard", &format!("{k}/3")], &sharded, 0);
        // 10 pairs in blocks of 3, 3, 4; no shard writes the series.
        let expect = [3, 3, 4][k - 1];
        assert!(stderr.contains(&format!("{expect} computed")), "{stderr}");
        seen += expect;
        assert_eq!(pair_files(&dir.path().join("sharded")).len(), seen);
        assert!(!dir.path().join("sharded/series.nc").exists());
    }
    let out = bin().arg("cumulate").arg(&sharded).output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_same_files(&dir.path().join("whole"), &dir.path().join("sharded"));

    // --pairs takes a half-open range of the same list; finished pairs are skipped.
    let out = run(&["--pairs", "2:5"], &sharded);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("3 pairs selected") && stderr.contains("3 already finished"),
        "{stderr}"
    );
    let out = run(&["--pairs", "5:99"], &sharded);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn changed_settings_do_not_mix_with_old_results() {
    let dir = tempfile::tempdir().unwrap();
    write_frames(dir.path(), 3, 96);
    let project = write_project(dir.path(), "p.toml", "out", "window = 32\nstep = 16");
    assert_eq!(run(&[], &project).status.code(), Some(0));
    let project = write_project(dir.path(), "p.toml", "out", "window = 32\nstep = 8");
    let stderr = run_expecting(&[], &project, 2);
    assert!(
        stderr.contains("batch.toml") && stderr.contains("other settings"),
        "{stderr}"
    );
}

#[test]
fn a_stale_temporary_is_never_taken_for_a_result() {
    let dir = tempfile::tempdir().unwrap();
    write_frames(dir.path(), 3, 96);
    let project = write_project(dir.path(), "p.toml", "out", "window = 32\nstep = 16");
    // What a run killed while writing pair 0-1 leaves: a partial file under a temporary name.
    let pairs = dir.path().join("out/pairs");
    std::fs::create_dir_all(&pairs).unwrap();
    let tmp = pairs.join(".pair_00000_00001.nc.99999.0.tmp");
    std::fs::write(&tmp, b"CDF\x01 partial").unwrap();
    let stderr = run_expecting(&[], &project, 0);
    assert!(stderr.contains("2 computed"), "{stderr}");
    assert!(!tmp.exists());
    tecpiv::output::read_field(&pairs.join("pair_00000_00001.nc")).unwrap();
}

#[test]
fn reference_and_skip_pairings_measure_the_multiples_of_one_step() {
    let dir = tempfile::tempdir().unwrap();
    write_frames(dir.path(), 5, 128);
    let (u, v) = (1.25, -0.5);
    for (name, pairing, expect) in [
        (
            "ref",
            "mode = \"reference\"\nreference = 1",
            vec![(1, 2), (1, 3), (1, 4)],
        ),
        ("skip", "skip = 1", vec![(0, 2), (2, 4)]),
    ] {
        let path = dir.path().join(format!("{name}.toml"));
        std::fs::write(
            &path,
            format!(
                "dt = 2.0\n[images]\nglob = \"frames/*.tif\"\n[pairing]\n{pairing}\n\
                 [piv]\nwindow = 32\nstep = 16\nwindow_offset = true\n[output]\ndirectory = \"{name}\"\nseries = true\n"
            ),
        )
        .unwrap();
        run_expecting(&[], &path, 0);
        let results = dir.path().join(name);
        let names: Vec<String> = pair_files(&results)
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        let want: Vec<String> = expect
            .iter()
            .map(|(a, b)| format!("pair_{a:05}_{b:05}.nc"))
            .collect();
        assert_eq!(names, want);
        let series = tecpiv::output::read_series(&results.join("series.nc")).unwrap();
        assert_eq!(series.fields.len(), expect.len());
        for (k, &(a, b)) in expect.iter().enumerate() {
            let gap = (b - a) as f32;
            let f = tecpiv::output::read_field(&results.join("pairs").join(&want[k])).unwrap();
            assert_eq!(f.delta_t, Some(2.0 * gap as f64));
            assert_eq!(series.times[k], 2.0 * b as f64);
            // Interior vectors (one window from the edge) against the exact multiple.
            for iy in 1..f.grid.ny - 1 {
                for ix in 1..f.grid.nx - 1 {
                    let i = iy * f.grid.nx + ix;
                    assert!(
                        (f.u[i] - u * gap).abs() < 0.1,
                        "{name} {a}-{b}: u {}",
                        f.u[i]
                    );
                    assert!(
                        (f.v[i] - v * gap).abs() < 0.1,
                        "{name} {a}-{b}: v {}",
                        f.v[i]
                    );
                }
            }
            assert_eq!(series.fields[k].u, f.u, "the series holds the pair's field");
            assert!(
                series.fields[k].extra("u_eul").is_none(),
                "no cumulative fields"
            );
        }
    }
}

/// Pixels (columns or rows) in both [w0, w0 + w) and [m0, m1] (inclusive).
fn overlap(w0: usize, w: usize, m0: usize, m1: usize) -> usize {
    let (lo, hi) = (w0.max(m0), (w0 + w).min(m1 + 1));
    hi.saturating_sub(lo)
}

#[test]
fn a_static_polygon_mask_masks_the_vectors_whose_windows_it_covers() {
    let dir = tempfile::tempdir().unwrap();
    write_frames(dir.path(), 3, 128);
    // Pixel centres 0..=40 × 0..=70 inside (edges at half pixels, so none lies on them).
    let mask = "[mask]\npolygon = \"-0.5,-0.5; 40.5,-0.5; 40.5,70.5; -0.5,70.5\"\n";
    let project = write_project(dir.path(), "p.toml", "out", "window = 32\nstep = 16");
    let text = std::fs::read_to_string(&project).unwrap() + mask;
    std::fs::write(&project, text).unwrap();
    run_expecting(&[], &project, 0);
    let plain = write_project(dir.path(), "plain.toml", "plain", "window = 32\nstep = 16");
    assert_eq!(run(&[], &plain).status.code(), Some(0));
    let (mut masked, mut kept) = (0, 0);
    for p in pair_files(&dir.path().join("out")) {
        let f = tecpiv::output::read_field(&p).unwrap();
        let name = p.file_name().unwrap();
        let g = tecpiv::output::read_field(&dir.path().join("plain/pairs").join(name)).unwrap();
        for k in 0..f.len() {
            let (c0, r0) = f.grid.window_origin(k);
            let covered = overlap(c0, 32, 0, 40) * overlap(r0, 32, 0, 70);
            let want = covered as f64 / (32.0 * 32.0) > 0.5;
            let is = f.status[k] == tecpiv::field::Status::Masked;
            assert_eq!(is, want, "{p:?} vector {k} at window ({c0}, {r0})");
            if want {
                assert!(f.u[k].is_nan() && f.v[k].is_nan());
                masked += 1;
            } else {
                // Valid vectors are those of the unmasked run: the mask only removes.
                if f.status[k] == tecpiv::field::Status::Valid {
                    assert_eq!((f.u[k], f.v[k]), (g.u[k], g.v[k]), "{p:?} vector {k}");
                }
                assert!((f.u[k] - 1.25).abs() < 0.2 && (f.v[k] + 0.5).abs() < 0.2);
                kept += 1;
            }
        }
    }
    assert!(masked > 0 && kept > masked, "{masked} masked, {kept} kept");
    // The same pixels as a mask image give the same per-pair files.
    let data = (0..128 * 128)
        .map(|k| f32::from(u8::from(k % 128 <= 40 && k / 128 <= 70)))
        .collect();
    let img = tecpiv::image::Image::from_vec(128, 128, data).unwrap();
    write_image(&dir.path().join("mask.tif"), &img, BitDepth::U8).unwrap();
    let by_image = write_project(dir.path(), "img.toml", "img", "window = 32\nstep = 16");
    let text = std::fs::read_to_string(&by_image).unwrap() + "[mask]\nimage = \"mask.tif\"\n";
    std::fs::write(&by_image, text).unwrap();
    assert_eq!(run(&[], &by_image).status.code(), Some(0));
    for p in pair_files(&dir.path().join("out")) {
        let q = dir.path().join("img/pairs").join(p.file_name().unwrap());
        assert!(
            std::fs::read(&p).unwrap() == std::fs::read(&q).unwrap(),
            "{q:?}"
        );
    }
}

#[test]
fn followed_regions_end_where_the_uniform_motion_puts_them() {
    use tecpiv::project::{FollowRegion, Project};
    let dir = tempfile::tempdir().unwrap();
    let n = 7;
    write_frames(dir.path(), n, 128);
    let (du, dv) = (1.25 * (n - 1) as f64, -0.5 * (n - 1) as f64);
    let cases = [
        (
            "rect",
            "[roi]\nfollow = \"rectangle\"\nrectangle = [30.0, 40.0, 90.0, 100.0]\n",
            vec![(30.0, 40.0), (90.0, 100.0)],
        ),
        (
            "poly",
            "[roi]\nfollow = \"polygon\"\npolygon = \"30,40; 90,45; 60,100\"\nmax_edge = 20.0\n",
            vec![(30.0, 40.0), (90.0, 45.0), (60.0, 100.0)],
        ),
    ];
    for (name, roi, corners) in cases {
        let project = write_project(
            dir.path(),
            &format!("{name}.toml"),
            name,
            "passes = [[64, 16], [32, 8]]",
        );
        let text = std::fs::read_to_string(&project).unwrap() + roi;
        std::fs::write(&project, text).unwrap();
        run_expecting(&[], &project, 0);
        let report = tecpiv::batch::cumulate(&Project::load(&project).unwrap()).unwrap();
        let got: Vec<(f64, f64)> = match report.region.unwrap() {
            FollowRegion::Rectangle([x0, y0, x1, y1]) => vec![(x0, y0), (x1, y1)],
            FollowRegion::Polygon(p) => {
                // The vertex nearest where each given one should have gone.
                let v = p.vertices();
                let find = |(x, y): (f64, f64)| {
                    *v.iter()
                        .min_by(|a, b| {
                            let d = |q: &&(f64, f64)| (q.0 - x - du).hypot(q.1 - y - dv);
                            d(a).total_cmp(&d(b))
                        })
                        .unwrap()
                };
                corners.iter().map(|&c| find(c)).collect()
            }
        };
        for (&(x, y), &(gx, gy)) in corners.iter().zip(&got) {
            let err = (gx - x - du).hypot(gy - y - dv);
            eprintln!("{name}: ({x}, {y}) → ({gx:.3}, {gy:.3}), error {err:.4} px");
            assert!(err < 0.15, "{name}: ({x}, {y}) ended at ({gx}, {gy})");
        }
        // Vectors outside the region at each pair's first frame are masked in the series.
        let series = tecpiv::output::read_series(&dir.path().join(name).join("series.nc")).unwrap();
        let last = &series.fields[n - 2];
        let masked = |k: usize| last.status[k] == tecpiv::field::Status::Masked;
        let far = (0..last.len())
            .find(|&k| last.grid.x(k % last.grid.nx) > 110.0)
            .unwrap();
        assert!(masked(far));
        let inside = (0..last.len())
            .find(|&k| {
                let (x, y) = (last.grid.x(k % last.grid.nx), last.grid.y(k / last.grid.nx));
                (x - 62.0).abs() < 4.0 && (y - 65.0).abs() < 4.0
            })
            .unwrap();
        assert!(!masked(inside) && (last.u[inside] - 1.25).abs() < 0.1);
    }
}

/// A mild perspective view of the board plane, world (mm, y up) → camera pixels.
fn board_view() -> tecpiv::calibration::homography::Homography {
    let (a, b, c) = (1.2, 0.1, 60.0);
    let (d, e, f) = (0.05, -1.2, 250.0);
    let (g, h) = (2e-4, -1e-4);
    tecpiv::calibration::homography::Homography([a, b, c, d, e, f, g, h, 1.0])
}

/// The calibration of [`board_view`] in `dir/cal.toml` and `n` frames of a uniform board
/// motion, `shift` mm per frame: (1.25, 0.83) px per pair in the rectified frames; y up, the
/// particles rise.
fn board_motion_frames(dir: &Path, n: usize) -> (tecpiv::calibration::Calibration, [f64; 2]) {
    let cal = board_common::board_calibration(&dir.join("cal.toml"), &board_view(), 420, 310);
    let s = cal.output.mm_per_px;
    let shift = [0.75 * s / 0.6, 0.5 * s / 0.6];
    board_common::write_board_frames(
        dir,
        &cal,
        &|w, t| [w[0] + t * shift[0], w[1] + t * shift[1]],
        n,
        0x9E37_79B9_7F4A_7C15,
    );
    (cal, shift)
}

#[test]
fn calibrated_rectified_series_accumulates_the_board_motion_in_mm() {
    use tecpiv::field::Status;
    let dir = tempfile::tempdir().unwrap();
    let n = 5;
    let (cal, shift) = board_motion_frames(dir.path(), n);
    let s = cal.output.mm_per_px;
    let project = board_common::write_series_project(dir.path(), "cal_series.toml", true);
    run_expecting(&[], &project, 0);
    let series = tecpiv::output::read_series(&dir.path().join("out/series.nc")).unwrap();
    let last = board_common::last_field_in_mm(&series, n);
    let pairs = (n - 1) as f64;
    let want = [pairs * shift[0], pairs * shift[1]];
    let get = |name: &str| last.extra(name).unwrap().values.clone();
    let (g, nx) = (last.grid, last.grid.nx);
    let interior = |k: usize| {
        let (ix, iy) = (k % nx, k / nx);
        ix > 0 && iy > 0 && ix + 1 < nx && iy + 1 < g.ny
    };
    let report = |name: &str, u: &[f32], v: &[f32], keep: &dyn Fn(usize) -> bool| {
        let errors: Vec<f64> = (0..last.len())
            .filter(|&k| interior(k) && keep(k) && u[k].is_finite() && v[k].is_finite())
            .map(|k| (f64::from(u[k]) - want[0]).hypot(f64::from(v[k]) - want[1]))
            .collect();
        let mean = |w: &[f32], t: f64| {
            let d: Vec<f64> = (0..last.len())
                .filter(|&k| interior(k) && keep(k) && w[k].is_finite())
                .map(|k| f64::from(w[k]) - t)
                .collect();
            d.iter().sum::<f64>() / d.len() as f64
        };
        eprintln!(
            "{name}: mean error ({:.4}, {:.4}) mm, s = {s:.4} mm/px",
            mean(u, want[0]),
            mean(v, want[1])
        );
        let mut sorted = errors.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        let p90 = sorted[sorted.len() * 9 / 10];
        eprintln!(
            "{name}: {} interior vectors, error median {median:.4} mm, 90th percentile \
             {p90:.4} mm ({:.3} px), want ({:.3}, {:.3}) mm",
            errors.len(),
            p90 / s,
            want[0],
            want[1]
        );
        (errors.len(), mean(u, want[0]).hypot(mean(v, want[1])), p90)
    };
    let missing = get("eul_missing");
    let eul = report("eulerian", &get("u_eul"), &get("v_eul"), &|k| {
        missing[k] == 0.0
    });
    let lag = report("lagrangian", &get("u_lag"), &get("v_lag"), &|_| true);
    let total = (nx - 2) * (g.ny - 2);
    // PIV errors on these images (cf. tests/integration/calibration.rs): a sub-pixel bias of the 3-point
    // fit up to ~0.03 px per pair and ~0.03 px rms random per pair and component. Over 4
    // pairs: a mean bias under 0.12 px, and per vector that bias plus 2.15 σ (the 90th
    // percentile of a 2-D normal) of 0.06 px, under 0.3 px. A wrong sign of v would be off
    // by 2·2.9 mm, a missing scale by ~0.7 mm.
    for (name, (count, bias, p90)) in [("eulerian", eul), ("lagrangian", lag)] {
        assert!(count * 10 >= total * 8, "{name}: {count} of {total}");
        assert!(bias < 0.03 * pairs * s, "{name}: mean error {bias} mm");
        assert!(p90 < 0.3 * s, "{name}: 90th percentile {p90} mm");
    }
    // The Eulerian total in mm is exactly the sum of the mm increments (f32 rounding).
    let (ue, ve) = (get("u_eul"), get("v_eul"));
    for k in (0..last.len()).filter(|&k| missing[k] == 0.0) {
        let su: f64 = series.fields.iter().map(|f| f64::from(f.u[k])).sum();
        let sv: f64 = series.fields.iter().map(|f| f64::from(f.v[k])).sum();
        assert!(
            (su - f64::from(ue[k])).abs() < 1e-4 && (sv - f64::from(ve[k])).abs() < 1e-4,
            "vector {k}: sum ({su}, {sv}) mm, u_eul ({}, {})",
            ue[k],
            ve[k]
        );
    }
    // A uniform translation: no strain, F = I, in either sign convention.
    let f_xx = get("f_xx");
    let valid = (0..last.len())
        .filter(|&k| interior(k) && last.status[k] == Status::Valid && f_xx[k].is_finite())
        .count();
    assert!(valid > 0);
    for name in ["eul_exy", "eul_omega", "f_xy", "f_yx"] {
        let v = get(name);
        let mut a: Vec<f32> = (0..last.len())
            .filter(|&k| interior(k) && v[k].is_finite())
            .map(|k| v[k].abs())
            .collect();
        a.sort_by(f32::total_cmp);
        assert!(a[a.len() / 2] < 0.01, "{name}: median |{}|", a[a.len() / 2]);
    }
}

/// An affine increment in mm on a rectified grid and its pixel twin: the mm series' Eulerian
/// strain and finite-strain fields are those of the mm gradient itself (y up).
#[test]
fn calibrated_cumulative_fields_follow_the_board_axes() {
    use tecpiv::cumulative::{Cumulative, SeriesOptions};
    use tecpiv::field::{PhysicalPositions, Space, VectorField};
    use tecpiv::grid::{Grid, GridSpec};
    let grid = Grid::new(&GridSpec::square(16, 8), 16 + 8 * 9, 16 + 8 * 7).unwrap();
    let (s, x0, y0) = (0.4, -3.0, 40.0);
    // du/dX, du/dY, dv/dX, dv/dY of the mm field.
    let (a, b, c, d) = (0.004, 0.03, -0.01, -0.006);
    let mut f = VectorField::zeros(grid);
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    for iy in 0..grid.ny {
        for ix in 0..grid.nx {
            let (x, y) = (x0 + s * grid.x(ix), y0 - s * grid.y(iy));
            let k = f.index(ix, iy);
            f.u[k] = (0.3 + a * x + b * y) as f32;
            f.v[k] = (0.2 + c * x + d * y) as f32;
            xs.push(x);
            ys.push(y);
        }
    }
    f.space = Space::Physical(PhysicalPositions {
        unit: "mm".into(),
        x: xs,
        y: ys,
    });
    let mut state = Cumulative::new(&grid, &SeriesOptions::default());
    let out = state.push(f.clone()).unwrap();
    assert_eq!(out.u, f.u, "the frame keeps the mm increment");
    let k = out.index(4, 3);
    let at = |name: &str| f64::from(out.extra(name).unwrap().values[k]);
    let close = |name: &str, want: f64| {
        let got = at(name);
        assert!((got - want).abs() < 1e-4, "{name}: {got} ≠ {want}");
    };
    close("u_eul", f64::from(f.u[k]));
    close("v_eul", f64::from(f.v[k]));
    close("u_lag", f64::from(f.u[k]));
    close("v_lag", f64::from(f.v[k]));
    close("eul_exx", a);
    close("eul_eyy", d);
    close("eul_exy", (b + c) / 2.0);
    close("eul_omega", c - b);
    close("f_xx", 1.0 + a);
    close("f_xy", b);
    close("f_yx", c);
    close("f_yy", 1.0 + d);
    // F = R·U in board axes: R turns counterclockwise (y up) by θ.
    let theta = (c - b).atan2(2.0 + a + d);
    close("rotation", theta.to_degrees());
    let (cs, sn) = (theta.cos(), theta.sin());
    close("area_change", (1.0 + a) * (1.0 + d) - b * c - 1.0);
    // U = Rᵀ·F, symmetric; its major axis in the reference state, turned by R when deformed.
    let u = [
        [cs * (1.0 + a) + sn * c, cs * b + sn * (1.0 + d)],
        [-sn * (1.0 + a) + cs * c, -sn * b + cs * (1.0 + d)],
    ];
    close("u_xy", 0.5 * (u[0][1] + u[1][0]));
    let axis = 0.5 * (2.0 * u[0][1]).atan2(u[0][0] - u[1][1]);
    close("s1_azimuth_ref", axis.to_degrees());
    close("s1_azimuth", (axis + theta).to_degrees());
    let e = out.extra("rotation").unwrap();
    assert!(e.long_name.contains("counterclockwise"), "{}", e.long_name);
    // A later increment in pixels does not mix with the mm ones.
    assert!(state.push(VectorField::zeros(grid)).is_err());
    // Positions of frames correlated as taken (a perspective map) cannot be summed in pixels.
    let mut bent = f;
    if let Space::Physical(p) = &mut bent.space {
        for (x, y) in p.x.iter_mut().zip(&p.y) {
            *x *= 1.0 + 1e-3 * y;
        }
    }
    let err = Cumulative::new(&grid, &SeriesOptions::default())
        .push(bent)
        .unwrap_err()
        .to_string();
    assert!(err.contains("rectified"), "{err}");
}

/// A set-up line of the project, the polygon's vertices, and where a point of the first frame
/// is at the end of the series.
type FollowCase<'a> = (
    &'a str,
    &'a [(f64, f64)],
    &'a dyn Fn((f64, f64)) -> (f64, f64),
);

/// A followed polygon in a calibrated series, from rectified frames and from frames as taken:
/// its vertices, material points on the pixel grid moved by the mm increments taken back to
/// pixels, end where the board's uniform motion puts them (through the true view for frames as
/// taken), within the PIV's error over four pairs.
#[test]
fn a_followed_region_moves_with_the_board_in_a_calibrated_series() {
    use tecpiv::project::{FollowRegion, Project};
    let dir = tempfile::tempdir().unwrap();
    let n = 5;
    let pairs = (n - 1) as f64;
    let (cal, shift) = board_motion_frames(dir.path(), n);
    let s = cal.output.mm_per_px;
    let view = board_view();
    let to_world = view.inverse().unwrap();
    let (w, h) = (cal.output.width as f64, cal.output.height as f64);
    let rectified_corners = [
        (0.35 * w, 0.35 * h),
        (0.65 * w, 0.4 * h),
        (0.5 * w, 0.65 * h),
    ];
    let taken_corners = [(150.0, 110.0), (260.0, 120.0), (200.0, 200.0)];
    let cases: [FollowCase; 2] = [
        ("rectify = true", &rectified_corners, &|(x, y)| {
            (x + pairs * shift[0] / s, y - pairs * shift[1] / s)
        }),
        ("rectify = false", &taken_corners, &|(x, y)| {
            let world = to_world.apply([x, y]);
            let p = view.apply([world[0] + pairs * shift[0], world[1] + pairs * shift[1]]);
            (p[0], p[1])
        }),
    ];
    for (i, (rectify, corners, exact)) in cases.into_iter().enumerate() {
        let polygon: Vec<String> = corners.iter().map(|(x, y)| format!("{x},{y}")).collect();
        let project = dir.path().join(format!("roi{i}.toml"));
        std::fs::write(
            &project,
            format!(
                "dt = 0.5\n[images]\nglob = \"frames/*.tif\"\n[calibration]\nfile = \
                 \"cal.toml\"\n{rectify}\n[piv]\nwindow = 32\nstep = 16\nwindow_offset = true\n\
                 [[filters]]\nfilter = \"normalised_median\"\n[output]\ndirectory = \
                 \"out{i}\"\nseries = true\ncumulative = true\n[roi]\nfollow = \"polygon\"\n\
                 polygon = \"{}\"\nmax_edge = 1000.0\n",
                polygon.join("; ")
            ),
        )
        .unwrap();
        run_expecting(&[], &project, 0);
        let report = tecpiv::batch::cumulate(&Project::load(&project).unwrap()).unwrap();
        let Some(FollowRegion::Polygon(p)) = report.region else {
            panic!("{rectify}: no polygon");
        };
        let v = p.vertices();
        assert_eq!(v.len(), corners.len(), "{rectify}");
        for (&c, &got) in corners.iter().zip(v) {
            let want = exact(c);
            let err = (got.0 - want.0).hypot(got.1 - want.1);
            eprintln!(
                "{rectify}: {c:?} → ({:.3}, {:.3}), exact ({:.3}, {:.3}), error {err:.3} px",
                got.0, got.1, want.0, want.1
            );
            assert!(err < 0.3, "{rectify}: {c:?} ended at {got:?}, not {want:?}");
        }
    }
}
