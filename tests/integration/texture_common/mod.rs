//! Real texture with exact truth: a photograph of sand (PIVlab's Fuerteventura frame) warped
//! by a known field, B(x + d(x)) = A(x), with a Lanczos-4 interpolation, optionally with each
//! grain's own random motion on top ([`JitterField`], the model of `tecpiv synth --jitter`),
//! whose truth stays the smooth field.

use std::path::Path;
use tecpiv::image::Image;
use tecpiv::image_io::read_image;
use tecpiv::synth::JitterField;

pub fn photo() -> Image {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/Fuerteventura_000000.jpeg");
    read_image(&path).unwrap()
}

/// The exact displacement at frame-A position (x, y): smooth, non-integer, u ≠ v.
pub fn smooth_field(x: f64, y: f64) -> (f64, f64) {
    use std::f64::consts::TAU;
    (
        1.35 + 0.3 * (TAU * (x + 0.5 * y) / 500.0).sin(),
        -0.85 + 0.25 * (TAU * y / 400.0 + 0.3).cos(),
    )
}

/// Lanczos kernel of order 4.
fn lanczos(t: f64) -> f64 {
    const A: f64 = 4.0;
    if t == 0.0 {
        return 1.0;
    }
    if t.abs() >= A {
        return 0.0;
    }
    let p = std::f64::consts::PI * t;
    A * p.sin() * (p / A).sin() / (p * p)
}

/// `img` at (x, y) by Lanczos-4 interpolation, edges replicated.
fn sample(img: &Image, x: f64, y: f64) -> f64 {
    let (x0, y0) = (x.floor() as i64, y.floor() as i64);
    let taps = |c: f64, c0: i64| -> Vec<(i64, f64)> {
        let t: Vec<(i64, f64)> = (c0 - 3..=c0 + 4)
            .map(|k| (k, lanczos(c - k as f64)))
            .collect();
        let sum: f64 = t.iter().map(|p| p.1).sum();
        t.into_iter().map(|(k, w)| (k, w / sum)).collect()
    };
    let (tx, ty) = (taps(x, x0), taps(y, y0));
    let mut s = 0.0;
    for &(ky, wy) in &ty {
        let yy = ky.clamp(0, img.height as i64 - 1) as usize;
        for &(kx, wx) in &tx {
            let xx = kx.clamp(0, img.width as i64 - 1) as usize;
            s += wy * wx * img.get(xx, yy) as f64;
        }
    }
    s
}

/// A table of a field at every pixel, read between pixels bilinearly (edges replicated).
struct Table {
    width: usize,
    height: usize,
    u: Vec<f64>,
    v: Vec<f64>,
}

impl Table {
    fn at(&self, x: f64, y: f64) -> (f64, f64) {
        let cx = x.clamp(0.0, (self.width - 1) as f64);
        let cy = y.clamp(0.0, (self.height - 1) as f64);
        let (x0, y0) = (cx.floor() as usize, cy.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(self.width - 1), (y0 + 1).min(self.height - 1));
        let (fx, fy) = (cx - x0 as f64, cy - y0 as f64);
        let lerp = |t: &[f64]| {
            let row = |y: usize| t[y * self.width + x0] * (1.0 - fx) + t[y * self.width + x1] * fx;
            row(y0) * (1.0 - fy) + row(y1) * fy
        };
        (lerp(&self.u), lerp(&self.v))
    }
}

/// Frame B (unquantised): at each pixel p, the A position x with x + d(x) + j(x) = p by
/// fixed-point iteration, `d` the smooth field and `j` the grains' own motion (tabulated per
/// pixel and read bilinearly).
pub fn warp(
    a: &Image,
    d: impl Fn(f64, f64) -> (f64, f64),
    jitter: Option<&JitterField>,
) -> Vec<f64> {
    let table = jitter.map(|j| {
        let (u, v) = j.tabulate(a.width, a.height);
        Table {
            width: a.width,
            height: a.height,
            u,
            v,
        }
    });
    let mut out = Vec::with_capacity(a.data.len());
    for py in 0..a.height {
        for px in 0..a.width {
            let (p, q) = (px as f64, py as f64);
            let (mut x, mut y) = (p, q);
            for _ in 0..30 {
                let (u, v) = d(x, y);
                let (ju, jv) = table.as_ref().map_or((0.0, 0.0), |t| t.at(x, y));
                (x, y) = (p - u - ju, q - v - jv);
            }
            out.push(sample(a, x, y));
        }
    }
    out
}

/// `data` rounded to 8-bit grey levels.
pub fn quantised(width: usize, height: usize, data: &[f64]) -> Image {
    let out = data
        .iter()
        .map(|&v| v.round().clamp(0.0, 255.0) as f32)
        .collect();
    Image::from_vec(width, height, out).unwrap()
}
