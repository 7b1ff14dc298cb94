//! Colour frames made grey by each `--grey-from` mode: files with known channel values in every
//! colour format tecpiv reads, a real colour photograph, and the command line and project key.

use std::path::Path;
use tecpiv::image::Image;
use tecpiv::image_io::{read_image, read_image_as, Grey};

/// The grey value of one RGB triple, written out for each mode.
fn expected(mode: &str, [r, g, b]: [f64; 3]) -> f64 {
    match mode {
        "luma" | "rec709" => 0.2126 * r + 0.7152 * g + 0.0722 * b,
        "mean" => (r + g + b) / 3.0,
        "r" => r,
        "g" => g,
        "b" => b,
        other => panic!("no mode {other}"),
    }
}

const MODES: [&str; 6] = ["luma", "mean", "r", "g", "b", "rec709"];

/// A 4 × 3 frame whose channels differ everywhere: R rises along x, G along y, B falls.
fn channels(w: u32, h: u32, full: f64) -> Vec<[f64; 3]> {
    (0..w * h)
        .map(|i| {
            let (x, y) = (f64::from(i % w), f64::from(i / w));
            [
                (0.1 + 0.2 * x) * full,
                (0.05 + 0.3 * y) * full,
                (0.9 - 0.1 * x - 0.05 * y) * full,
            ]
        })
        .map(|p| p.map(f64::round))
        .collect()
}

fn assert_reads_as(path: &Path, pixels: &[[f64; 3]]) {
    assert_reads_in(path, pixels, &MODES);
}

/// [`assert_reads_as`] for the given modes only.
fn assert_reads_in(path: &Path, pixels: &[[f64; 3]], modes: &[&str]) {
    for &mode in modes {
        let img = read_image_as(path, mode.parse().unwrap()).unwrap();
        for (k, (&got, &rgb)) in img.data.iter().zip(pixels).enumerate() {
            let want = expected(mode, rgb);
            assert!(
                (f64::from(got) - want).abs() <= 1e-6 * want.max(1.0),
                "{} --grey {mode}, pixel {k}: {got} instead of {want}",
                path.display()
            );
        }
    }
}

#[test]
fn each_mode_reads_known_channels_of_png_tiff_bmp_and_ppm() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (4, 3);
    let p8 = channels(w, h, 255.0);
    let p16 = channels(w, h, 65535.0);
    let rgb8 = image::RgbImage::from_fn(w, h, |x, y| {
        image::Rgb(p8[(y * w + x) as usize].map(|v| v as u8))
    });
    let rgb16: image::ImageBuffer<image::Rgb<u16>, Vec<u16>> =
        image::ImageBuffer::from_fn(w, h, |x, y| {
            image::Rgb(p16[(y * w + x) as usize].map(|v| v as u16))
        });
    for name in ["rgb8.png", "rgb8.tif", "rgb8.bmp"] {
        let path = dir.path().join(name);
        rgb8.save(&path).unwrap();
        assert_reads_as(&path, &p8);
    }
    for name in ["rgb16.png", "rgb16.tif"] {
        let path = dir.path().join(name);
        rgb16.save(&path).unwrap();
        assert_reads_as(&path, &p16);
    }
    // PPM through tecpiv's own reader: header, then interleaved bytes.
    let ppm = dir.path().join("rgb8.ppm");
    let mut bytes = format!("P6\n{w} {h}\n255\n").into_bytes();
    bytes.extend(p8.iter().flat_map(|p| p.map(|v| v as u8)));
    std::fs::write(&ppm, bytes).unwrap();
    assert_reads_as(&ppm, &p8);
    // The default stays the Rec. 709 luminance.
    let png = dir.path().join("rgb8.png");
    assert_eq!(
        read_image(&png).unwrap().data,
        read_image_as(&png, Grey::Luma).unwrap().data
    );
}

#[test]
fn each_mode_of_a_real_colour_photograph_matches_its_decoded_channels() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/Fuerteventura_000000.jpeg");
    let rgb = image::open(&path).unwrap().to_rgb8();
    let pixels: Vec<[f64; 3]> = rgb.pixels().map(|p| p.0.map(f64::from)).collect();
    // `luma` of a colour JPEG is its stored luma plane, not a weighting of its decoded RGB
    // (tests/integration/image_io.rs checks it); `rec709` is the Rec. 709 weighting.
    assert_reads_in(&path, &pixels, &MODES[1..]);
    // The channels of the sand photograph differ, so the modes give different frames.
    let read = |m: Grey| read_image_as(&path, m).unwrap().data;
    let (r, b) = (read(Grey::R), read(Grey::B));
    let differ = r.iter().zip(&b).filter(|(x, y)| x != y).count();
    assert!(differ > r.len() / 2, "only {differ} pixels differ");
}

fn tecpiv(dir: &Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_tecpiv"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run tecpiv")
}

fn assert_ok(out: &std::process::Output) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
}

#[test]
fn the_command_line_and_the_project_choose_the_conversion() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (4, 3);
    let p8 = channels(w, h, 255.0);
    let rgb8 = image::RgbImage::from_fn(w, h, |x, y| {
        image::Rgb(p8[(y * w + x) as usize].map(|v| v as u8))
    });
    rgb8.save(dir.path().join("rgb.png")).unwrap();

    // `tecpiv pre --grey-from g --pre invert`: the inverted green channel stretched to 16 bits.
    let out = tecpiv(
        dir.path(),
        &[
            "pre",
            "rgb.png",
            "--grey-from",
            "g",
            "--pre",
            "invert",
            "-o",
            "seen.png",
        ],
    );
    assert_ok(&out);
    let seen: Image = read_image(&dir.path().join("seen.png")).unwrap();
    let g: Vec<f64> = p8.iter().map(|p| p[1]).collect();
    let (lo, hi) = g
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    for (&s, &v) in seen.data.iter().zip(&g) {
        let want = (hi - v) / (hi - lo) * 65535.0;
        assert!((f64::from(s) - want).abs() <= 0.51, "{s} instead of {want}");
    }

    // A mode that does not exist names the option and the modes.
    let out = tecpiv(
        dir.path(),
        &[
            "pre",
            "rgb.png",
            "--grey-from",
            "hue",
            "--pre",
            "invert",
            "-o",
            "bad.png",
        ],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--grey-from") && err.contains("luma, mean, r, g, b"),
        "{err}"
    );
    assert!(!dir.path().join("bad.png").exists());

    // `tecpiv piv` records a mode other than the default in the field's settings, and
    // `render --image` draws the frame read the same way.
    let photo = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/Fuerteventura_000000.jpeg");
    let photo = photo.to_str().unwrap();
    let out = tecpiv(
        dir.path(),
        &[
            "piv",
            photo,
            photo,
            "--window",
            "64",
            "--grey-from",
            "r",
            "-o",
            "f.nc",
        ],
    );
    assert_ok(&out);
    let field = tecpiv::output::read_field(&dir.path().join("f.nc")).unwrap();
    assert!(
        field.provenance.settings.contains(r#"grey = "r""#),
        "{}",
        field.provenance.settings
    );
    let out = tecpiv(
        dir.path(),
        &[
            "render",
            "f.nc",
            "--image",
            photo,
            "--grey-from",
            "b",
            "-o",
            "fig.png",
        ],
    );
    assert_ok(&out);
    assert!(dir.path().join("fig.png").exists());

    // In a project, under [enhance]; a wrong value names the file.
    let project = dir.path().join("project.toml");
    let write = |grey: &str| {
        std::fs::write(
            &project,
            format!(
                "[images]\nlist = [\"a.tif\", \"b.tif\"]\n[enhance]\ngrey = \"{grey}\"\n\
                 [piv]\nwindow = 32\n"
            ),
        )
        .unwrap()
    };
    write("b");
    let loaded = tecpiv::project::Project::load(&project).unwrap();
    assert_eq!(loaded.settings.enhance.grey, Grey::B);
    write("hue");
    let err = tecpiv::project::Project::load(&project)
        .unwrap_err()
        .to_string();
    assert!(err.contains("project.toml") && err.contains("hue"), "{err}");
}

/// Mean (u, v) over the vectors of a field file.
fn mean_shift(path: &Path) -> (f64, f64) {
    let field = tecpiv::output::read_field(path).unwrap();
    let n = field.u.len() as f64;
    let sum = |v: &[f32]| v.iter().map(|&x| f64::from(x)).sum::<f64>() / n;
    (sum(&field.u), sum(&field.v))
}

#[test]
fn a_project_run_correlates_the_channel_it_names() {
    // Red carries one particle flow, green another: the measured shift tells which channel the
    // batch read.
    let dir = tempfile::tempdir().unwrap();
    let size = 96;
    let settings = tecpiv::synth::ParticleSettings::default();
    let (red, green) = ((1.3, -0.6), (-0.7, 0.9));
    let flow = |(u, v)| tecpiv::synth::Flow::Uniform { u, v };
    let (ra, rb) = tecpiv::synth::render_pair(size, size, &settings, &flow(red), 1);
    let (ga, gb) = tecpiv::synth::render_pair(size, size, &settings, &flow(green), 2);
    for (name, r, g) in [("a.png", &ra, &ga), ("b.png", &rb, &gb)] {
        let s = size as u32;
        let at = |img: &Image, x: u32, y: u32| img.get(x as usize, y as usize).round() as u8;
        image::RgbImage::from_fn(s, s, |x, y| image::Rgb([at(r, x, y), at(g, x, y), 0]))
            .save(dir.path().join(name))
            .unwrap();
    }
    for (grey, (u, v)) in [("r", red), ("g", green)] {
        let project = dir.path().join(format!("{grey}.toml"));
        std::fs::write(
            &project,
            format!(
                "[images]\nlist = [\"a.png\", \"b.png\"]\n[enhance]\ngrey = \"{grey}\"\n\
                 [piv]\nwindow = 32\nstep = 16\n[output]\ndirectory = \"out_{grey}\"\n"
            ),
        )
        .unwrap();
        let out = tecpiv(
            dir.path(),
            &[
                "run",
                "--backend",
                "cpu",
                "--threads",
                "1",
                "-q",
                &format!("{grey}.toml"),
            ],
        );
        assert_ok(&out);
        let pairs = dir.path().join(format!("out_{grey}/pairs"));
        let file = std::fs::read_dir(&pairs)
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| p.extension().is_some_and(|e| e == "nc"))
            .unwrap();
        let (mu, mv) = mean_shift(&file);
        assert!(
            (mu - u).abs() < 0.1 && (mv - v).abs() < 0.1,
            "grey = {grey}: mean shift ({mu}, {mv}) instead of ({u}, {v})"
        );
    }
}
