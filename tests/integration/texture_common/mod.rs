//! Real texture with exact truth: a photograph of sand (PIVlab's Fuerteventura frame) warped
//! by a known field, B(x + d(x)) = A(x), with the Lanczos-4 warp of `synth::warp`, optionally with each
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

/// Frame B (unquantised): at each pixel p, the A position x with x + d(x) + j(x) = p
/// ([`tecpiv::synth::warp`]), `d` the smooth field and `j` the grains' own motion (tabulated per
/// pixel and read bilinearly).
pub fn warp(
    a: &Image,
    d: impl Fn(f64, f64) -> (f64, f64) + Sync,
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
    tecpiv::synth::warp::warp(a, |x, y| {
        let (u, v) = d(x, y);
        let (ju, jv) = table.as_ref().map_or((0.0, 0.0), |t| t.at(x, y));
        (u + ju, v + jv)
    })
}

/// `data` rounded to 8-bit grey levels.
pub fn quantised(width: usize, height: usize, data: &[f64]) -> Image {
    let out = data
        .iter()
        .map(|&v| v.round().clamp(0.0, 255.0) as f32)
        .collect();
    Image::from_vec(width, height, out).unwrap()
}
