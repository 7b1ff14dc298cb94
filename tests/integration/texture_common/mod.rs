//! Real texture with exact truth: a photograph of sand (PIVlab's Fuerteventura frame) warped
//! by a known field, B(x + d(x)) = A(x), with the Lanczos-4 warp of `synth::warp`, optionally with each
//! grain's own random motion on top ([`JitterField`], the model of `tecpiv synth --jitter`),
//! whose truth stays the smooth field.

use tecpiv::image::Image;
pub use tecpiv::synth::texture::smooth_field;
use tecpiv::synth::JitterField;

/// The Fuerteventura photograph ([`tecpiv::synth::texture::photo`]).
pub fn photo() -> Image {
    tecpiv::synth::texture::photo().unwrap()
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
    tecpiv::synth::texture::lit(width, height, data, |_, _| 1.0).unwrap()
}
