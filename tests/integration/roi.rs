//! Regions of interest that follow the model, and static masks, against analytic motion and
//! geometry.

use tecpiv::cumulative::Track;
use tecpiv::field::{Status, VectorField};
use tecpiv::grid::{Grid, GridSpec, Roi};
use tecpiv::image::Image;
use tecpiv::image_io::{write_image, BitDepth};
use tecpiv::roi::{apply_mask, AdvectedPolygon, AdvectedRect, PixelMask, Polygon};
use tecpiv::synth::{exact_field, Axis, Flow};

fn grid() -> Grid {
    Grid::new(&GridSpec::square(32, 16), 256, 256).unwrap()
}

/// u = a·(x − cx), v = b·(y − cy) on the grid: shortening along x, thickening along y.
fn linear(grid: Grid, a: f64, b: f64, cx: f64, cy: f64) -> VectorField {
    let mut f = VectorField::zeros(grid);
    for iy in 0..grid.ny {
        for ix in 0..grid.nx {
            let k = f.index(ix, iy);
            f.u[k] = (a * (grid.x(ix) - cx)) as f32;
            f.v[k] = (b * (grid.y(iy) - cy)) as f32;
        }
    }
    f
}

/// Checks the rectangle's edges (x0, y0, x1, y1) against `want` within `tol` px.
fn assert_edges(r: &AdvectedRect, want: (f64, f64, f64, f64), tol: f64) {
    let got = (r.x0, r.y0, r.x1, r.y1);
    for (g, w) in [
        (got.0, want.0),
        (got.1, want.1),
        (got.2, want.2),
        (got.3, want.3),
    ] {
        assert!((g - w).abs() < tol, "{got:?} vs {want:?}");
    }
}

#[test]
fn rectangle_edges_follow_uniform_and_shortening_flows() {
    let mut r = AdvectedRect::new(60.0, 70.0, 180.0, 150.0).unwrap();
    let inc = exact_field(&Flow::Uniform { u: 0.7, v: -0.3 }, &grid());
    for _ in 0..20 {
        r.advance(&inc).unwrap();
    }
    let want = (60.0 + 14.0, 70.0 - 6.0, 180.0 + 14.0, 150.0 - 6.0);
    assert_edges(&r, want, 1e-4);

    // Each edge moves with the normal displacement at its own position: after n steps an edge
    // at x sits at cx + (x − cx)·(1 + a)ⁿ.
    let (a, b, cx, cy) = (-0.01, 0.006, 128.0, 100.0);
    let inc = linear(grid(), a, b, cx, cy);
    let mut r = AdvectedRect::new(40.0, 60.0, 200.0, 140.0).unwrap();
    let n = 30;
    for _ in 0..n {
        r.advance(&inc).unwrap();
    }
    let at = |x0: f64, c: f64, s: f64| c + (x0 - c) * (1.0 + s).powi(n);
    let want = (
        at(40.0, cx, a),
        at(60.0, cy, b),
        at(200.0, cx, a),
        at(140.0, cy, b),
    );
    assert_edges(&r, want, 1e-3);
    assert_eq!(r.stalled(), 0);
}

/// In a shear zone across y (u varies with y, v = 0), the left and right edges move with the
/// mean of u along them: the integral of the erf profile, here by a fine analytic quadrature.
#[test]
fn rectangle_in_a_shear_zone_moves_with_the_mean_normal_displacement() {
    let flow = Flow::ShearZone {
        centre: 128.0,
        width: 120.0,
        v_left: 0.0,
        v_right: 1.0,
        axis: Axis::Y,
    };
    let inc = exact_field(&flow, &grid());
    let mut r = AdvectedRect::new(50.0, 60.0, 150.0, 200.0).unwrap();
    r.advance(&inc).unwrap();
    let mean: f64 = (0..=14000)
        .map(|i| flow.displacement(0.0, 60.0 + i as f64 * 0.01).0)
        .sum::<f64>()
        / 14001.0;
    assert!(
        (r.x0 - (50.0 + mean)).abs() < 0.01,
        "{} vs {}",
        r.x0,
        50.0 + mean
    );
    assert!((r.x1 - (150.0 + mean)).abs() < 0.01);
    assert!((r.y0 - 60.0).abs() < 1e-6 && (r.y1 - 200.0).abs() < 1e-6);
}

#[test]
fn rectangle_masks_and_gives_the_next_roi() {
    let r = AdvectedRect::from_roi(&Roi {
        x0: 40,
        y0: 50,
        x1: 200,
        y1: 180,
    })
    .unwrap();
    assert_eq!((r.x0, r.y0, r.x1, r.y1), (39.5, 49.5, 199.5, 179.5));
    assert_eq!(
        r.to_roi(256, 256).unwrap(),
        Roi {
            x0: 40,
            y0: 50,
            x1: 200,
            y1: 180
        }
    );
    let g = grid();
    let mut f = exact_field(&Flow::Uniform { u: 1.0, v: 0.0 }, &g);
    let masked = r.apply(&mut f).unwrap();
    // Vector centres are at 15.5 + 16·i: inside x ∈ [39.5, 199.5] are i = 2..=11 (10 of 15),
    // inside y ∈ [49.5, 179.5] are i = 3..=10 (8 of 15).
    assert_eq!(masked, 15 * 15 - 10 * 8);
    let k = f.index(0, 0);
    assert_eq!(f.status[k], Status::Masked);
    assert!(f.u[k].is_nan());
    assert_eq!(f.status[f.index(5, 5)], Status::Valid);
    assert!(AdvectedRect::new(10.0, 0.0, 5.0, 1.0).is_err());
    let far = AdvectedRect::new(300.0, 300.0, 310.0, 310.0).unwrap();
    assert!(far.to_roi(256, 256).is_err());
}

/// A polygon in a solid rotation: every vertex stays on its exact circle (Flow::advect) and the
/// area is preserved; in a shear zone the vertices follow the exact paths and the area of a
/// simple shear is preserved too.
#[test]
fn polygon_vertices_follow_exact_paths() {
    let flow = Flow::SolidRotation {
        cx: 128.0,
        cy: 128.0,
        angle_rad: 0.01,
    };
    let start = Polygon::parse("90,100; 170,95; 160,160; 120,140; 100,170").unwrap();
    let mut p = AdvectedPolygon::new(&start);
    let inc = exact_field(&flow, &grid());
    for _ in 0..60 {
        p.advance(&inc).unwrap();
    }
    let now = p.polygon().unwrap();
    for (v, s) in now.vertices().iter().zip(start.vertices()) {
        let e = flow.advect(s.0, s.1, 60);
        assert!((v.0 - e.0).hypot(v.1 - e.1) < 2e-3, "{v:?} vs {e:?}");
    }
    assert!((now.area() - start.area()).abs() < 1e-3 * start.area());
    assert!(p.tracks().iter().all(|t| *t == Track::Tracking));

    let flow = Flow::ShearZone {
        centre: 128.0,
        width: 150.0,
        v_left: -0.5,
        v_right: 0.5,
        axis: Axis::X,
    };
    let start = Polygon::parse("80,90; 180,90; 180,170; 80,170")
        .unwrap()
        .densified(10.0)
        .unwrap();
    assert_eq!(start.vertices().len(), 36);
    let mut p = AdvectedPolygon::new(&start);
    let fine = Grid::new(&GridSpec::square(16, 8), 256, 256).unwrap();
    let inc = exact_field(&flow, &fine);
    for _ in 0..40 {
        p.advance(&inc).unwrap();
    }
    let now = p.polygon().unwrap();
    let worst = now
        .vertices()
        .iter()
        .zip(start.vertices())
        .map(|(v, s)| {
            let e = flow.advect(s.0, s.1, 40);
            (v.0 - e.0).hypot(v.1 - e.1)
        })
        .fold(0.0, f64::max);
    assert!(worst < 0.01, "worst vertex {worst} px from its exact path");
    // Vertical edges stay put and each vertex moves along y only: the area is unchanged.
    assert!((now.area() - start.area()).abs() < 1e-3 * start.area());
    let mut f = exact_field(&flow, &fine);
    let n = p.apply(&mut f).unwrap();
    let inside = f.status.iter().filter(|s| **s == Status::Valid).count();
    assert_eq!(n + inside, fine.len());
    assert!(inside > 0 && n > 0);
}

#[test]
fn vertices_leaving_the_field_are_flagged() {
    let start = Polygon::parse("20,20; 60,20; 60,60").unwrap();
    let mut p = AdvectedPolygon::new(&start);
    let inc = exact_field(&Flow::Uniform { u: -2.0, v: 0.0 }, &grid());
    for _ in 0..10 {
        p.advance(&inc).unwrap();
    }
    // Vector positions start at x = 15.5: the vertex at x = 20 is outside at increment 3.
    assert_eq!(p.tracks()[0], Track::Left { pair: 3 });
    assert_eq!(p.tracks()[1], Track::Tracking);
    assert_eq!(p.polygon().unwrap().vertices()[0], (14.0, 20.0));
}

#[test]
fn polygon_mask_counts_pixels_and_window_fractions() {
    let poly = Polygon::parse("10.5,20.5; 50.5,20.5; 50.5,40.5; 10.5,40.5").unwrap();
    let m = PixelMask::from_polygon(64, 64, &poly, false);
    // Pixel centres inside: columns 11..=50, rows 21..=40.
    assert_eq!(m.count(), 40 * 20);
    assert!(m.is_masked(11, 21) && m.is_masked(50, 40));
    assert!(!m.is_masked(10, 21) && !m.is_masked(51, 30) && !m.is_masked(20, 41));
    let outside = PixelMask::from_polygon(64, 64, &poly, true);
    assert_eq!(outside.count(), 64 * 64 - 800);

    let g = Grid::new(&GridSpec::square(16, 8), 64, 64).unwrap();
    let fr = m.window_fractions(&g).unwrap();
    for (k, got) in fr.iter().enumerate() {
        let (c0, r0) = g.window_origin(k);
        let cols = (c0.max(11)..(c0 + 16).min(51)).len();
        let rows = (r0.max(21)..(r0 + 16).min(41)).len();
        let want = (cols * rows) as f64 / 256.0;
        assert!((got - want).abs() < 1e-12, "window {k}: {got} vs {want}");
    }
    let mut f = VectorField::zeros(g);
    let n = m.apply(&mut f, 0.5).unwrap();
    assert_eq!(n, fr.iter().filter(|&&x| x > 0.5).count());
    assert!(n > 0);
    assert!(m.apply(&mut f, 1.5).is_err());
    let other = Grid::new(&GridSpec::square(16, 8), 80, 64).unwrap();
    assert!(m.window_fractions(&other).is_err());
}

#[test]
fn mask_image_non_zero_is_masked() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mask.png");
    // Columns below 100 are masked (value 255), a stripe of value 1 at rows 200..210 too.
    let (w, h) = (256, 256);
    let mut img = Image::zeros(w, h);
    for i in 0..h {
        for j in 0..w {
            if j < 100 || (200..210).contains(&i) {
                img.data[i * w + j] = if j < 100 { 255.0 } else { 1.0 };
            }
        }
    }
    write_image(&path, &img, BitDepth::U8).unwrap();
    let m = PixelMask::from_image(&path).unwrap();
    assert_eq!(m.count(), 100 * 256 + 156 * 10);
    let mut f = exact_field(&Flow::Uniform { u: 1.0, v: 1.0 }, &grid());
    let n = m.apply(&mut f, 0.5).unwrap();
    // Windows cover columns 16·i .. 16·i + 32: more than half below 100 for i ≤ 5 (6 columns
    // of vectors; i = 6 has 4 such columns and at most 28 × 10 stripe pixels).
    assert_eq!(n, 6 * 15);
    assert_eq!(f.status[f.index(5, 7)], Status::Masked);
    assert_eq!(f.status[f.index(6, 12)], Status::Valid);
    let mut f = exact_field(&Flow::Uniform { u: 1.0, v: 1.0 }, &grid());
    let any = m.apply(&mut f, 0.0).unwrap();
    // Any masked pixel: columns i ≤ 6 (16·6 < 100) and the rows whose windows touch 200..210.
    let rows_touching = (0..15)
        .filter(|i| 16 * i < 210 && 16 * i + 32 > 200)
        .count();
    assert_eq!(any, 7 * 15 + (15 - 7) * rows_touching);

    let missing = dir.path().join("nothing.png");
    let err = PixelMask::from_image(&missing).unwrap_err();
    assert!(err.to_string().contains("nothing.png"), "{err}");
    let mut f = VectorField::zeros(grid());
    assert!(apply_mask(&mut f, &[true; 3]).is_err());
}
