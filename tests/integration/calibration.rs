//! Calibration on real photographs (Bouguet's toolbox example, PIVlab's fisheye ChArUco
//! board) and on synthetic boards rendered here with a known homography, barrel distortion
//! and noise. Truths: Bouguet's published intrinsics and the rendering's exact maps.

use crate::board_common;
use crate::fixtures::xorshift_uniform;

use crate::bin::succeed;
use board_common::shade;
use std::path::{Path, PathBuf};
use tecpiv::calibration::camera::{self, estimate_pose, reprojection_rms, Intrinsics, View};
use tecpiv::calibration::homography::Homography;
use tecpiv::calibration::{
    calibrate_images, detect_board, load, rectify_files, Board, CalibrateOptions, CameraOptions,
    Detection, ImageFormat, Interpolation, Method, PixelSpace,
};
use tecpiv::field::VectorField;
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::image::Image;
use tecpiv::image_io::{read_image, write_image, BitDepth};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/calibration")
        .join(name)
}

fn bouguet() -> Vec<(PathBuf, Image, Detection)> {
    let board = Board::chessboard("9x6", 30.0).unwrap();
    ["bouguet_left01.jpg", "bouguet_left02.jpg"]
        .iter()
        .map(|n| {
            let p = data(n);
            let img = read_image(&p).unwrap();
            let det = detect_board(&img, &p, &board).unwrap();
            (p, img, det)
        })
        .collect()
}

/// Bouguet's published intrinsics for the left camera of the stereo example.
fn bouguet_camera() -> Intrinsics {
    Intrinsics {
        fx: 533.00,
        fy: 533.15,
        cx: 341.59,
        cy: 234.26,
        k1: -0.288,
        k2: 0.097,
        k3: 0.0,
        p1: 0.0,
        p2: 0.0,
    }
}

#[test]
fn bouguet_all_54_corners_in_both_images() {
    for (p, img, det) in bouguet() {
        assert_eq!((img.width, img.height), (640, 480));
        assert_eq!(det.corners.len(), 54, "{}", p.display());
        assert_eq!(det.expected, 54);
        let mut labels: Vec<[i32; 2]> = det.corners.iter().map(|c| c.label).collect();
        labels.sort();
        labels.dedup();
        assert_eq!(labels.len(), 54, "labels must be unique");
        // Board coordinates lie on the 30 mm lattice of a 9×6 (or 6×9) pattern.
        let (lo, hi) = det.world_bounds();
        assert_eq!(lo, [0.0, 0.0]);
        let span = [hi[0] / 30.0, hi[1] / 30.0];
        assert!(span == [8.0, 5.0] || span == [5.0, 8.0], "{span:?}");
        for c in &det.corners {
            assert!(
                c.pixel[0] > 0.0 && c.pixel[0] < 639.0 && c.pixel[1] > 0.0 && c.pixel[1] < 479.0
            );
        }
    }
}

#[test]
fn bouguet_published_intrinsics_reproject_corners_within_half_a_pixel() {
    let k = bouguet_camera();
    for (p, _, det) in bouguet() {
        let (w, px) = (det.world(), det.pixels());
        let view = View {
            world: &w,
            pixels: &px,
        };
        let pose = estimate_pose(&k, view).unwrap();
        let rms = reprojection_rms(&k, &pose, view);
        println!(
            "{}: reprojection rms {rms:.3} px with Bouguet's intrinsics",
            p.display()
        );
        assert!(rms <= 0.5, "{}: {rms} px", p.display());
        // The board is about half a metre in front of the camera.
        assert!(
            pose.translation[2] > 200.0 && pose.translation[2] < 1500.0,
            "{pose:?}"
        );
    }
}

#[test]
fn bouguet_camera_model_from_the_two_views() {
    type Points = Vec<[f64; 2]>;
    let views_data: Vec<(Points, Points)> = bouguet()
        .iter()
        .map(|(_, _, d)| (d.world(), d.pixels()))
        .collect();
    let views: Vec<View> = views_data
        .iter()
        .map(|(w, p)| View {
            world: w,
            pixels: p,
        })
        .collect();
    let fit = camera::calibrate(&views, 640, 480, CameraOptions::default()).unwrap();
    let k = fit.intrinsics;
    println!(
        "two views: fx {:.2} ± {:.2}, fy {:.2} ± {:.2}, cx {:.2} ± {:.2}, cy {:.2} ± {:.2}, \
         k1 {:.4}, k2 {:.4}, p1 {:.5}, p2 {:.5}, rms {:.3} px",
        k.fx,
        fit.std_error[0],
        k.fy,
        fit.std_error[1],
        k.cx,
        fit.std_error[2],
        k.cy,
        fit.std_error[3],
        k.k1,
        k.k2,
        k.p1,
        k.p2,
        fit.rms_px
    );
    assert!(fit.rms_px < 0.5, "rms {}", fit.rms_px);
    for (got, name) in [(k.fx, "fx"), (k.fy, "fy")] {
        assert!((got / 533.0 - 1.0).abs() <= 0.05, "{name} = {got}");
    }
}

/// A synthetic board photograph: world (mm) → ideal pixels by `h`, then barrel distortion
/// about `c`: ideal = c + (p − c)(1 + κ|p − c|²).
struct Synthetic {
    h: Homography,
    c: [f64; 2],
    kappa: f64,
    width: usize,
    height: usize,
}

impl Synthetic {
    /// A pinhole camera (f = 900 px, principal point (400, 300)) 500 mm from the board
    /// centre (120, 75) mm, tilted by 0.22 rad about x and −0.15 rad about y.
    fn standard() -> Self {
        Self::scaled(1.0)
    }

    /// The same view on a sensor `zoom` times finer (zoom·800 × zoom·600 px).
    fn scaled(zoom: f64) -> Self {
        let (f, d, a, b) = (900.0 * zoom, 500.0f64, 0.22f64, -0.15f64);
        let (ca, sa, cb, sb) = (a.cos(), a.sin(), b.cos(), b.sin());
        // R = Ry(b)·Rx(a); board x → camera x, board y (up) → camera −y (down).
        let r = [
            [cb, sb * sa, sb * ca],
            [0.0, ca, -sa],
            [-sb, cb * sa, cb * ca],
        ];
        let col = |k: usize| [r[0][k], r[1][k], r[2][k]];
        let (e1, e2) = (col(0), col(1).map(|x| -x));
        let t: [f64; 3] =
            std::array::from_fn(|i| e1[i] * -120.0 + e2[i] * -75.0 + [0.0, 0.0, d][i]);
        let (cx, cy) = (400.0 * zoom, 300.0 * zoom);
        let k = [[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]];
        let m = [
            [e1[0], e2[0], t[0]],
            [e1[1], e2[1], t[1]],
            [e1[2], e2[2], t[2]],
        ];
        let h: [f64; 9] = std::array::from_fn(|n| {
            let (i, j) = (n / 3, n % 3);
            (0..3).map(|q| k[i][q] * m[q][j]).sum()
        });
        Synthetic {
            h: Homography(h),
            c: [cx, cy],
            kappa: 1.5e-7 / (zoom * zoom),
            width: (800.0 * zoom) as usize,
            height: (600.0 * zoom) as usize,
        }
    }

    fn world_of(&self, p: [f64; 2]) -> [f64; 2] {
        let (dx, dy) = (p[0] - self.c[0], p[1] - self.c[1]);
        let s = 1.0 + self.kappa * (dx * dx + dy * dy);
        let ideal = [self.c[0] + dx * s, self.c[1] + dy * s];
        self.h.inverse().unwrap().apply(ideal)
    }

    /// How far each detected corner lies from where the rendering put it, px.
    fn corner_errors(&self, det: &Detection) -> Vec<f64> {
        det.corners
            .iter()
            .map(|c| {
                let t = self.pixel_of(c.world);
                (c.pixel[0] - t[0]).hypot(c.pixel[1] - t[1])
            })
            .collect()
    }

    fn pixel_of(&self, w: [f64; 2]) -> [f64; 2] {
        let q = self.h.apply(w);
        let (dx, dy) = (q[0] - self.c[0], q[1] - self.c[1]);
        let ru = dx.hypot(dy);
        let mut r = ru;
        for _ in 0..50 {
            r -= (r + self.kappa * r * r * r - ru) / (1.0 + 3.0 * self.kappa * r * r);
        }
        let s = if ru > 0.0 { r / ru } else { 1.0 };
        [self.c[0] + dx * s, self.c[1] + dy * s]
    }

    /// 9×6 inner corners of 30 mm at X = 30i, Y = 30j (Y up), paper one square around.
    fn render(&self, noise: f64, seed: u64) -> Image {
        self.render_sampled(noise, seed, 4, 1.0)
    }

    /// `n`×`n` samples per pixel; grey levels of 0–255 times `gain`, noise σ in those units.
    fn render_sampled(&self, noise: f64, seed: u64, n: usize, gain: f64) -> Image {
        let inv = self.h.inverse().unwrap();
        let mut uniform = xorshift_uniform(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
        let mut data = Vec::with_capacity(self.width * self.height);
        for y in 0..self.height {
            for x in 0..self.width {
                let mut acc = 0.0;
                for sy in 0..n {
                    for sx in 0..n {
                        let p = [
                            x as f64 + (sx as f64 + 0.5) / n as f64 - 0.5,
                            y as f64 + (sy as f64 + 0.5) / n as f64 - 0.5,
                        ];
                        let (dx, dy) = (p[0] - self.c[0], p[1] - self.c[1]);
                        let s = 1.0 + self.kappa * (dx * dx + dy * dy);
                        let w = inv.apply([self.c[0] + dx * s, self.c[1] + dy * s]);
                        acc += shade(w);
                    }
                }
                let g = (-2.0 * uniform().max(1e-300).ln()).sqrt()
                    * (2.0 * std::f64::consts::PI * uniform()).cos();
                let v = gain * acc / (n * n) as f64 + noise * g;
                data.push(v.clamp(0.0, 255.0 * gain).round() as f32);
            }
        }
        Image::from_vec(self.width, self.height, data).unwrap()
    }
}

fn synthetic_calibration(
    method: Option<Method>,
) -> (Synthetic, Image, tecpiv::calibration::CalibrationRun) {
    let s = Synthetic::standard();
    let img = s.render(2.0, 7);
    let mut opts = CalibrateOptions::new(Board::chessboard("9x6", 30.0).unwrap());
    opts.method = method;
    let run = calibrate_images(
        &[(PathBuf::from("synthetic_board.png"), img.clone())],
        &opts,
    )
    .unwrap();
    (s, img, run)
}

#[test]
fn synthetic_board_best_method_within_0_3_px_of_the_truth() {
    let (s, _, run) = synthetic_calibration(None);
    let cal = &run.calibration;
    let det = &run.detections[0];
    assert_eq!(det.corners.len(), 54);
    // The detector is unbiased and labels like the rendering: board (0, 0) is world (0, 0).
    let mut sum = [0.0; 2];
    let errs = s.corner_errors(det);
    println!(
        "corner error against the rendering: rms {:.3} px, max {:.3} px",
        (errs.iter().map(|e| e * e).sum::<f64>() / 54.0).sqrt(),
        errs.iter().fold(0.0f64, |a, b| a.max(*b))
    );
    for c in &det.corners {
        let truth = s.pixel_of(c.world);
        sum[0] += c.pixel[0] - truth[0];
        sum[1] += c.pixel[1] - truth[1];
        assert!(
            (c.pixel[0] - truth[0]).hypot(c.pixel[1] - truth[1]) < 0.3,
            "corner {:?} seen at {:?}, rendered at {truth:?}",
            c.world,
            c.pixel
        );
    }
    let bias = [sum[0] / 54.0, sum[1] / 54.0];
    assert!(
        bias[0].abs() < 0.05 && bias[1].abs() < 0.05,
        "detector bias {bias:?}"
    );
    for c in &cal.candidates {
        if let Some(e) = &c.errors {
            println!(
                "{:<17} 1.96σ {:.3}, {:.3} px  {:.4}, {:.4} mm  rms {:.3} px",
                c.method.name(),
                e.x_px,
                e.y_px,
                e.x_mm,
                e.y_mm,
                e.rms_px
            );
        }
    }
    println!("kept {}", cal.method.name());
    // `best` kept the lowest error, and that error is small.
    let lowest = cal
        .candidates
        .iter()
        .filter_map(|c| c.errors.map(|e| e.score()))
        .fold(f64::INFINITY, f64::min);
    assert_eq!(cal.errors.score(), lowest);
    assert!(
        cal.errors.x_px <= 0.3 && cal.errors.y_px <= 0.3,
        "{:?}",
        cal.errors
    );
    // A plain homography cannot follow the barrel distortion.
    let h = cal
        .candidates
        .iter()
        .find(|c| c.method == Method::Homography)
        .unwrap();
    assert!(h.errors.unwrap().score() > 3.0 * cal.errors.score());
    // Against the exact map (not the detections): board → image over the board.
    let mut worst: f64 = 0.0;
    for i in 0..=16 {
        for j in 0..=10 {
            let w = [i as f64 * 15.0, j as f64 * 15.0];
            let (a, b) = (cal.model.to_image(w), s.pixel_of(w));
            worst = worst.max((a[0] - b[0]).hypot(a[1] - b[1]));
        }
    }
    println!("largest deviation from the exact map over the board: {worst:.3} px");
    assert!(worst <= 0.3, "{worst}");
    // Scale at the board centre against the exact map's.
    let centre = [120.0, 75.0];
    let d = 0.5;
    let len = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let sx = len(
        s.pixel_of([centre[0] + d, centre[1]]),
        s.pixel_of([centre[0] - d, centre[1]]),
    );
    let sy = len(
        s.pixel_of([centre[0], centre[1] + d]),
        s.pixel_of([centre[0], centre[1] - d]),
    );
    let truth_scale = 0.5 * (sx + sy) / (2.0 * d);
    assert!(
        (cal.px_per_mm / truth_scale - 1.0).abs() < 0.005,
        "{} vs {truth_scale}",
        cal.px_per_mm
    );
}

#[test]
fn synthetic_rectified_image_puts_board_points_where_they_belong() {
    let board = Board::chessboard("9x6", 30.0).unwrap();
    for method in [None, Some(Method::Camera)] {
        let (_, img, run) = synthetic_calibration(method);
        let cal = &run.calibration;
        for interp in [Interpolation::Bilinear, Interpolation::Bicubic] {
            let rect = cal.rectify(&img, interp).unwrap();
            assert_eq!(
                (rect.width, rect.height),
                (cal.output.width, cal.output.height)
            );
            let seen = detect_board(&rect, Path::new("rectified"), &board).unwrap();
            assert_eq!(seen.corners.len(), 54);
            let mut worst: f64 = 0.0;
            for c in &run.detections[0].corners {
                let want = cal.output.pixel(c.world);
                let got = seen
                    .corners
                    .iter()
                    .map(|s| (s.pixel[0] - want[0]).hypot(s.pixel[1] - want[1]))
                    .fold(f64::INFINITY, f64::min);
                worst = worst.max(got);
            }
            println!(
                "{} {interp:?}: {}×{} px at {:.4} mm/px ({:?}), worst corner {worst:.3} px",
                cal.method.name(),
                rect.width,
                rect.height,
                cal.output.mm_per_px,
                cal.extent
            );
            assert!(worst <= 0.5, "{} {interp:?}: {worst} px", cal.method.name());
        }
    }
}

#[test]
fn physical_units_follow_the_board_axes() {
    let (s, _, run) = synthetic_calibration(None);
    let cal = &run.calibration;
    // A uniform board translation of (+2 mm, −1.5 mm), as the camera sees it.
    let grid = Grid::new(&GridSpec::square(64, 64), s.width, s.height).unwrap();
    let mut field = VectorField::zeros(grid);
    field.delta_t = Some(0.5);
    for iy in 0..grid.ny {
        for ix in 0..grid.nx {
            let k = field.index(ix, iy);
            let p = [grid.x(ix), grid.y(iy)];
            let w = s.world_of(p);
            let q = s.pixel_of([w[0] + 2.0, w[1] - 1.5]);
            field.u[k] = (q[0] - p[0]) as f32;
            field.v[k] = (q[1] - p[1]) as f32;
        }
    }
    assert_eq!(cal.to_physical(&mut field).unwrap(), PixelSpace::Source);
    assert_eq!(field.length_unit(), "mm");
    // A perspective view bends the rows and columns of the grid on the board.
    assert!(field.axes().is_none());
    for iy in 0..grid.ny {
        for ix in 0..grid.nx {
            let k = field.index(ix, iy);
            let w = s.world_of([grid.x(ix), grid.y(iy)]);
            // Over the board only: polynomial maps are not meant to extrapolate.
            if !(0.0..=240.0).contains(&w[0]) || !(0.0..=150.0).contains(&w[1]) {
                continue;
            }
            let (x, y) = field.position(ix, iy);
            assert!((x - w[0]).abs() < 0.2, "x {k}");
            assert!((y - w[1]).abs() < 0.2, "y {k}");
            let (u, v) = (field.u[k], field.v[k]);
            assert!((u - 2.0).abs() < 0.02, "u {u} at {w:?}");
            assert!((v + 1.5).abs() < 0.02, "v {v} at {w:?}");
            let vy = field.extra("vy").unwrap().values[k];
            assert!((vy + 3.0).abs() < 0.04, "vy {vy}");
        }
    }
    assert!(cal.to_physical(&mut field).is_err(), "converted twice");
    // On rectified images: a uniform scale, y flipped.
    let g2 = Grid::new(
        &GridSpec::square(32, 32),
        cal.output.width,
        cal.output.height,
    )
    .unwrap();
    let mut f2 = VectorField::zeros(g2);
    f2.u.iter_mut().for_each(|u| *u = 4.0);
    f2.v.iter_mut().for_each(|v| *v = 2.0);
    assert_eq!(cal.to_physical(&mut f2).unwrap(), PixelSpace::Rectified);
    let m = cal.output.mm_per_px as f32;
    assert!((f2.u[0] - 4.0 * m).abs() < 1e-6);
    assert!((f2.v[0] + 2.0 * m).abs() < 1e-6);
    let want = cal.output.world(g2.x(0), g2.y(0));
    assert!((f2.position(0, 0).1 - want[1]).abs() < 1e-9);
    // Rectified vectors sit on rows and columns; y grows up the board (down the rows).
    let (xs, ys) = f2.axes().unwrap();
    assert!((xs[1] - xs[0] - 32.0 * cal.output.mm_per_px).abs() < 1e-9);
    assert!((ys[0] - ys[1] - 32.0 * cal.output.mm_per_px).abs() < 1e-9);
    // A field from images of another size is refused.
    let mut f3 = VectorField::zeros(Grid::new(&GridSpec::square(32, 32), 100, 100).unwrap());
    assert!(cal.to_physical(&mut f3).is_err());
}

#[test]
fn calibration_file_round_trips_and_bad_files_are_named() {
    let (_, img, run) = synthetic_calibration(None);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cal.toml");
    run.calibration.save(&path).unwrap();
    let back = load(&path).unwrap();
    assert_eq!(back, run.calibration);
    assert_eq!(
        back.rectify(&img, Interpolation::Bilinear).unwrap(),
        run.calibration
            .rectify(&img, Interpolation::Bilinear)
            .unwrap()
    );
    let text = std::fs::read_to_string(&path).unwrap();
    for key in [
        "method",
        "px_per_mm",
        "[board]",
        "[errors]",
        "[model]",
        "source_images",
    ] {
        assert!(text.contains(key), "{key} missing from\n{text}");
    }
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, text.replace("px_per_mm = ", "px_per_mm = -")).unwrap();
    let e = load(&bad).unwrap_err().to_string();
    assert!(e.contains("bad.toml") && e.contains("px_per_mm"), "{e}");
    std::fs::write(&bad, "method = 3\n").unwrap();
    let e = load(&bad).unwrap_err().to_string();
    assert!(
        e.contains("bad.toml") && e.contains("not a tecpiv calibration"),
        "{e}"
    );
}

#[test]
fn rectify_series_writes_every_good_frame_and_names_the_bad_one() {
    let (s, _, run) = synthetic_calibration(Some(Method::Homography));
    let dir = tempfile::tempdir().unwrap();
    let mut inputs = Vec::new();
    for k in 0..3 {
        let p = dir.path().join(format!("frame_{k}.png"));
        write_image(&p, &s.render(2.0, 10 + k), BitDepth::U8).unwrap();
        inputs.push(p);
    }
    let broken = dir.path().join("broken.png");
    std::fs::write(&broken, b"not an image").unwrap();
    inputs.push(broken.clone());
    let out = dir.path().join("rectified");
    let report = rectify_files(
        &run.calibration,
        &inputs,
        &out,
        Interpolation::Bicubic,
        None,
        ImageFormat::Tif,
    )
    .unwrap();
    assert_eq!(report.written.len(), 3);
    assert_eq!(report.failed.len(), 1);
    assert_eq!(report.failed[0].0, broken);
    assert!(report.failed[0].1.to_string().contains("broken.png"));
    let first = read_image(&out.join("frame_0.tif")).unwrap();
    assert_eq!(
        (first.width, first.height),
        (run.calibration.output.width, run.calibration.output.height)
    );
}

#[test]
fn fisheye_charuco_photos_are_detected_with_consistent_labels() {
    // PIVlab's board has a white top-left square (legacy layout).
    let board = Board::charuco("11x8", 8.0, 6.0, "DICT_4X4_50")
        .unwrap()
        .with_legacy_layout(true);
    for name in ["charuco_fisheye_01.jpg", "charuco_fisheye_02.jpg"] {
        let p = data(name);
        let img = read_image(&p).unwrap();
        let det = detect_board(&img, &p, &board).unwrap();
        println!(
            "{name}: {} of {} ChArUco corners",
            det.corners.len(),
            det.expected
        );
        assert_eq!(det.expected, 70);
        assert!(det.corners.len() >= 45, "{name}: {}", det.corners.len());
        let mut labels: Vec<[i32; 2]> = det.corners.iter().map(|c| c.label).collect();
        labels.sort();
        labels.dedup();
        assert_eq!(labels.len(), det.corners.len());
        // Labels agree with geometry: a corner lies near the midpoint of its two neighbours
        // along a grid line (a wrong label would be a whole square off).
        let at = |u: i32, v: i32| {
            det.corners
                .iter()
                .find(|c| c.label == [u, v])
                .map(|c| c.pixel)
        };
        let mut checked = 0;
        for c in &det.corners {
            let [u, v] = c.label;
            for (a, b) in [(at(u - 1, v), at(u + 1, v)), (at(u, v - 1), at(u, v + 1))] {
                if let (Some(a), Some(b)) = (a, b) {
                    let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
                    let cell = (a[0] - b[0]).hypot(a[1] - b[1]) / 2.0;
                    let off = (c.pixel[0] - mid[0]).hypot(c.pixel[1] - mid[1]);
                    assert!(
                        off < 0.1 * cell,
                        "{name}: corner {:?} off by {off} px",
                        c.label
                    );
                    checked += 1;
                }
            }
            assert_eq!(c.world, [f64::from(u) * 8.0, f64::from(8 - v) * 8.0]);
        }
        assert!(checked > 50);
        let umin = det.corners.iter().map(|c| c.label[0]).min().unwrap();
        let vmin = det.corners.iter().map(|c| c.label[1]).min().unwrap();
        if name.ends_with("02.jpg") {
            // The whole board is in view: the first inner corners are row 1, column 1.
            assert_eq!((umin, vmin), (1, 1), "{name}");
            // Read as a modern board, the same photo is labelled one square off.
            let modern = Board::charuco("11x8", 8.0, 6.0, "DICT_4X4_50").unwrap();
            let m = detect_board(&img, &p, &modern).unwrap();
            assert_eq!(m.corners.iter().map(|c| c.label[0]).min(), Some(2));
        }
    }
}

#[test]
fn image_without_a_board_is_a_clear_error() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/B001_1.tif");
    let img = read_image(&p).unwrap();
    let board = Board::chessboard("9x6", 30.0).unwrap();
    let e = detect_board(&img, &p, &board).unwrap_err().to_string();
    println!("{e}");
    assert!(
        e.contains("B001_1.tif") && e.contains("no 9×6 chessboard"),
        "{e}"
    );
    let opts = CalibrateOptions::new(board);
    let e = calibrate_images(&[(p.clone(), img)], &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("B001_1.tif"), "{e}");
    // The wrong board is refused too: the ChArUco photo's grid is larger than 4×3.
    let p = data("bouguet_left01.jpg");
    let small = Board::chessboard("4x3", 30.0).unwrap();
    let e = detect_board(&read_image(&p).unwrap(), &p, &small)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bouguet_left01.jpg") && e.contains("more than the board has"),
        "{e}"
    );
}

#[test]
fn command_line_calibrates_rectifies_and_reports_a_missing_board() {
    let exe = env!("CARGO_BIN_EXE_tecpiv");
    let dir = tempfile::tempdir().unwrap();
    let cal = dir.path().join("cal.toml");
    let out = std::process::Command::new(exe)
        .arg("calibrate")
        .arg(data("bouguet_left01.jpg"))
        .arg(data("bouguet_left02.jpg"))
        .args([
            "--board", "9x6", "--square", "30", "--method", "camera", "-o",
        ])
        .arg(&cal)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("54 of 54 corners"), "{stdout}");
    let loaded = load(&cal).unwrap();
    assert_eq!(loaded.method, Method::Camera);
    assert_eq!(loaded.source_images.len(), 2);
    let figure = read_image(&dir.path().join("cal_residuals.png")).unwrap();
    assert_eq!((figure.width, figure.height), (640, 480));
    let rect_dir = dir.path().join("rect");
    succeed(
        std::process::Command::new(exe)
            .args(["rectify", "--calib"])
            .arg(&cal)
            .arg(data("bouguet_left01.jpg"))
            .arg("-o")
            .arg(&rect_dir),
    );
    let rect = read_image(&rect_dir.join("bouguet_left01.tif")).unwrap();
    assert_eq!(
        (rect.width, rect.height),
        (loaded.output.width, loaded.output.height)
    );
    let out = std::process::Command::new(exe)
        .arg("calibrate")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/B001_1.tif"))
        .args(["--board", "9x6", "--square", "30", "-o"])
        .arg(dir.path().join("none.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("B001_1.tif") && stderr.contains("no 9×6 chessboard"),
        "{stderr}"
    );
    assert!(!dir.path().join("none.toml").exists());
}

#[test]
fn dslr_sized_16_bit_board_is_found_as_precisely() {
    // 4000×3000 px, squares of about 270 px, 16-bit values (0–65535), noise σ = 500.
    let s = Synthetic::scaled(5.0);
    let img = s.render_sampled(500.0, 3, 4, 257.0);
    assert!(img.min_max().1 > 255.0);
    let board = Board::chessboard("9x6", 30.0).unwrap();
    let det = detect_board(&img, Path::new("dslr.tif"), &board).unwrap();
    assert_eq!(det.corners.len(), 54);
    let errs = s.corner_errors(&det);
    let rms = (errs.iter().map(|e| e * e).sum::<f64>() / 54.0).sqrt();
    let max = errs.iter().fold(0.0f64, |a, b| a.max(*b));
    println!("4000×3000 16-bit board: corner error rms {rms:.3} px, max {max:.3} px");
    assert!(rms < 0.1 && max < 0.3, "rms {rms}, max {max}");
}

/// Particle images of the board plane moved by `shift` mm, seen through the exact homography of
/// `s` (no lens distortion): particles seeded uniformly over the camera image at 0.028 px⁻²,
/// diameter 3 px, each drawn where the camera sees its board point before and after.
fn particle_pair(s: &Synthetic, shift: [f64; 2], seed: u64) -> (Image, Image) {
    use tecpiv::synth::{splat_particles, Particle};
    let mut uniform = xorshift_uniform(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let margin = 10.0;
    let (w, h) = (
        s.width as f64 + 2.0 * margin,
        s.height as f64 + 2.0 * margin,
    );
    let count = (0.028 * w * h) as usize;
    let (mut a, mut b) = (Vec::with_capacity(count), Vec::with_capacity(count));
    for _ in 0..count {
        let p = [uniform() * w - margin, uniform() * h - margin];
        let (sigma, peak) = (
            (0.65 + 0.2 * uniform()) as f32,
            (90.0 + 60.0 * uniform()) as f32,
        );
        let world = s.world_of(p);
        let q = s.pixel_of([world[0] + shift[0], world[1] + shift[1]]);
        a.push(Particle {
            x: p[0],
            y: p[1],
            sigma,
            peak,
        });
        b.push(Particle {
            x: q[0],
            y: q[1],
            sigma,
            peak,
        });
    }
    let clamp = |img: Image| {
        let data = img.data.iter().map(|v| v.clamp(0.0, 255.0)).collect();
        Image::from_vec(img.width, img.height, data).unwrap()
    };
    (
        clamp(splat_particles(s.width, s.height, &a)),
        clamp(splat_particles(s.width, s.height, &b)),
    )
}

/// Runs `tecpiv piv` and returns (success, stderr).
fn piv_command(args: &[&std::ffi::OsStr]) -> (bool, Option<i32>, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tecpiv"))
        .arg("piv")
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn piv_with_calibration_gives_the_board_shift_in_mm() {
    use netcdf3::FileReader;
    use tecpiv::field::{Space, Status};
    let s = Synthetic {
        kappa: 0.0,
        ..Synthetic::standard()
    };
    let mut opts = CalibrateOptions::new(Board::chessboard("9x6", 30.0).unwrap());
    opts.method = Some(Method::Homography);
    let board = s.render(2.0, 3);
    let cal = calibrate_images(&[(PathBuf::from("board.png"), board)], &opts)
        .unwrap()
        .calibration;
    let dir = tempfile::tempdir().unwrap();
    let cal_path = dir.path().join("cal.toml");
    cal.save(&cal_path).unwrap();
    let shift = [1.5, -1.0];
    let (a, b) = particle_pair(&s, shift, 11);
    let (pa, pb) = (dir.path().join("a.tif"), dir.path().join("b.tif"));
    write_image(&pa, &a, BitDepth::U16).unwrap();
    write_image(&pb, &b, BitDepth::U16).unwrap();
    println!(
        "homography fit {:.3}/{:.3} px, {:.4} mm/px rectified",
        cal.errors.x_px, cal.errors.y_px, cal.output.mm_per_px
    );
    for rectify in [false, true] {
        let out = dir.path().join(format!("out_{rectify}.nc"));
        let mut args: Vec<&std::ffi::OsStr> = vec![
            pa.as_os_str(),
            pb.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
            "--window".as_ref(),
            "32".as_ref(),
            "--step".as_ref(),
            "16".as_ref(),
            "--window-offset".as_ref(),
            "--dt".as_ref(),
            "2".as_ref(),
            "--derivatives".as_ref(),
            "--calib".as_ref(),
            cal_path.as_os_str(),
        ];
        if rectify {
            args.push("--rectify".as_ref());
        }
        let (ok, _, stderr) = piv_command(&args);
        assert!(ok, "{stderr}");
        let field = tecpiv::output::read_field(&out).unwrap();
        assert_eq!(field.length_unit(), "mm");
        assert_eq!(
            field.axes().is_some(),
            rectify,
            "rows and columns only when rectified"
        );
        let Space::Physical(_) = &field.space else {
            panic!("not physical")
        };
        // Vectors whose window lies well inside the camera's view.
        let (mut n, mut sum, mut sq, mut worst) = (0usize, [0.0f64; 2], 0.0f64, 0.0f64);
        let (mut strain, mut speed) = (0.0f64, 0.0f64);
        let exx = field.extra("exx").unwrap();
        let vy = field.extra("vy").unwrap();
        for iy in 0..field.grid.ny {
            for ix in 0..field.grid.nx {
                let k = field.index(ix, iy);
                let (x, y) = field.position(ix, iy);
                let p = s.pixel_of([x, y]);
                let inside = p[0] > 40.0
                    && p[1] > 40.0
                    && p[0] < s.width as f64 - 40.0
                    && p[1] < s.height as f64 - 40.0;
                if !inside || field.status[k] != Status::Valid {
                    continue;
                }
                let e = [
                    f64::from(field.u[k]) - shift[0],
                    f64::from(field.v[k]) - shift[1],
                ];
                n += 1;
                sum[0] += e[0];
                sum[1] += e[1];
                sq += e[0] * e[0] + e[1] * e[1];
                worst = worst.max(e[0].abs()).max(e[1].abs());
                if exx.values[k].is_finite() {
                    strain += f64::from(exx.values[k]).abs();
                }
                speed += f64::from(vy.values[k]);
            }
        }
        let mean = [sum[0] / n as f64, sum[1] / n as f64];
        let rms = (sq / (2 * n) as f64).sqrt();
        let (strain, speed) = (strain / n as f64, speed / n as f64);
        println!(
            "rectify {rectify}: {n} vectors, mean error ({:.4}, {:.4}) mm, rms {rms:.4} mm, \
             worst {worst:.4} mm; mean |exx| {strain:.5} 1/s, mean vy {speed:.4} mm/s",
            mean[0], mean[1]
        );
        // At about 1.77 px/mm: a sub-pixel bias of the 3-point fit up to ~0.025 px (0.015 mm),
        // random errors of 32-px windows ~0.03 px rms (0.02 mm), ~5σ over 1500 vectors for
        // the worst. The calibration's own scale error (0.12 px over 54 corners) is ~1e-4 mm here.
        assert!(n > 500, "{n} vectors inside");
        assert!(mean[0].abs() < 0.015 && mean[1].abs() < 0.015, "{mean:?}");
        assert!(rms < 0.03, "rms {rms} mm");
        assert!(worst < 0.15, "worst {worst} mm");
        // A uniform shift has no strain; velocity is the shift over Δt = 2 s.
        assert_eq!(exx.units, "1/s");
        assert!(strain < 0.005, "mean |exx| {strain} 1/s");
        assert_eq!(vy.units, "mm/s");
        assert!((speed - shift[1] / 2.0).abs() < 0.01, "vy {speed}");
        // The file: mm units, and y grows up the image.
        let mut r = FileReader::open(&out).unwrap();
        let set = r.data_set();
        assert_eq!(set.get_var_attr_as_string("u", "units").unwrap(), "mm");
        assert_eq!(set.get_var_attr_as_string("v", "units").unwrap(), "mm");
        let (top, bottom) = if rectify {
            assert_eq!(set.get_var_attr_as_string("x", "units").unwrap(), "mm");
            assert_eq!(set.get_var_attr_as_string("y", "units").unwrap(), "mm");
            let ys = r.read_var_f64("y").unwrap();
            (ys[0], ys[ys.len() - 1])
        } else {
            assert_eq!(
                set.get_var_attr_as_string("x_world", "units").unwrap(),
                "mm"
            );
            let ys = r.read_var_f64("y_world").unwrap();
            let nx = field.grid.nx;
            (ys[nx / 2], ys[ys.len() - nx + nx / 2])
        };
        assert!(
            top > bottom + 100.0,
            "y {top} at the top, {bottom} at the bottom"
        );
    }
    // A calibration file that is not one, and one made for other images.
    let bad = dir.path().join("broken_cal.toml");
    std::fs::write(&bad, "method = \"homography\"\n").unwrap();
    let out = dir.path().join("never.nc");
    let (ok, code, stderr) = piv_command(&[
        pa.as_os_str(),
        pb.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--calib".as_ref(),
        bad.as_os_str(),
    ]);
    assert!(!ok && code == Some(2), "{code:?} {stderr}");
    assert!(
        stderr.contains("broken_cal.toml") && stderr.contains("not a tecpiv calibration"),
        "{stderr}"
    );
    let small = dir.path().join("small.png");
    write_image(
        &small,
        &Image::from_vec(400, 300, vec![0.0; 120_000]).unwrap(),
        BitDepth::U8,
    )
    .unwrap();
    let (ok, _, stderr) = piv_command(&[
        small.as_os_str(),
        small.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--calib".as_ref(),
        cal_path.as_os_str(),
    ]);
    assert!(!ok, "{stderr}");
    assert!(
        stderr.contains("small.png") && stderr.contains("cal.toml") && stderr.contains("800×600"),
        "{stderr}"
    );
    assert!(!out.exists());
}
