//! Figures: Rankine and shear-zone figures from measured fields, the documented colour blend
//! at known pixels (recomputed here from analytic fields and a naive area average), profile
//! CSVs against analytic linear fields, exact synthetic values, animations and bad input.

use std::path::Path;
use tecpiv::correlate::{self, cpu::CpuEngine, CorrelationSettings};
use tecpiv::derivatives;
use tecpiv::field::{Status, VectorField};
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::image::Image;
use tecpiv::render::{
    animate, render, render_to_png, write_profile, AnimationSettings, MapKind, ProfileSettings,
    RenderSettings,
};
use tecpiv::synth::{exact_field, render_pair, Axis, Flow, ParticleSettings};

fn read_rgb(path: &Path) -> image::RgbImage {
    image::open(path).expect("a readable PNG").to_rgb8()
}

/// Correlated field of a synthetic pair with derivatives, and frame A.
fn measured(flow: &Flow, size: usize, seed: u64) -> (VectorField, Image) {
    let (a, b) = render_pair(size, size, &ParticleSettings::default(), flow, seed);
    let grid = Grid::new(&GridSpec::square(32, 16), size, size).unwrap();
    let mut f = correlate::run(
        &CpuEngine::new(),
        &a,
        &b,
        &grid,
        &CorrelationSettings::default(),
    )
    .unwrap();
    derivatives::compute(&mut f, None, None).unwrap();
    (f, a)
}

/// Figure pixel (X, Y) of the plot ↔ image point at its centre (the documented mapping).
fn image_point(
    fig_plot: (usize, usize),
    img: (usize, usize),
    col: usize,
    row: usize,
) -> (f64, f64) {
    let (pw, ph) = fig_plot;
    (
        (col as f64 + 0.5) * img.0 as f64 / pw as f64 - 0.5,
        (row as f64 + 0.5) * img.1 as f64 / ph as f64 - 0.5,
    )
}

#[test]
fn rankine_and_shear_zone_figures_are_produced() {
    let dir = tempfile::tempdir().unwrap();
    let rankine = Flow::rankine((128.0, 128.0), 64.0, 2.0);
    let (field, a) = measured(&rankine, 256, 1);
    let path = dir.path().join("rankine.png");
    let settings = RenderSettings {
        show: "omega".into(),
        width: 700,
        ..RenderSettings::default()
    };
    let fig = render_to_png(&field, Some(&a), &settings, &path).unwrap();
    let png = read_rgb(&path);
    assert_eq!(
        (png.width() as usize, png.height() as usize),
        (fig.canvas.width(), fig.canvas.height())
    );
    // A counter-clockwise vortex on screen has negative omega (dv/dx − du/dy, y down) in its
    // core: the diverging map is symmetric and the core is blue (b > r) near the centre.
    assert_eq!(fig.map.kind, MapKind::Diverging);
    assert_eq!(fig.map.lo, -fig.map.hi);
    let plot = fig.plot;
    let (cx, cy) = (plot.x + plot.w / 2 + 3, plot.y + plot.h / 2 + 3);
    let mut blue = 0;
    for dy in 0..6 {
        for dx in 0..6 {
            let p = png.get_pixel((cx + dx * 3) as u32, (cy + dy * 3) as u32);
            blue += usize::from(p[2] > p[0] + 10);
        }
    }
    assert!(blue >= 24, "core not blue: {blue} of 36");
    let plan = fig.vectors.expect("arrows drawn");
    assert!(plan.stride.0 >= 1 && fig.reference.is_some());
    let black = png.pixels().filter(|p| p.0 == [0, 0, 0]).count();
    assert!(black > 500, "arrows, text and axes are black: {black}");

    let shear = Flow::ShearZone {
        centre: 128.0,
        width: 96.0,
        v_left: 0.0,
        v_right: 3.0,
        axis: Axis::X,
    };
    let (field, a) = measured(&shear, 256, 2);
    let path = dir.path().join("shear.png");
    let settings = RenderSettings {
        show: "exy".into(),
        width: 700,
        vectors: Some(0),
        map: MapKind::Diverging,
        ..RenderSettings::default()
    };
    let fig = render_to_png(&field, Some(&a), &settings, &path).unwrap();
    let png = read_rgb(&path);
    let plot = fig.plot;
    // Positive shear in the zone is red; towards the sides the colour fades to near-white.
    let column = |x_img: f64| -> (f64, f64) {
        let col = plot.x + ((x_img + 0.5) / 256.0 * plot.w as f64) as usize;
        let (mut r, mut b) = (0.0, 0.0);
        for row in plot.y + plot.h / 4..plot.y + 3 * plot.h / 4 {
            let p = png.get_pixel(col as u32, row as u32);
            r += f64::from(p[0]);
            b += f64::from(p[2]);
        }
        (r, b)
    };
    let (r, b) = column(128.0);
    assert!(r > 1.3 * b, "zone centre red: r {r}, b {b}");
    let (r_side, b_side) = column(24.0);
    assert!(
        (r_side - b_side).abs() < 0.1 * r_side,
        "side neutral: {r_side} {b_side}"
    );
}

/// A field linear in x and y with an extra quantity q, and a ramp image.
fn linear_case() -> (VectorField, Image, impl Fn(f64, f64) -> f64) {
    let (w, h) = (640, 480);
    let grid = Grid::new(&GridSpec::square(32, 16), w, h).unwrap();
    let q = |x: f64, y: f64| 0.004 * (x - 300.0) - 0.003 * (y - 200.0);
    let mut f = VectorField::zeros(grid);
    let mut values = Vec::new();
    for k in 0..f.len() {
        let (x, y) = (grid.x(k % grid.nx), grid.y(k / grid.nx));
        f.u[k] = (0.5 + 0.002 * x) as f32;
        f.v[k] = (-0.25 + 0.003 * y) as f32;
        values.push(q(x, y) as f32);
    }
    f.set_extra("q", "1/pair", "a linear test quantity", values);
    let img = Image::from_vec(
        w,
        h,
        (0..w * h)
            .map(|i| (i % w) as f32 * 0.7 + (i / w) as f32 * 0.4 + ((i * 7919) % 13) as f32)
            .collect(),
    )
    .unwrap();
    (f, img, q)
}

/// Naive area average of `img` over the footprint of figure pixel (col, row).
fn footprint_mean(img: &Image, plot: (usize, usize), col: usize, row: usize) -> f64 {
    let (sx, sy) = (
        img.width as f64 / plot.0 as f64,
        img.height as f64 / plot.1 as f64,
    );
    let (x0, x1) = (col as f64 * sx, (col + 1) as f64 * sx);
    let (y0, y1) = (row as f64 * sy, (row + 1) as f64 * sy);
    let (mut sum, mut area) = (0.0, 0.0);
    for i in (y0.floor() as usize)..(y1.ceil() as usize).min(img.height) {
        let wy = (y1.min(i as f64 + 1.0) - y0.max(i as f64)).max(0.0);
        for j in (x0.floor() as usize)..(x1.ceil() as usize).min(img.width) {
            let wx = (x1.min(j as f64 + 1.0) - x0.max(j as f64)).max(0.0);
            sum += wx * wy * f64::from(img.get(j, i));
            area += wx * wy;
        }
    }
    sum / area
}

#[test]
fn colour_at_known_pixels_is_the_documented_blend_of_map_over_grey() {
    let (field, img, q) = linear_case();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("q.png");
    let (alpha, grey_range, limits) = (0.6, (20.0f32, 400.0f32), (-0.8, 0.8));
    let settings = RenderSettings {
        show: "q".into(),
        width: 900,
        limits: Some(limits),
        map: MapKind::Diverging,
        alpha: Some(alpha),
        vectors: Some(0),
        grey_range: Some(grey_range),
        ..RenderSettings::default()
    };
    let fig = render_to_png(&field, Some(&img), &settings, &path).unwrap();
    assert_eq!((fig.map.lo, fig.map.hi), limits);
    let png = read_rgb(&path);
    let plot = fig.plot;
    let g = field.grid;
    let (mut checked, mut exact, mut outside) = (0, 0, 0);
    for row in (2..plot.h - 2).step_by(13) {
        for col in (2..plot.w - 2).step_by(17) {
            let (x, y) = image_point((plot.w, plot.h), (img.width, img.height), col, row);
            let grey =
                ((footprint_mean(&img, (plot.w, plot.h), col, row) - 20.0) / 380.0).clamp(0.0, 1.0);
            let inside = x >= g.x(0) && x <= g.x(g.nx - 1) && y >= g.y(0) && y <= g.y(g.ny - 1);
            let want: [f64; 3] = if inside {
                let t = ((q(x, y) - limits.0) / (limits.1 - limits.0)).clamp(0.0, 1.0);
                let c = colorous::RED_BLUE.eval_continuous(1.0 - t);
                [c.r, c.g, c.b].map(|c| (1.0 - alpha) * 255.0 * grey + alpha * f64::from(c))
            } else {
                outside += 1;
                [255.0 * grey; 3]
            };
            let got = png
                .get_pixel((plot.x + col) as u32, (plot.y + row) as u32)
                .0;
            for ch in 0..3 {
                let diff = (f64::from(got[ch]) - want[ch].round()).abs();
                assert!(
                    diff <= 1.0,
                    "pixel ({col}, {row}) at image ({x:.2}, {y:.2}) channel {ch}: got {got:?}, want {want:?}"
                );
                exact += usize::from(diff == 0.0);
            }
            checked += 1;
        }
    }
    assert!(
        checked > 500 && outside > 20,
        "{checked} pixels, {outside} outside"
    );
    assert!(
        exact as f64 >= 0.97 * (3 * checked) as f64,
        "{exact} of {} channels exact",
        3 * checked
    );
}

#[test]
fn without_an_image_the_map_is_opaque_over_light_grey_and_holes_stay_grey() {
    let (mut field, _, q) = linear_case();
    // A rejected vector leaves a hole where the usable corners carry less than half the weight.
    let hole = field.index(10, 8);
    field.status[hole] = Status::Median;
    let mut settings = RenderSettings {
        show: "q".into(),
        width: 800,
        limits: Some((-1.0, 1.0)),
        map: MapKind::Sequential,
        vectors: Some(0),
        ..RenderSettings::default()
    };
    let fig = render(&field, None, &settings).unwrap();
    assert_eq!(fig.alpha, 1.0);
    let g = field.grid;
    let plot = fig.plot;
    let to_fig = |x: f64, y: f64| {
        (
            plot.x as f64 + (x + 0.5) * plot.w as f64 / g.image_width as f64,
            plot.y as f64 + (y + 0.5) * plot.h as f64 / g.image_height as f64,
        )
    };
    let grey = [(255.0f64 * 0.92).round() as u8; 3];
    let (hx, hy) = to_fig(g.x(10), g.y(8));
    for (x, y) in [(hx, hy), (hx - 4.0, hy), (hx + 0.5, hy + 4.0)] {
        assert_eq!(
            fig.canvas.get(x as usize, y as usize),
            grey,
            "hole at {x},{y}"
        );
    }
    // Half a cell off diagonally, three quarters of the weight is usable: coloured.
    let (x, y) = to_fig(g.x(10) + 8.0, g.y(8) + 8.0);
    assert_ne!(fig.canvas.get(x as usize, y as usize), grey);
    // Away from the hole: the viridis colour of q, opaque.
    let (fx, fy) = to_fig(g.x(3) + 5.0, g.y(3) + 7.0);
    let (col, row) = (fx.floor() as usize, fy.floor() as usize);
    let (xc, yc) = image_point(
        (plot.w, plot.h),
        (g.image_width, g.image_height),
        col - plot.x,
        row - plot.y,
    );
    let c = colorous::VIRIDIS.eval_continuous((q(xc, yc) + 1.0) / 2.0);
    let got = fig.canvas.get(col, row);
    for (a, b) in got.iter().zip([c.r, c.g, c.b]) {
        assert!(
            (i32::from(*a) - i32::from(b)).abs() <= 1,
            "{got:?} vs {:?}",
            [c.r, c.g, c.b]
        );
    }

    // With every vector drawn, the rejected one is a magenta cross, the others black arrows.
    settings.vectors = Some(g.nx);
    let fig = render(&field, None, &settings).unwrap();
    let magenta = |cx: f64, cy: f64| {
        (-5..=5)
            .flat_map(|dy| (-5..=5).map(move |dx| (dx, dy)))
            .filter(|&(dx, dy)| {
                let p = fig
                    .canvas
                    .get((cx + dx as f64) as usize, (cy + dy as f64) as usize);
                p[0] > 150 && p[2] > 150 && p[1] < 100
            })
            .count()
    };
    assert!(
        magenta(hx, hy) >= 6,
        "cross of the rejected vector: {}",
        magenta(hx, hy)
    );
    let (ox, oy) = to_fig(g.x(4), g.y(4));
    assert_eq!(magenta(ox, oy), 0, "valid vectors are not magenta");
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn profile_csv_is_the_field_sampled_along_the_line() {
    let (field, _, q) = linear_case();
    let dir = tempfile::tempdir().unwrap();
    let (csv, png) = (dir.path().join("p.csv"), dir.path().join("p.png"));
    // From inside the vectors' rectangle to beyond its right edge (x(nx−1) = 623.5).
    let (from, to, n) = ((40.0, 50.0), (635.0, 400.0), 57);
    let settings = ProfileSettings {
        from,
        to,
        show: vec!["v".into(), "q".into(), "u".into()],
        samples: n,
        exact: None,
        width: 800,
    };
    write_profile(&field, &settings, &csv, &png).unwrap();
    assert!(read_rgb(&png).width() == 800);
    let (header, rows) = read_csv(&csv);
    assert_eq!(header, ["s", "x", "y", "v", "q", "u"]);
    assert_eq!(rows.len(), n);
    let length = (595.0f64).hypot(350.0);
    let mut beyond = 0;
    for (i, r) in rows.iter().enumerate() {
        let t = i as f64 / (n - 1) as f64;
        let (x, y) = (from.0 + t * (to.0 - from.0), from.1 + t * (to.1 - from.1));
        assert!(
            (r[0] - t * length).abs() < 1e-9 && (r[1] - x).abs() < 1e-9 && (r[2] - y).abs() < 1e-9
        );
        if x > 623.5 + 1e-9 {
            assert!(
                r[3].is_nan() && r[4].is_nan() && r[5].is_nan(),
                "no sample outside: {r:?}"
            );
            beyond += 1;
            continue;
        }
        // Bilinear interpolation is exact for a linear field (values stored as f32).
        assert!(
            (r[3] - (-0.25 + 0.003 * y)).abs() < 2e-6,
            "v at {x},{y}: {}",
            r[3]
        );
        assert!((r[4] - q(x, y)).abs() < 2e-6, "q at {x},{y}: {}", r[4]);
        assert!(
            (r[5] - (0.5 + 0.002 * x)).abs() < 2e-6,
            "u at {x},{y}: {}",
            r[5]
        );
    }
    assert!(beyond >= 1);
}

#[test]
fn profile_of_a_shear_zone_carries_its_exact_field() {
    let flow = Flow::ShearZone {
        centre: 300.0,
        width: 200.0,
        v_left: 0.0,
        v_right: 5.0,
        axis: Axis::X,
    };
    let grid = Grid::new(&GridSpec::square(32, 8), 600, 200).unwrap();
    let mut field = exact_field(&flow, &grid);
    derivatives::compute(&mut field, None, None).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (csv, png) = (dir.path().join("s.csv"), dir.path().join("s.png"));
    let settings = ProfileSettings {
        from: (20.0, 100.0),
        to: (580.0, 100.0),
        show: vec!["v".into(), "exy".into(), "snr".into()],
        samples: 101,
        exact: Some(flow.clone()),
        width: 900,
    };
    write_profile(&field, &settings, &csv, &png).unwrap();
    let (header, rows) = read_csv(&csv);
    assert_eq!(
        header,
        ["s", "x", "y", "v", "exy", "snr", "v_exact", "exy_exact"]
    );
    for r in &rows {
        let (x, y) = (r[1], r[2]);
        let d = flow.gradient(x, y);
        assert!((r[6] - flow.displacement(x, y).1).abs() < 1e-12);
        assert!((r[7] - 0.5 * d.dv_dx).abs() < 1e-12);
        // Sampled exact-on-grid values follow the exact curve (interpolation error only).
        assert!((r[3] - r[6]).abs() < 0.01, "v {} vs {}", r[3], r[6]);
        assert!((r[4] - r[7]).abs() < 2e-4, "exy {} vs {}", r[4], r[7]);
    }
}

#[test]
fn a_series_becomes_an_animated_png() {
    let grid = Grid::new(&GridSpec::square(32, 16), 320, 240).unwrap();
    let fields: Vec<VectorField> = (1..=3)
        .map(|k| {
            let flow = Flow::rankine((160.0, 120.0), 60.0, k as f64);
            let mut f = exact_field(&flow, &grid);
            derivatives::compute(&mut f, None, None).unwrap();
            f
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("series.png");
    let settings = AnimationSettings {
        render: RenderSettings {
            show: "omega".into(),
            width: 500,
            ..RenderSettings::default()
        },
        delay_ms: 200,
        loops: 0,
    };
    animate(&fields, |_| Ok(None), &settings, &path).unwrap();
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let actl = reader.info().animation_control.expect("an APNG");
    assert_eq!(actl.num_frames, 3);
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let mut frames = 0;
    while reader.next_frame(&mut buf).is_ok() {
        frames += 1;
    }
    assert_eq!(frames, 3);
}

#[test]
fn bad_input_gives_errors() {
    let (field, img, _) = linear_case();
    let e = render(
        &field,
        None,
        &RenderSettings {
            show: "omega".into(),
            ..RenderSettings::default()
        },
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("no quantity 'omega'") && e.contains("q"), "{e}");
    let small = Image::zeros(100, 100);
    let e = render(&field, Some(&small), &RenderSettings::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("100×100") && e.contains("640×480"), "{e}");
    let e = render(
        &field,
        Some(&img),
        &RenderSettings {
            limits: Some((1.0, -1.0)),
            ..RenderSettings::default()
        },
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("lo < hi"), "{e}");
    let e = render(
        &field,
        None,
        &RenderSettings {
            width: 120,
            ..RenderSettings::default()
        },
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("too small"), "{e}");
    let bad_dir = Path::new("/nonexistent-dir/figure.png");
    let e = render_to_png(&field, None, &RenderSettings::default(), bad_dir)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("/nonexistent-dir/figure.png"), "{e}");
}

#[test]
fn command_line_render_profile_and_animate() {
    use tecpiv::cli::{main_with_args, EXIT_FATAL, EXIT_OK};
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let flow = Flow::ShearZone {
        centre: 160.0,
        width: 80.0,
        v_left: 0.0,
        v_right: 3.0,
        axis: Axis::X,
    };
    let (a, _) = render_pair(320, 240, &ParticleSettings::default(), &flow, 5);
    tecpiv::image_io::write_image(Path::new(&p("a.png")), &a, tecpiv::image_io::BitDepth::U8)
        .unwrap();
    let grid = Grid::new(&GridSpec::square(32, 16), 320, 240).unwrap();
    // Displacement only: the command computes exy itself.
    tecpiv::output::write_field(Path::new(&p("field.nc")), &exact_field(&flow, &grid)).unwrap();
    let code = main_with_args([
        "tecpiv",
        "render",
        &p("field.nc"),
        "--image",
        &p("a.png"),
        "--show",
        "exy",
        "-o",
        &p("fig.png"),
        "--size",
        "640",
    ]);
    assert_eq!(code, EXIT_OK);
    assert_eq!(read_rgb(Path::new(&p("fig.png"))).width(), 640);
    let code = main_with_args([
        "tecpiv",
        "profile",
        &p("field.nc"),
        "--from",
        "10,120",
        "--to",
        "310,120",
        "--show",
        "v,exy",
        "--exact",
        "shear:centre=160,width=80,v_left=0,v_right=3",
        "-o",
        &p("prof.png"),
        "--samples",
        "31",
    ]);
    assert_eq!(code, EXIT_OK);
    let (header, rows) = read_csv(Path::new(&p("prof.csv")));
    assert_eq!(header, ["s", "x", "y", "v", "exy", "v_exact", "exy_exact"]);
    assert_eq!(rows.len(), 31);
    let code = main_with_args([
        "tecpiv",
        "animate",
        &p("field.nc"),
        &p("field.nc"),
        "-o",
        &p("anim.png"),
        "--show",
        "v",
        "--size",
        "500",
    ]);
    assert_eq!(code, EXIT_OK);
    assert!(std::fs::metadata(p("anim.png")).unwrap().len() > 1000);
    // Bad input: a missing file, an unknown quantity, a malformed exact field.
    for args in [
        vec!["tecpiv", "render", "/nonexistent/field.nc", "-o", "x.png"],
        vec![
            "tecpiv",
            "render",
            &p("field.nc"),
            "--show",
            "speed",
            "-o",
            &p("x.png"),
        ],
        vec![
            "tecpiv",
            "profile",
            &p("field.nc"),
            "--from",
            "0,0",
            "--to",
            "1,1",
            "--exact",
            "shear:centre=1",
            "-o",
            &p("x.png"),
        ],
    ] {
        assert_eq!(main_with_args(args.clone()), EXIT_FATAL, "{args:?}");
    }
    assert!(!Path::new(&p("x.png")).exists());
}
