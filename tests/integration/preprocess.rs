//! Each pre-processing step against a naive reference written here (direct sums in f64 over
//! seeded images), CLAHE against exact histogram equalisation, and the chain's bad input.

use crate::bin::{tecpiv, tecpiv_ok};
use tecpiv::enhance::{self, EnhanceSettings, Step};
use tecpiv::image::Image;

/// A seeded texture: random speckle on a ramp, integer grey levels in 0 … `scale`.
fn speckle(w: usize, h: usize, seed: u64, scale: f64) -> Image {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let data = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            let ramp = 0.3 + 0.4 * x / w as f64 + 0.1 * (y / 7.0).sin();
            let spot = next().powi(3);
            ((ramp * 0.5 + 0.5 * spot) * scale).round() as f32
        })
        .collect();
    Image::from_vec(w, h, data).unwrap()
}

fn run(img: &Image, step: &str) -> Image {
    let mut out = img.clone();
    Step::parse(step).unwrap().apply(&mut out);
    out
}

/// Largest |a − b| relative to the range of `b`.
fn rel_diff(a: &Image, b: &[f64]) -> f64 {
    let lo = b.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = b.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let d = a
        .data
        .iter()
        .zip(b)
        .map(|(&x, &y)| (x as f64 - y).abs())
        .fold(0.0, f64::max);
    d / (hi - lo).max(1e-12)
}

/// Direct 2-D Gaussian sum (σ, taps to ceil(3σ)), edges replicated.
fn naive_gauss(w: usize, h: usize, data: &[f64], sigma: f64) -> Vec<f64> {
    let r = (3.0 * sigma).ceil() as i64;
    let g: Vec<f64> = (-r..=r)
        .map(|k| (-(k * k) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let total: f64 = g.iter().sum();
    let at = |x: i64, y: i64| {
        let x = x.clamp(0, w as i64 - 1) as usize;
        let y = y.clamp(0, h as i64 - 1) as usize;
        data[y * w + x]
    };
    let mut out = vec![0.0; w * h];
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            let mut s = 0.0;
            for dy in -r..=r {
                for dx in -r..=r {
                    s += g[(dy + r) as usize] * g[(dx + r) as usize] * at(x + dx, y + dy);
                }
            }
            out[(y as usize) * w + x as usize] = s / (total * total);
        }
    }
    out
}

fn as_f64(img: &Image) -> Vec<f64> {
    img.data.iter().map(|&v| v as f64).collect()
}

#[test]
fn highpass_and_localnorm_match_direct_gaussian_sums() {
    let img = speckle(61, 47, 3, 255.0);
    let (w, h) = (img.width, img.height);
    let i = as_f64(&img);

    let low = naive_gauss(w, h, &i, 5.5);
    let high: Vec<f64> = i.iter().zip(&low).map(|(a, b)| a - b).collect();
    let d = rel_diff(&run(&img, "highpass:5.5"), &high);
    assert!(d <= 1e-5, "highpass: {d:e}");

    let m = naive_gauss(w, h, &i, 3.0);
    let hp: Vec<f64> = i.iter().zip(&m).map(|(a, b)| a - b).collect();
    let sq: Vec<f64> = hp.iter().map(|v| v * v).collect();
    let var = naive_gauss(w, h, &sq, 5.0);
    let floor = 1e-4 * var.iter().sum::<f64>() / var.len() as f64;
    let ln: Vec<f64> = hp
        .iter()
        .zip(&var)
        .map(|(h, v)| h / (v + floor).sqrt())
        .collect();
    let d = rel_diff(&run(&img, "localnorm:3:5"), &ln);
    assert!(d <= 1e-4, "localnorm: {d:e}");
    // Texture under a lamp ten times brighter normalises to the same image.
    let mut bright = img.clone();
    bright.data.iter_mut().for_each(|v| *v *= 10.0);
    let d = rel_diff(&run(&bright, "localnorm:3:5"), &ln);
    assert!(d <= 1e-4, "localnorm of a brighter frame: {d:e}");
}

fn sorted(img: &Image) -> Vec<f64> {
    let mut v = as_f64(img);
    v.sort_by(f64::total_cmp);
    v
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let pos = p / 100.0 * (sorted.len() - 1) as f64;
    let k = pos.floor() as usize;
    let f = pos - k as f64;
    if k + 1 < sorted.len() {
        sorted[k] * (1.0 - f) + sorted[k + 1] * f
    } else {
        sorted[k]
    }
}

#[test]
fn cap_and_stretch_match_sorted_levels() {
    let img = speckle(40, 30, 11, 4095.0);
    let s = sorted(&img);
    let n = s.len() as f64;
    let median = percentile(&s, 50.0);
    let mean = s.iter().sum::<f64>() / n;
    let std = (s.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    let level = median + 1.5 * std;
    let capped: Vec<f64> = as_f64(&img).iter().map(|&v| v.min(level)).collect();
    let d = rel_diff(&run(&img, "cap:1.5"), &capped);
    assert!(d <= 1e-6, "cap: {d:e}");
    assert!(capped.contains(&level), "some levels were capped");

    let (lo, hi) = (percentile(&s, 2.5), percentile(&s, 97.0));
    let stretched: Vec<f64> = as_f64(&img)
        .iter()
        .map(|&v| ((v - lo) / (hi - lo)).clamp(0.0, 1.0))
        .collect();
    let d = rel_diff(&run(&img, "stretch:2.5:97"), &stretched);
    assert!(d <= 1e-5, "stretch: {d:e}");
}

/// MATLAB wiener2 written out: n × n means with zero padding (even n: rows and columns
/// i − (n − 1 − n/2) … i + n/2), noise the mean local variance.
fn naive_wiener(img: &Image, n: usize) -> Vec<f64> {
    let (w, h) = (img.width as i64, img.height as i64);
    let (behind, ahead) = ((n - 1 - n / 2) as i64, (n / 2) as i64);
    let area = (n * n) as f64;
    let mut mean = vec![0.0; (w * h) as usize];
    let mut var = vec![0.0; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let (mut s, mut s2) = (0.0, 0.0);
            for yy in y - behind..=y + ahead {
                for xx in x - behind..=x + ahead {
                    if (0..w).contains(&xx) && (0..h).contains(&yy) {
                        let v = img.get(xx as usize, yy as usize) as f64;
                        s += v;
                        s2 += v * v;
                    }
                }
            }
            let k = (y * w + x) as usize;
            mean[k] = s / area;
            var[k] = s2 / area - mean[k] * mean[k];
        }
    }
    let noise = var.iter().sum::<f64>() / var.len() as f64;
    img.data
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            let gain = (var[k] - noise).max(0.0) / var[k].max(noise);
            mean[k] + gain * (v as f64 - mean[k])
        })
        .collect()
}

#[test]
fn wiener_matches_matlab_wiener2_written_out() {
    let img = speckle(37, 29, 5, 65535.0);
    for n in [3, 4, 7] {
        let d = rel_diff(&run(&img, &format!("wiener:{n}")), &naive_wiener(&img, n));
        assert!(d <= 1e-6, "wiener:{n}: {d:e}");
    }
}

/// Histogram equalisation by counting: the fraction of pixels at or below each level.
fn equalised(img: &Image) -> Vec<f64> {
    let s = sorted(img);
    let (lo, hi) = (s[0], s[s.len() - 1]);
    let n = s.len() as f64;
    as_f64(img)
        .iter()
        .map(|&v| lo + (hi - lo) * s.partition_point(|&x| x <= v) as f64 / n)
        .collect()
}

#[test]
fn clahe_with_one_tile_and_no_clip_is_histogram_equalisation() {
    // 8-bit levels 0 … 200: one level a bin; one tile, clip 1 (no limit).
    let img = speckle(50, 40, 7, 200.0);
    let d = rel_diff(&run(&img, "clahe:64:1"), &equalised(&img));
    assert!(d <= 1e-6, "8-bit: {d:e}");
}

#[test]
fn clahe_keeps_sixteen_bit_resolution() {
    // 16-bit levels spread over some 36 000 grey levels: about 140 levels a bin. Equalisation inside one bin
    // follows the count level by level, so the distinct input levels stay distinct.
    let img = speckle(64, 48, 9, 40000.0);
    let out = run(&img, "clahe:64:1");
    let distinct = |v: &[f64]| {
        let mut v = v.to_vec();
        v.dedup();
        v.len()
    };
    let levels_in = distinct(&sorted(&img));
    let levels_out = distinct(&sorted(&out));
    assert!(levels_in > 1500, "{levels_in} input levels");
    assert_eq!(levels_out, levels_in, "output levels");
    // Order preserved (one tile, no clip: a monotone map).
    let mut pairs: Vec<(f32, f32)> = img.data.iter().copied().zip(out.data.clone()).collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert!(pairs.windows(2).all(|p| p[1].1 >= p[0].1));
    // Counting puts a bin's pixels at their own levels, the mapping spreads them evenly over
    // the bin's levels: the two differ by at most the fullest bin's share of the pixels.
    let (lo, hi) = img.min_max();
    let width = ((hi - lo) as f64 + 1.0) / 256.0;
    let width = width.ceil();
    let mut bins = vec![0usize; 256];
    img.data
        .iter()
        .for_each(|&v| bins[((v - lo) as f64 / width) as usize] += 1);
    let share = *bins.iter().max().unwrap() as f64 / img.data.len() as f64;
    let d = rel_diff(&out, &equalised(&img));
    assert!(d <= share, "16-bit vs counting: {d:e} > {share:e}");
}

/// CLAHE written out per pixel: each tile's clipped histogram by counting, its cumulative sum
/// read at the pixel's level, four tile centres blended bilinearly.
fn naive_clahe(img: &Image, tile: usize, clip: f64) -> Vec<f64> {
    let (w, h) = (img.width, img.height);
    let (lo, hi) = img.min_max();
    let (lo, hi) = (lo as f64, hi as f64);
    let bins_w = ((hi - lo + 1.0) / 256.0).ceil();
    let bins = ((hi - lo + 1.0) / bins_w).ceil() as usize;
    let nx = ((w as f64 / tile as f64).round() as usize).max(1);
    let ny = ((h as f64 / tile as f64).round() as usize).max(1);
    let bounds = |k: usize, n: usize, len: usize| (k * len / n, (k + 1) * len / n);
    let map = |tx: usize, ty: usize, v: f64| -> f64 {
        let (x0, x1) = bounds(tx, nx, w);
        let (y0, y1) = bounds(ty, ny, h);
        let mut hist = vec![0.0; bins];
        for y in y0..y1 {
            for x in x0..x1 {
                let b = ((img.get(x, y) as f64 - lo) / bins_w) as usize;
                hist[b.min(bins - 1)] += 1.0;
            }
        }
        let n = ((x1 - x0) * (y1 - y0)) as f64;
        let min = (n / 256.0).ceil();
        let limit = min + (clip * (n - min)).round();
        let excess: f64 = hist.iter().map(|&c| (c - limit).max(0.0)).sum();
        let hist: Vec<f64> = hist
            .iter()
            .map(|&c| c.min(limit) + excess / bins as f64)
            .collect();
        let b = (((v - lo) / bins_w) as usize).min(bins - 1);
        let below: f64 = hist[..b].iter().sum();
        let inside = (v - lo - b as f64 * bins_w + 1.0) / bins_w;
        (below + inside * hist[b]) / n
    };
    let centre = |k: usize, n: usize, len: usize| {
        let (a, b) = bounds(k, n, len);
        (a + b - 1) as f64 / 2.0
    };
    let pick = |p: f64, n: usize, len: usize| -> (usize, usize, f64) {
        for k in 0..n.saturating_sub(1) {
            let (c0, c1) = (centre(k, n, len), centre(k + 1, n, len));
            if p >= c0 && p < c1 {
                return (k, k + 1, (p - c0) / (c1 - c0));
            }
        }
        let k = if p < centre(0, n, len) { 0 } else { n - 1 };
        (k, k, 0.0)
    };
    let mut out = vec![0.0; w * h];
    for y in 0..h {
        let (ya, yb, fy) = pick(y as f64, ny, h);
        for x in 0..w {
            let (xa, xb, fx) = pick(x as f64, nx, w);
            let v = img.get(x, y) as f64;
            let f = (map(xa, ya, v) * (1.0 - fx) + map(xb, ya, v) * fx) * (1.0 - fy)
                + (map(xa, yb, v) * (1.0 - fx) + map(xb, yb, v) * fx) * fy;
            out[y * w + x] = lo + (hi - lo) * f;
        }
    }
    out
}

#[test]
fn clahe_matches_a_per_pixel_reference_in_8_and_16_bits() {
    for (scale, tile, clip) in [(255.0, 16, 0.01), (65535.0, 20, 0.02), (255.0, 32, 0.0)] {
        let img = speckle(70, 45, 13, scale);
        let step = format!("clahe:{tile}:{clip}");
        let d = rel_diff(&run(&img, &step), &naive_clahe(&img, tile, clip));
        assert!(d <= 1e-5, "{step} on 0..{scale}: {d:e}");
    }
    // The clip limit flattens the mapping: a tighter limit changes less.
    let img = speckle(70, 45, 13, 255.0);
    let change = |clip: f64| {
        let out = run(&img, &format!("clahe:16:{clip}"));
        rel_diff(&out, &as_f64(&img))
    };
    assert!(change(0.0) < change(0.05));
}

#[test]
fn the_chain_runs_the_switches_then_the_steps_in_order() {
    let img = speckle(30, 20, 17, 255.0);
    let settings = EnhanceSettings {
        invert: true,
        steps: enhance::parse_chain("highpass:2,stretch:5:95").unwrap(),
        ..Default::default()
    };
    let mut by_hand = img.clone();
    for s in ["invert", "highpass:2", "stretch:5:95"] {
        Step::parse(s).unwrap().apply(&mut by_hand);
    }
    assert_eq!(enhance::apply(&img, &settings).unwrap(), by_hand);
    // Reversed order is another result.
    let mut reversed = img.clone();
    for s in ["stretch:5:95", "highpass:2", "invert"] {
        Step::parse(s).unwrap().apply(&mut reversed);
    }
    assert_ne!(reversed, by_hand);
}

#[test]
fn steps_in_settings_are_written_and_read_as_text() {
    let settings = EnhanceSettings {
        steps: enhance::parse_chain("cap:2,clahe").unwrap(),
        ..Default::default()
    };
    let text = toml::to_string(&settings).unwrap();
    assert!(
        text.contains(r#"steps = ["cap:2", "clahe:64:0.01"]"#),
        "{text}"
    );
    let back: EnhanceSettings = toml::from_str(&text).unwrap();
    assert_eq!(back, settings);
    let bad = toml::from_str::<EnhanceSettings>(r#"steps = ["clahe:64:2"]"#).unwrap_err();
    assert!(
        bad.to_string().contains("'clahe:64:2': CLIP must be"),
        "{bad}"
    );
}

fn data(name: &str) -> String {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    dir.join(name).display().to_string()
}

#[test]
fn the_command_line_runs_the_chain_and_records_it() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (data("B001_1.tif"), data("B001_2.tif"));
    let nc = dir.path().join("pair.nc");
    let nc = nc.to_str().unwrap();
    tecpiv_ok(&[
        "piv",
        &a,
        &b,
        "-o",
        nc,
        "--window",
        "64",
        "--pre",
        "cap:2,clahe:64:0.01",
    ]);
    let field = tecpiv::output::read_field(std::path::Path::new(nc)).unwrap();
    assert!(
        field
            .provenance
            .settings
            .contains(r#"steps = ["cap:2", "clahe:64:0.01"]"#),
        "{}",
        field.provenance.settings
    );

    // `tecpiv pre` writes what the correlation sees, stretched to 16 bits.
    let png = dir.path().join("pre.png");
    tecpiv_ok(&[
        "pre",
        &a,
        "-o",
        png.to_str().unwrap(),
        "--pre",
        "highpass:3",
    ]);
    let shown = tecpiv::image_io::read_image(&png).unwrap();
    let frame = tecpiv::image_io::read_image(std::path::Path::new(&a)).unwrap();
    let expected = run(&frame, "highpass:3");
    let (lo, hi) = expected.min_max();
    let worst = shown
        .data
        .iter()
        .zip(&expected.data)
        .map(|(&s, &e)| (s as f64 - (e - lo) as f64 * 65535.0 / (hi - lo) as f64).abs())
        .fold(0.0, f64::max);
    assert!(worst <= 0.51, "pre image off by {worst} levels");

    // The field over the frame as the correlation saw it.
    let fig = dir.path().join("fig.png");
    tecpiv_ok(&[
        "render",
        nc,
        "--image",
        &a,
        "--pre",
        "localnorm",
        "-o",
        fig.to_str().unwrap(),
    ]);
    assert!(fig.exists());

    let help = String::from_utf8_lossy(&tecpiv(&["piv", "--help"]).stdout).into_owned();
    assert!(help.contains("localnorm:S1:S2 [default 4:6]"), "{help}");
}

#[test]
fn bad_steps_on_the_command_line_and_in_projects_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (data("B001_1.tif"), data("B001_2.tif"));
    let csv = dir.path().join("pair.csv");
    for (pre, message) in [
        ("sharpen", "unknown pre-processing step 'sharpen'"),
        ("clahe:4", "'clahe:4': TILE must be an integer from 8"),
        (
            "localnorm:-1",
            "'localnorm:-1': S1 must be a number above 0",
        ),
    ] {
        let out = tecpiv(&["piv", &a, &b, "-o", csv.to_str().unwrap(), "--pre", pre]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{pre}: {err}");
        assert!(err.contains(message), "{pre}: {err}");
    }
    assert!(!csv.exists());

    // `tecpiv pre` without a chain, or to a format it cannot write, leaves nothing behind.
    for (args, message) in [
        (vec!["-o", "seen.png"], "no pre-processing asked for"),
        (
            vec!["-o", "seen.jpg", "--pre", "localnorm"],
            "use .tif, .tiff or .png",
        ),
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_tecpiv"))
            .current_dir(dir.path())
            .arg("pre")
            .arg(&a)
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(message), "{args:?}: {err}");
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);

    let project = dir.path().join("project.toml");
    std::fs::write(
        &project,
        "[images]\nlist = [\"a.tif\", \"b.tif\"]\n[enhance]\nsteps = [\"wiener:1\"]\n\
         [piv]\nwindow = 32\n",
    )
    .unwrap();
    let err = tecpiv::project::Project::load(&project)
        .unwrap_err()
        .to_string();
    assert!(err.contains("project.toml"), "{err}");
    assert!(
        err.contains("'wiener:1': N must be an integer from 2"),
        "{err}"
    );
}
