//! Cumulative series of calibrated pairs correlated as taken (frames not rectified): the
//! increments are in mm through a perspective map, the series goes back to pixels through the
//! calibration's exact inverse, and the cumulative fields come out in mm in board axes.

use crate::board_common;

use crate::bin::{command, succeed};
use std::path::Path;
use tecpiv::calibration::homography::Homography;
use tecpiv::calibration::physical::PixelSpace;
use tecpiv::calibration::Calibration;
use tecpiv::cumulative::{Cumulative, SeriesOptions};
use tecpiv::field::{Space, Status, VectorField};
use tecpiv::grid::{Grid, GridSpec};

const WIDTH: usize = 420;
const HEIGHT: usize = 330;

/// A perspective view of the board plane, world (mm, y up) → camera pixels: the image scale
/// varies from 0.81 to 1.31 px/mm over the vectors of a 32 px grid.
fn board_view() -> Homography {
    Homography([1.2, 0.1, 60.0, 0.05, -1.2, 250.0, 6e-4, -3e-4, 1.0])
}

/// The increment of a board motion `d(X)` (mm) on a grid over the source images, as the pair
/// pipeline makes it: the exact pixel displacement of the material at each vector, converted
/// by the calibration (d_mm = W(x + d_px) − W(x)).
fn board_increment(
    cal: &Calibration,
    grid: &Grid,
    d: &dyn Fn([f64; 2]) -> [f64; 2],
) -> VectorField {
    let mut f = VectorField::zeros(*grid);
    for iy in 0..grid.ny {
        for ix in 0..grid.nx {
            let k = f.index(ix, iy);
            let x = [grid.x(ix), grid.y(iy)];
            let w = cal.model.to_world(x).unwrap();
            let m = d(w);
            let p = cal
                .model
                .to_image_exact([w[0] + m[0], w[1] + m[1]], None)
                .unwrap();
            f.u[k] = (p[0] - x[0]) as f32;
            f.v[k] = (p[1] - x[1]) as f32;
        }
    }
    f.delta_t = Some(0.5);
    cal.to_physical_in(&mut f, PixelSpace::Source).unwrap();
    f
}

/// Eulerian and Lagrangian totals at every vector, and the deformation gradient.
type Totals = (Vec<[f64; 2]>, Vec<[f64; 2]>, [[f64; 2]; 2]);

/// A cumulative displacement to check: name, u, v, which vectors count.
type Case<'a> = (&'a str, Vec<f32>, Vec<f32>, &'a dyn Fn(usize) -> bool);

/// Vectors at least `margin` vectors from the edges.
fn inner(grid: &Grid, margin: usize) -> Vec<usize> {
    (0..grid.len())
        .filter(|&k| grid.inside(k, margin))
        .collect()
}

/// Board positions of a physical field.
fn board_positions(f: &VectorField) -> (Vec<f64>, Vec<f64>) {
    let Space::Physical(p) = &f.space else {
        panic!("not physical");
    };
    (p.x.clone(), p.y.clone())
}

/// Exact increments of three homogeneous board motions through the series: the cumulative
/// fields are the analytic ones in mm and board axes. Bounds: the Eulerian sum adds f32 mm
/// increments (1e-6 mm each); the Lagrangian points sample the pixel increment between
/// vectors, which through the perspective is not linear in pixels (bicubic, bilinear beside
/// the edges where the stretch takes the outer points: ≈ 4e-4 mm found, bound 1e-3 mm); the
/// board gradients are exact for a displacement affine on the board, so F and the strains
/// carry only those errors over a ≈ 13 mm spacing (≈ 1e-4 found, bound 5e-4).
#[test]
fn homogeneous_board_motions_give_their_analytic_cumulative_fields() {
    let dir = tempfile::tempdir().unwrap();
    let cal =
        board_common::board_calibration(&dir.path().join("cal.toml"), &board_view(), WIDTH, HEIGHT);
    let grid = Grid::new(&GridSpec::square(32, 16), WIDTH, HEIGHT).unwrap();
    let options = SeriesOptions {
        calibration: Some(cal.clone()),
        ..SeriesOptions::default()
    };
    let n = 6;
    let (m, gamma, eps) = ([1.37, -0.83], 0.01, 0.02);
    type Motion = Box<dyn Fn([f64; 2]) -> [f64; 2]>;
    let motions: [(&str, Motion); 3] = [
        ("uniform", Box::new(move |_| m)),
        ("shear", Box::new(move |w| [gamma * (w[1] - 75.0), 0.0])),
        ("stretch", Box::new(move |w| [eps * (w[0] - 120.0), 0.0])),
    ];
    for (name, d) in motions {
        let inc = board_increment(&cal, &grid, &*d);
        let mut state = Cumulative::new(&grid, &options);
        let mut last = None;
        for _ in 0..n {
            last = Some(state.push(inc.clone()).unwrap());
        }
        let last = last.unwrap();
        let (xs, ys) = board_positions(&last);
        let get = |e: &str| last.extra(e).unwrap().values.clone();
        for e in ["u_eul", "v_eul", "u_lag", "v_lag", "path_length"] {
            assert_eq!(last.extra(e).unwrap().units, "mm", "{name}: {e}");
        }
        let nf = n as f64;
        // Analytic Eulerian (sum at the fixed board point) and Lagrangian totals, and F.
        let (eul, lag, f): Totals = match name {
            "uniform" => (
                vec![[nf * m[0], nf * m[1]]; grid.len()],
                vec![[nf * m[0], nf * m[1]]; grid.len()],
                [[1.0, 0.0], [0.0, 1.0]],
            ),
            "shear" => {
                let t: Vec<[f64; 2]> = ys.iter().map(|y| [nf * gamma * (y - 75.0), 0.0]).collect();
                (t.clone(), t, [[1.0, nf * gamma], [0.0, 1.0]])
            }
            _ => (
                xs.iter().map(|x| [nf * eps * (x - 120.0), 0.0]).collect(),
                xs.iter()
                    .map(|x| [((1.0 + eps).powi(n) - 1.0) * (x - 120.0), 0.0])
                    .collect(),
                [[(1.0 + eps).powi(n), 0.0], [0.0, 1.0]],
            ),
        };
        let (ue, ve, ul, vl) = (get("u_eul"), get("v_eul"), get("u_lag"), get("v_lag"));
        let (mut worst_eul, mut worst_lag, mut worst_f, mut followed) = (0.0f64, 0.0f64, 0.0f64, 0);
        for k in inner(&grid, 2) {
            let e = (f64::from(ue[k]) - eul[k][0]).hypot(f64::from(ve[k]) - eul[k][1]);
            worst_eul = worst_eul.max(e);
            if ul[k].is_finite() {
                followed += 1;
                let e = (f64::from(ul[k]) - lag[k][0]).hypot(f64::from(vl[k]) - lag[k][1]);
                worst_lag = worst_lag.max(e);
                for (var, want) in [
                    ("f_xx", f[0][0]),
                    ("f_xy", f[0][1]),
                    ("f_yx", f[1][0]),
                    ("f_yy", f[1][1]),
                ] {
                    let got = f64::from(last.extra(var).unwrap().values[k]);
                    worst_f = worst_f.max((got - want).abs());
                }
            }
        }
        eprintln!(
            "{name}: worst Eulerian error {worst_eul:.2e} mm, Lagrangian {worst_lag:.2e} mm \
             ({followed} points followed), F {worst_f:.2e}"
        );
        assert!(followed > grid.len() / 3, "{name}: {followed} followed");
        assert!(worst_eul < 1e-4, "{name}: Eulerian {worst_eul} mm");
        assert!(worst_lag < 1e-3, "{name}: Lagrangian {worst_lag} mm");
        assert!(worst_f < 5e-4, "{name}: F off by {worst_f}");
        // The Eulerian strain of the mm total, board axes (y up, counterclockwise vorticity).
        let k = last.index(grid.nx / 2, grid.ny / 2);
        let at = |e: &str| f64::from(last.extra(e).unwrap().values[k]);
        let (exx, exy, omega) = match name {
            "uniform" => (0.0, 0.0, 0.0),
            "shear" => (0.0, nf * gamma / 2.0, -nf * gamma),
            _ => (nf * eps, 0.0, 0.0),
        };
        for (e, want) in [("eul_exx", exx), ("eul_exy", exy), ("eul_omega", omega)] {
            assert!(
                (at(e) - want).abs() < 1e-4,
                "{name}: {e} {} ≠ {want}",
                at(e)
            );
        }
        assert_eq!(last.extra("eul_exx").unwrap().units, "1");
        if name == "shear" {
            // A dextral shear on the board turns material clockwise: negative with y up.
            let theta = (-nf * gamma).atan2(2.0).to_degrees();
            assert!((at("rotation") - theta).abs() < 1e-3, "{}", at("rotation"));
            let e = last.extra("rotation").unwrap();
            assert!(e.long_name.contains("counterclockwise"), "{}", e.long_name);
        }
        if name == "uniform" {
            // The path of a point is its straight board displacement.
            let p = f64::from(get("path_length")[k]);
            assert!((p - nf * m[0].hypot(m[1])).abs() < 1e-3, "path {p}");
        }
        assert!(last.status.iter().all(|s| *s == Status::Valid));
    }
    // Why the Eulerian total is the sum of the mm increments: the pixel sum N·d_px at a fixed
    // point, mapped through W, is not N·m under a perspective (the map's curvature).
    let mut naive: f64 = 0.0;
    for k in inner(&grid, 2) {
        let x = [grid.x(k % grid.nx), grid.y(k / grid.nx)];
        let w = cal.model.to_world(x).unwrap();
        let p = cal
            .model
            .to_image_exact([w[0] + m[0], w[1] + m[1]], None)
            .unwrap();
        let q = [
            x[0] + n as f64 * (p[0] - x[0]),
            x[1] + n as f64 * (p[1] - x[1]),
        ];
        let wq = cal.model.to_world(q).unwrap();
        let e = (wq[0] - w[0] - n as f64 * m[0]).hypot(wq[1] - w[1] - n as f64 * m[1]);
        naive = naive.max(e);
    }
    eprintln!("a mapped pixel sum would be off by up to {naive:.3} mm");
    assert!(naive > 0.01, "{naive}");
    // Without the calibration such increments are refused, as before.
    let inc = board_increment(&cal, &grid, &|_| m);
    let err = Cumulative::new(&grid, &SeriesOptions::default())
        .push(inc.clone())
        .unwrap_err()
        .to_string();
    assert!(err.contains("rectified"), "{err}");
    // An increment from another calibration's map is named as such.
    let mut moved = inc;
    if let Space::Physical(p) = &mut moved.space {
        p.x.iter_mut().for_each(|x| *x += 0.5);
    }
    let err = Cumulative::new(&grid, &options)
        .push(moved)
        .unwrap_err()
        .to_string();
    assert!(err.contains("not made with this calibration"), "{err}");
}

/// Runs `tecpiv run` on a project of the frames in `dir` correlated as taken and reads the
/// series back.
fn run_series(dir: &Path) -> tecpiv::output::Series {
    let project = board_common::write_series_project(dir, "series.toml", false);
    succeed(
        command()
            .args(["run", "--backend", "cpu", "--threads", "1"])
            .arg(&project),
    );
    tecpiv::output::read_series(&dir.join("out/series.nc")).unwrap()
}

/// Local image scale at each vector of a physical field, mm per px (√|det J| of the map).
fn mm_per_px(cal: &Calibration, grid: &Grid) -> Vec<f64> {
    (0..grid.len())
        .map(|k| {
            let j = cal
                .model
                .world_jacobian([grid.x(k % grid.nx), grid.y(k / grid.nx)])
                .unwrap();
            (j[0][0] * j[1][1] - j[0][1] * j[1][0]).abs().sqrt()
        })
        .collect()
}

/// Particles moved by a uniform board translation, seen through the perspective and
/// correlated as taken: the series' Eulerian and Lagrangian totals in mm are N × the motion.
#[test]
fn as_taken_series_accumulates_the_board_motion_in_mm() {
    let dir = tempfile::tempdir().unwrap();
    let cal =
        board_common::board_calibration(&dir.path().join("cal.toml"), &board_view(), WIDTH, HEIGHT);
    // About (1.1, 0.7) px per pair; y up: the particles rise.
    let shift = [0.93, 0.61];
    let n = 5;
    board_common::write_board_frames(
        dir.path(),
        &cal,
        &|w, t| [w[0] + t * shift[0], w[1] + t * shift[1]],
        n,
        0x2545_F491_4F6C_DD1D,
    );
    let series = run_series(dir.path());
    let last = board_common::last_field_in_mm(&series, n);
    let pairs = (n - 1) as f64;
    let want = [pairs * shift[0], pairs * shift[1]];
    let scale = mm_per_px(&cal, &last.grid);
    let (lo, hi) = scale
        .iter()
        .fold((f64::MAX, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    eprintln!(
        "image scale {:.3} to {:.3} px/mm over the grid",
        1.0 / hi,
        1.0 / lo
    );
    let get = |name: &str| last.extra(name).unwrap().values.clone();
    let keep = inner(&last.grid, 1);
    let missing = get("eul_missing");
    let total = keep.len();
    // PIV on these images (tests/integration/calibration.rs, tests/integration/batch.rs): a 3-point-fit bias up to
    // ~0.03 px per pair and ~0.03 px rms random per pair and component. Over 4 pairs, in px
    // of the local scale: a mean bias under 0.12 px; per vector that bias plus 2.15 σ of
    // 0.06 px (90th percentile of a 2-D normal), under 0.3 px. Mapping the pixel sum through
    // W instead of summing mm would be off by the map's curvature (≈ 0.015 px here, under the
    // noise; 0.055 mm after 6 larger steps in the exact test above),
    // a missing y flip by 2 × 2.4 mm, a uniform scale instead of the map by up to 25 %.
    let eul_ok = |k: usize| missing[k] == 0.0;
    let all = |_: usize| true;
    let cases: [Case; 2] = [
        ("eulerian", get("u_eul"), get("v_eul"), &eul_ok),
        ("lagrangian", get("u_lag"), get("v_lag"), &all),
    ];
    for (name, u, v, usable) in cases {
        let ok: Vec<usize> = keep
            .iter()
            .copied()
            .filter(|&k| usable(k) && u[k].is_finite() && v[k].is_finite())
            .collect();
        let mean = |w: &[f32], t: f64| {
            ok.iter()
                .map(|&k| (f64::from(w[k]) - t) / scale[k])
                .sum::<f64>()
                / ok.len() as f64
        };
        let mut err: Vec<f64> = ok
            .iter()
            .map(|&k| (f64::from(u[k]) - want[0]).hypot(f64::from(v[k]) - want[1]) / scale[k])
            .collect();
        err.sort_by(f64::total_cmp);
        let (bias, p90) = (
            mean(&u, want[0]).hypot(mean(&v, want[1])),
            err[err.len() * 9 / 10],
        );
        eprintln!(
            "{name}: {} of {total} vectors, mean error ({:.4}, {:.4}) px, 90th percentile \
             {p90:.4} px, worst {:.4} px; want ({:.3}, {:.3}) mm",
            ok.len(),
            mean(&u, want[0]),
            mean(&v, want[1]),
            err[err.len() - 1],
            want[0],
            want[1]
        );
        assert!(
            ok.len() * 10 >= total * 8,
            "{name}: {} of {total}",
            ok.len()
        );
        assert!(bias < 0.03 * pairs, "{name}: mean error {bias} px");
        assert!(p90 < 0.3, "{name}: 90th percentile {p90} px");
    }
    // No strain, F = I in board axes.
    for name in ["eul_exy", "eul_omega", "f_xy", "f_yx"] {
        let v = get(name);
        let mut a: Vec<f32> = keep
            .iter()
            .filter(|&&k| v[k].is_finite())
            .map(|&k| v[k].abs())
            .collect();
        a.sort_by(f32::total_cmp);
        eprintln!("{name}: median |{}|", a[a.len() / 2]);
        assert!(a[a.len() / 2] < 0.01, "{name}: median |{}|", a[a.len() / 2]);
    }
}

/// A simple shear on the board (X moves by γ·(Y − 75 mm) per pair), correlated as taken: the
/// series' finite strain in board axes is the analytic F = [[1, Nγ], [0, 1]].
#[test]
fn as_taken_series_measures_a_board_simple_shear() {
    let dir = tempfile::tempdir().unwrap();
    let cal =
        board_common::board_calibration(&dir.path().join("cal.toml"), &board_view(), WIDTH, HEIGHT);
    let gamma = 0.008;
    let n = 5;
    board_common::write_board_frames(
        dir.path(),
        &cal,
        &|w, t| [w[0] + t * gamma * (w[1] - 75.0), w[1]],
        n,
        0x2545_F491_4F6C_DD1D,
    );
    let series = run_series(dir.path());
    let last = &series.fields[n - 2];
    let pairs = (n - 1) as f64;
    let keep = inner(&last.grid, 2);
    let median = |name: &str| {
        let v = &last.extra(name).unwrap().values;
        let mut a: Vec<f64> = keep
            .iter()
            .filter(|&&k| v[k].is_finite())
            .map(|&k| f64::from(v[k]))
            .collect();
        a.sort_by(f64::total_cmp);
        (a[a.len() / 2], a.len())
    };
    let report = [
        ("f_xx", 1.0),
        ("f_xy", pairs * gamma),
        ("f_yx", 0.0),
        ("f_yy", 1.0),
        ("eul_exy", pairs * gamma / 2.0),
        ("eul_omega", -pairs * gamma),
    ];
    for (name, want) in report {
        let (got, count) = median(name);
        eprintln!("{name}: median {got:.5} over {count} vectors, exact {want:.5}");
        // Gradient noise per vector: ~0.03 px per pair over a 16 px step, accumulated over
        // 4 pairs, ≈ 0.004 at one vector; the median of hundreds is far closer. A map with
        // the y flip wrong would give −Nγ (bound: 2 % of Nγ).
        assert!(count > 100, "{name}: {count}");
        assert!(
            (got - want).abs() < 0.02 * pairs * gamma,
            "{name}: median {got}, exact {want}"
        );
    }
    // γ_max is a magnitude: noise in the other components only adds to it (by about
    // σ²/(2Nγ) at one vector), so it is shown, not held to the same bound.
    let g = pairs * gamma;
    eprintln!(
        "gamma_max: median {:.5}, exact {:.5}",
        median("gamma_max").0,
        g * (4.0 + g * g).sqrt() / 2.0
    );
}
