//! Read time and memory of one 50-Mpixel frame (8688×5792) as JPEG (quality 95), 8-bit and
//! 16-bit TIFF.
//!
//! `cargo bench --bench decode` makes the frames once under `target/bench-data/decode/` from the
//! real photo `tests/data/Fuerteventura_000000.jpeg`, upscaled bilinearly with ±12 grey levels
//! of noise per channel (so the JPEG is as hard to compress as a textured model photo; the
//! `image` crate's encoder writes 4:4:4, no chroma subsampling; the TIFFs are tecpiv's own,
//! Deflate with a predictor in strips), then
//! reads each in a child process of its own: the first read gives the peak memory (VmHWM) over
//! the resident size before it, the median of further reads the time. `cargo bench --bench
//! decode -- FILE…` reads the given files instead. The transient is the peak beyond the grey
//! `f32` frame the read returns, the file's bytes included.

use image::codecs::jpeg::JpegEncoder;
use image::{ImageEncoder, RgbImage};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;
use tecpiv::image::Image;
use tecpiv::image_io::{read_image, write_image, BitDepth};

const WIDTH: u32 = 8688;
const HEIGHT: u32 = 5792;
const REPEATS: usize = 5;

fn status_mb(key: &str) -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with(key))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|kb| kb.parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// Child: read `path` once for the peak, then `REPEATS` times for the time; one JSON line.
fn measure(path: &Path) {
    let before = status_mb("VmRSS:");
    let t = Instant::now();
    let img = read_image(path).unwrap();
    let first = t.elapsed().as_secs_f64();
    let peak = status_mb("VmHWM:") - before;
    drop(img);
    let mut times: Vec<f64> = (0..REPEATS)
        .map(|_| {
            let t = Instant::now();
            let img = read_image(path).unwrap();
            let s = t.elapsed().as_secs_f64();
            drop(img);
            s
        })
        .collect();
    times.push(first);
    times.sort_by(f64::total_cmp);
    let img = read_image(path).unwrap();
    let frame_mb = (img.data.len() * 4) as f64 / (1 << 20) as f64;
    let file_mb = std::fs::metadata(path).map_or(0, |m| m.len()) as f64 / (1 << 20) as f64;
    println!(
        "{{\"file\": \"{}\", \"width\": {}, \"height\": {}, \"file_mb\": {file_mb:.1}, \"seconds\": {:.3}, \"peak_mb\": {peak:.0}, \"frame_mb\": {frame_mb:.0}, \"transient_mb\": {:.0}, \"transient_over_frame\": {:.2}, \"threads\": {}}}",
        path.file_name().unwrap().to_string_lossy(),
        img.width,
        img.height,
        times[times.len() / 2],
        peak - frame_mb,
        (peak - frame_mb) / frame_mb,
        rayon::current_num_threads()
    );
}

/// The real photo upscaled to 50 Mpixel with noise, as 8-bit RGB.
fn photo() -> RgbImage {
    let src = image::open(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/Fuerteventura_000000.jpeg"),
    )
    .unwrap()
    .to_rgb8();
    let (sw, sh) = (src.width() as f32, src.height() as f32);
    let mut seed = 2026u64;
    RgbImage::from_fn(WIDTH, HEIGHT, |x, y| {
        let fx = (x as f32 + 0.5) * sw / WIDTH as f32 - 0.5;
        let fy = (y as f32 + 0.5) * sh / HEIGHT as f32 - 0.5;
        let (x0, y0) = (fx.floor().max(0.0), fy.floor().max(0.0));
        let (tx, ty) = (fx - x0, fy - y0);
        let at = |dx: u32, dy: u32, c: usize| {
            let xi = (x0 as u32 + dx).min(src.width() - 1);
            let yi = (y0 as u32 + dy).min(src.height() - 1);
            f32::from(src.get_pixel(xi, yi)[c])
        };
        image::Rgb(std::array::from_fn(|c| {
            let v = (1.0 - ty) * ((1.0 - tx) * at(0, 0, c) + tx * at(1, 0, c))
                + ty * ((1.0 - tx) * at(0, 1, c) + tx * at(1, 1, c));
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let noise = ((seed >> 33) % 25) as f32 - 12.0;
            (v + noise).round().clamp(0.0, 255.0) as u8
        }))
    })
}

/// The three frames, written once.
fn frames(dir: &Path) -> Vec<PathBuf> {
    let jpeg = dir.join("photo50_q95.jpg");
    let tif8 = dir.join("photo50_u8.tif");
    let tif16 = dir.join("photo50_u16.tif");
    if ![&jpeg, &tif8, &tif16].iter().all(|p| p.is_file()) {
        std::fs::create_dir_all(dir).unwrap();
        eprintln!("making the 50-Mpixel frames under {}", dir.display());
        let rgb = photo();
        let file = std::io::BufWriter::new(std::fs::File::create(&jpeg).unwrap());
        JpegEncoder::new_with_quality(file, 95)
            .write_image(rgb.as_raw(), WIDTH, HEIGHT, image::ExtendedColorType::Rgb8)
            .unwrap();
        let grey = read_image(&jpeg).unwrap();
        write_image(&tif8, &grey, BitDepth::U8).unwrap();
        let scaled: Vec<f32> = grey.data.iter().map(|v| v * 257.0).collect();
        let grey16 = Image::from_vec(grey.width, grey.height, scaled).unwrap();
        write_image(&tif16, &grey16, BitDepth::U16).unwrap();
    }
    vec![jpeg, tif8, tif16]
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    if let Some(i) = args.iter().position(|a| a == "--measure") {
        measure(Path::new(&args[i + 1]));
        return;
    }
    let files: Vec<PathBuf> = if args.is_empty() {
        frames(&Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-data/decode"))
    } else {
        args.iter().map(PathBuf::from).collect()
    };
    let exe = std::env::current_exe().unwrap();
    for f in &files {
        let out = Command::new(&exe).arg("--measure").arg(f).output().unwrap();
        if !out.status.success() {
            eprintln!("{}: {}", f.display(), String::from_utf8_lossy(&out.stderr));
        }
        print!("{}", String::from_utf8_lossy(&out.stdout));
    }
}
