//! Figures of a series file: Eulerian strain quantities and cumulative arrows at known pixels,
//! Lagrangian quantities drawn where the material points are now, and animation frames whose
//! titles name their own pair (checked against the title drawn alone).

use std::path::Path;
use tecpiv::cumulative::{write_cumulative_series, SeriesOptions};
use tecpiv::field::VectorField;
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::output::{read_frames, PairRecord};
use tecpiv::render::{
    animate_captioned, frame_settings, frame_titles, name_pairs, render, AnimationSettings,
    MapKind, Placement, RenderSettings, VectorsOf,
};

const NO_IMAGE_GREY: f64 = 0.92;

/// Per-pair increment u = a·x², v = b·y² (steady): second-order central differences of its
/// Eulerian sum after n pairs are exact in the interior: exx = 2·n·a·x, eyy = 2·n·b·y, exy = 0.
const A: f64 = 1.2e-5;
const B: f64 = -0.9e-5;

/// An exact quantity at image point (x, y).
type Exact = dyn Fn(f64, f64) -> f64;

fn quadratic_increment(grid: &Grid, k: usize) -> VectorField {
    let mut f = VectorField::zeros(*grid);
    for i in 0..f.len() {
        let (x, y) = (grid.x(i % grid.nx), grid.y(i / grid.nx));
        f.u[i] = (A * x * x) as f32;
        f.v[i] = (B * y * y) as f32;
    }
    f.provenance.input_files = vec![
        format!("/lab/exp42/frame_{k:03}.tif"),
        format!("/lab/exp42/frame_{:03}.tif", k + 1),
    ];
    f.delta_t = Some(30.0);
    f
}

/// A three-pair series file of the quadratic increment, 30 s between frames, recording each
/// step's frames.
fn quadratic_series(dir: &Path) -> (Grid, std::path::PathBuf) {
    let grid = Grid::new(&GridSpec::square(32, 16), 320, 240).unwrap();
    let path = dir.join("series.nc");
    let increments = (0..3).map(|k| Ok(quadratic_increment(&grid, k)));
    let pairs = (0..3)
        .map(|k| {
            let f = quadratic_increment(&grid, k);
            PairRecord {
                frames: [0, 1].map(|i| f.provenance.input_files[i].clone()),
                t_a: 30.0 * k as f64,
            }
        })
        .collect();
    let options = SeriesOptions {
        time_units: "s".into(),
        pairs,
        ..SeriesOptions::default()
    };
    write_cumulative_series(&path, increments, &[30.0, 60.0, 90.0], &options).unwrap();
    (grid, path)
}

/// Checks the documented colour (no image: opaque map over light grey) at plot pixels whose
/// image point lies inside the interior vectors, against `q(x, y)`.
fn check_colours(fig: &tecpiv::render::Figure, grid: &Grid, q: impl Fn(f64, f64) -> f64) -> usize {
    let plot = fig.plot;
    let (lo, hi) = (fig.map.lo, fig.map.hi);
    let mut checked = 0;
    for row in (1..plot.h - 1).step_by(7) {
        for col in (1..plot.w - 1).step_by(9) {
            let x = (col as f64 + 0.5) * grid.image_width as f64 / plot.w as f64 - 0.5;
            let y = (row as f64 + 0.5) * grid.image_height as f64 / plot.h as f64 - 0.5;
            let interior = x >= grid.x(1)
                && x <= grid.x(grid.nx - 2)
                && y >= grid.y(1)
                && y <= grid.y(grid.ny - 2);
            if !interior {
                continue;
            }
            let t = ((q(x, y) - lo) / (hi - lo)).clamp(0.0, 1.0);
            let c = match fig.map.kind {
                MapKind::Sequential => colorous::VIRIDIS.eval_continuous(t),
                _ => colorous::RED_BLUE.eval_continuous(1.0 - t),
            };
            let want = [c.r, c.g, c.b];
            let got = fig.canvas.get(plot.x + col, plot.y + row);
            for ch in 0..3 {
                assert!(
                    (i32::from(got[ch]) - i32::from(want[ch])).abs() <= 1,
                    "{}: pixel ({col}, {row}) at ({x:.1}, {y:.1}): got {got:?}, want {want:?}",
                    fig.quantity.name
                );
            }
            checked += 1;
        }
    }
    checked
}

#[test]
fn eulerian_gmax_and_principal_strains_of_a_series_at_known_pixels() {
    let dir = tempfile::tempdir().unwrap();
    let (grid, path) = quadratic_series(dir.path());
    let series = read_frames(&path).unwrap();
    let last = &series.fields[2];
    let n = 3.0;
    // x, y > 0 everywhere and A > 0 > B: e1 = exx, e2 = eyy, e1 along x (azimuth 0).
    let exx = move |x: f64, _: f64| 2.0 * n * A * x;
    let eyy = move |_: f64, y: f64| 2.0 * n * B * y;
    let cases: [(&str, Box<Exact>); 4] = [
        ("eul_gmax", Box::new(move |x, y| exx(x, y) - eyy(x, y))),
        ("eul_e1", Box::new(exx)),
        ("eul_e2", Box::new(eyy)),
        ("eul_exx", Box::new(exx)),
    ];
    for (name, q) in cases {
        let settings = RenderSettings {
            show: name.into(),
            width: 700,
            vectors: Some(0),
            ..RenderSettings::default()
        };
        let fig = render(last, None, &settings).unwrap();
        assert_eq!(fig.alpha, 1.0);
        let checked = check_colours(&fig, &grid, q);
        assert!(checked > 300, "{name}: {checked} pixels");
        let e = last.extra(name).unwrap();
        assert!(e.long_name.starts_with("Eulerian"), "{}", e.long_name);
    }
    let theta = last.extra("eul_theta_p").unwrap();
    let inner = grid.nx + 1;
    assert!(theta.values[inner].abs() < 1e-3, "{}", theta.values[inner]);
    assert_eq!(theta.units, "degree");
}

/// Plot pixel of image point (x, y) (the documented mapping, inverted).
fn to_plot(fig: &tecpiv::render::Figure, grid: &Grid, x: f64, y: f64) -> (usize, usize) {
    let p = fig.plot;
    (
        p.x + ((x + 0.5) * p.w as f64 / grid.image_width as f64) as usize,
        p.y + ((y + 0.5) * p.h as f64 / grid.image_height as f64) as usize,
    )
}

/// Darker than the light grey view (235): part of a black, anti-aliased arrow.
fn dark(c: [u8; 3]) -> bool {
    c.iter().all(|&v| v < 200)
}

#[test]
fn cumulative_arrows_are_drawn_from_the_series_and_labelled() {
    // Uniform increments (0.7, −0.3) px: after three pairs the Eulerian and Lagrangian sums
    // are (2.1, −0.9) at every point.
    let dir = tempfile::tempdir().unwrap();
    let grid = Grid::new(&GridSpec::square(32, 16), 320, 240).unwrap();
    let increment = || {
        let mut f = VectorField::zeros(grid);
        f.u.iter_mut().for_each(|u| *u = 0.7);
        f.v.iter_mut().for_each(|v| *v = -0.3);
        Ok(f)
    };
    let path = dir.path().join("uniform.nc");
    write_cumulative_series(
        &path,
        (0..3).map(|_| increment()),
        &[1.0, 2.0, 3.0],
        &SeriesOptions::default(),
    )
    .unwrap();
    let last = read_frames(&path).unwrap().fields.remove(2);
    let scale = 6.0; // figure px per px of displacement: the sum is 13.7 px long
    let settings = |of: VectorsOf| RenderSettings {
        show: "u".into(),
        width: 800,
        alpha: Some(0.0),
        vectors: Some(10),
        vector_scale: Some(scale),
        vectors_of: of,
        ..RenderSettings::default()
    };
    let inc = render(&last, None, &settings(VectorsOf::Increment)).unwrap();
    let plan = inc.vectors.unwrap();
    let (mut along_sum, mut beyond_increment) = (0, 0);
    for (of, sum, name) in [
        (VectorsOf::Eulerian, (2.1, -0.9), "u_eul"),
        (VectorsOf::Lagrangian, (2.1, -0.9), "u_lag"),
    ] {
        let fig = render(&last, None, &settings(of)).unwrap();
        assert_eq!(fig.vectors.unwrap().stride, plan.stride);
        let reference = fig.reference.unwrap();
        assert_eq!(reference, (2.0, "px"), "{of:?}");
        // Material points that moved out of the field (the top row) have no value, no arrow.
        let defined = &last.extra(name).unwrap().values;
        for k in plan.indices(&last).filter(|&k| defined[k].is_finite()) {
            let (x, y) = (grid.x(k % grid.nx), grid.y(k / grid.nx));
            // A point on the shaft 60 % along the cumulative arrow, which is displacement ·
            // scale figure pixels long from its tail at the vector.
            let (tx, ty) = to_plot(&fig, &grid, x, y);
            let shaft = |t: f64| {
                (
                    (tx as f64 + t * sum.0 * scale).round() as usize,
                    (ty as f64 + t * sum.1 * scale).round() as usize,
                )
            };
            let (sx, sy) = shaft(0.6);
            if !(fig.plot.x..fig.plot.x + fig.plot.w).contains(&sx) {
                continue;
            }
            let near = |c: &tecpiv::render::canvas::Canvas| {
                (0..3).any(|i| (0..3).any(|j| dark(c.get(sx + i - 1, sy + j - 1))))
            };
            assert!(near(&fig.canvas), "{of:?}: no arrow at ({sx}, {sy})");
            along_sum += 1;
            // The increment's arrow (a third as long) ends before that point.
            if !near(&inc.canvas) {
                beyond_increment += 1;
            }
        }
    }
    assert!(along_sum > 40, "{along_sum} arrows checked");
    assert_eq!(beyond_increment, along_sum, "increment arrows reach as far");
    // Without cumulative fields the option is a clear error.
    let mut plain = last.clone();
    plain.extra.clear();
    let e = render(&plain, None, &settings(VectorsOf::Eulerian))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("u_eul") && e.contains("cumulative"), "{e}");
}

#[test]
fn lagrangian_quantities_are_drawn_where_the_material_points_are_now() {
    // Material points moved by (37.25, −21.5) px; a quantity linear in the start position.
    let grid = Grid::new(&GridSpec::square(32, 16), 320, 240).unwrap();
    let (du, dv) = (37.25, -21.5);
    let s1 = |x0: f64, y0: f64| 1.0 + 0.001 * x0 - 0.0007 * y0;
    let mut f = VectorField::zeros(grid);
    let n = f.len();
    let starts: Vec<(f64, f64)> = (0..n)
        .map(|k| (grid.x(k % grid.nx), grid.y(k / grid.nx)))
        .collect();
    f.set_extra(
        "u_lag",
        "px",
        "Lagrangian x displacement",
        vec![du as f32; n],
    );
    f.set_extra(
        "v_lag",
        "px",
        "Lagrangian y displacement",
        vec![dv as f32; n],
    );
    let values = starts.iter().map(|&(x, y)| s1(x, y) as f32).collect();
    f.set_extra("s1", "1", "largest principal stretch s1", values);
    let settings = |placement| RenderSettings {
        show: "s1".into(),
        width: 700,
        vectors: Some(0),
        limits: Some((0.8, 1.3)),
        map: MapKind::Sequential,
        placement,
        ..RenderSettings::default()
    };
    let (x_lo, x_hi) = (grid.x(0), grid.x(grid.nx - 1));
    let (y_lo, y_hi) = (grid.y(0), grid.y(grid.ny - 1));
    for placement in [Placement::Start, Placement::Current] {
        let fig = render(&f, None, &settings(placement)).unwrap();
        let (sx, sy) = (du, dv);
        let (shift_x, shift_y) = match placement {
            Placement::Start => (0.0, 0.0),
            Placement::Current => (sx, sy),
        };
        let plot = fig.plot;
        let (mut inside, mut outside) = (0, 0);
        for row in (1..plot.h - 1).step_by(6) {
            for col in (1..plot.w - 1).step_by(8) {
                let x = (col as f64 + 0.5) * 320.0 / plot.w as f64 - 0.5;
                let y = (row as f64 + 0.5) * 240.0 / plot.h as f64 - 0.5;
                let (x0, y0) = (x - shift_x, y - shift_y);
                let margin = 0.6; // figure pixels are 0.46 image px: stay off the edges
                let got = fig.canvas.get(plot.x + col, plot.y + row);
                if x0 > x_lo + margin
                    && x0 < x_hi - margin
                    && y0 > y_lo + margin
                    && y0 < y_hi - margin
                {
                    let t = (s1(x0, y0) - 0.8) / 0.5;
                    let c = colorous::VIRIDIS.eval_continuous(t);
                    let want = [c.r, c.g, c.b];
                    for ch in 0..3 {
                        assert!(
                            (i32::from(got[ch]) - i32::from(want[ch])).abs() <= 1,
                            "{placement:?} ({x:.1}, {y:.1}): got {got:?}, want {want:?}"
                        );
                    }
                    inside += 1;
                } else if x0 < x_lo - margin
                    || x0 > x_hi + margin
                    || y0 < y_lo - margin
                    || y0 > y_hi + margin
                {
                    let grey = (255.0 * NO_IMAGE_GREY).round() as u8;
                    assert_eq!(
                        got, [grey; 3],
                        "{placement:?} ({x:.1}, {y:.1}) has no sample"
                    );
                    outside += 1;
                }
            }
        }
        assert!(
            inside > 300 && outside > 100,
            "{placement:?}: {inside} {outside}"
        );
    }
    // The title says where the points are drawn.
    let title = tecpiv::render::title_text(&f, false, &settings(Placement::Current)).unwrap();
    assert!(title.first.join(" ").contains("now"), "{:?}", title.first);
    // Without the points' displacement there is nothing to move: a clear error.
    let mut alone = f.clone();
    alone.extra.retain(|e| e.name == "s1");
    let e = render(&alone, None, &settings(Placement::Current))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("u_lag"), "{e}");
}

#[test]
fn each_animation_frame_title_names_its_own_pair() {
    let dir = tempfile::tempdir().unwrap();
    let (_, path) = quadratic_series(dir.path());
    let mut series = read_frames(&path).unwrap();
    let captions = name_pairs(&mut series);
    // The file records each step's frames and both times.
    for (k, f) in series.fields.iter().enumerate() {
        assert_eq!(
            f.provenance.input_files,
            [
                format!("frame_{k:03}.tif"),
                format!("frame_{:03}.tif", k + 1)
            ]
        );
        assert_eq!(series.start_times[k], 30.0 * k as f64);
    }
    let settings = AnimationSettings {
        render: RenderSettings {
            show: "eul_gmax".into(),
            width: 520,
            vectors_of: VectorsOf::Eulerian,
            ..RenderSettings::default()
        },
        delay_ms: 100,
        loops: 0,
    };
    let titles = frame_titles(&series.fields, &captions, false, &settings).unwrap();
    for (k, t) in titles.iter().enumerate() {
        let first = t.first.join(" ");
        let want_frames = format!("frame_{k:03}.tif → frame_{:03}.tif", k + 1);
        let want_pair = format!("pair {} of 3, t = {} → {} s", k + 1, 30 * k, 30 * (k + 1));
        assert!(first.contains(&want_frames), "{first}");
        assert!(first.contains(&want_pair), "{first}");
        // At 520 px the first line does not fit one row: it wraps.
        assert!(t.first.len() >= 2, "{:?}", t.first);
        for other in (0..3).filter(|&o| o != k) {
            assert!(
                !first.contains(&format!("pair {} of", other + 1)),
                "{first}"
            );
        }
    }
    let out = dir.path().join("anim.png");
    animate_captioned(&series.fields, &captions, |_| Ok(None), &settings, &out).unwrap();
    // Each decoded frame's title band (above the plot, less a font size where the top tick
    // label reaches up) equals that frame's title drawn alone.
    let frames = frame_settings(&series.fields, &captions, &settings).unwrap();
    let plot_top = render(&series.fields[0], None, &frames[0]).unwrap().plot.y;
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&out).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let width = 520usize;
    let font = (width as f32 / 80.0).clamp(11.0, 24.0);
    let top = plot_top - font.ceil() as usize;
    let mut bands = Vec::new();
    for (k, title) in titles.iter().enumerate() {
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.width as usize, width);
        let mut alone = tecpiv::render::canvas::Canvas::new(width, top).unwrap();
        tecpiv::render::title::draw(&mut alone, title, frames[k].title_rows, font, width);
        let band: Vec<u8> = buf[..top * width * 3].to_vec();
        let mut differ = 0;
        for y in 0..top {
            for x in 0..width {
                let i = (y * width + x) * 3;
                if alone.get(x, y) != [band[i], band[i + 1], band[i + 2]] {
                    differ += 1;
                }
            }
        }
        assert_eq!(
            differ, 0,
            "frame {k}: title band differs from its title drawn alone"
        );
        bands.push(band);
    }
    assert_ne!(bands[0], bands[1]);
    assert_ne!(bands[1], bands[2]);
}

#[test]
fn command_line_series_figures() {
    use tecpiv::cli::{main_with_args, EXIT_FATAL, EXIT_OK};
    let dir = tempfile::tempdir().unwrap();
    let (_, path) = quadratic_series(dir.path());
    let s = path.to_string_lossy().into_owned();
    let out = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    for show in ["eul_gmax", "eul_e1", "eul_theta_p", "gamma_max"] {
        let code = main_with_args([
            "tecpiv",
            "render",
            &s,
            "--frame",
            "2",
            "--show",
            show,
            "--vectors-of",
            "lag",
            "--lagrangian-at",
            "current",
            "--size",
            "600",
            "-o",
            &out(&format!("{show}.png")),
        ]);
        assert_eq!(code, EXIT_OK, "{show}");
    }
    let code = main_with_args([
        "tecpiv",
        "animate",
        &s,
        "--show",
        "eul_exy",
        "--vectors-of",
        "eul",
        "--size",
        "500",
        "-o",
        &out("anim.png"),
    ]);
    assert_eq!(code, EXIT_OK);
    let code = main_with_args([
        "tecpiv",
        "render",
        &s,
        "--frame",
        "1",
        "--vectors-of",
        "sideways",
        "-o",
        &out("bad.png"),
    ]);
    assert_eq!(code, EXIT_FATAL);
    assert!(!Path::new(&out("bad.png")).exists());
}

#[test]
fn a_series_without_recorded_frames_is_not_titled_by_its_first_pair() {
    let dir = tempfile::tempdir().unwrap();
    let grid = Grid::new(&GridSpec::square(32, 16), 320, 240).unwrap();
    let path = dir.path().join("unrecorded.nc");
    let options = SeriesOptions {
        time_units: "s".into(),
        ..SeriesOptions::default()
    };
    let increments = (0..3).map(|k| Ok(quadratic_increment(&grid, k)));
    write_cumulative_series(&path, increments, &[30.0, 60.0, 90.0], &options).unwrap();
    let mut series = read_frames(&path).unwrap();
    assert!(series.pair_files.is_empty());
    // The file's provenance names the first pair only; the titles must not repeat it.
    assert!(!series.fields[2].provenance.input_files.is_empty());
    let captions = name_pairs(&mut series);
    // Frame A's time from each field's Δt (30 s).
    assert_eq!(captions[2], "pair 3 of 3, t = 60 → 90 s");
    for f in &series.fields {
        assert!(f.provenance.input_files.is_empty());
    }
    // A single field has no caption and keeps its frames.
    let single = dir.path().join("single.csv");
    tecpiv::output::write_field(&single, &quadratic_increment(&grid, 4)).unwrap();
    let mut one = read_frames(&single).unwrap();
    assert!(name_pairs(&mut one).is_empty());
    assert_eq!(one.fields[0].provenance.input_files.len(), 2);
}
