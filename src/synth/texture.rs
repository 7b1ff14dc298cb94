//! Real texture with exact truth, the model the pre-processing tests and the validation report
//! share: a photograph of sand (PIVlab's Fuerteventura frame, `tests/data`) warped by a known
//! smooth field, B(x + d(x)) = A(x), with the Lanczos-4 warp of [`super::warp`], and lit
//! unevenly ([`Light`]: a lamp that moves, less exposure and a soft shadow in frame B) before
//! 8-bit quantisation.

use crate::error::Result;
use crate::image::Image;
use crate::image_io::read_image;
use std::f64::consts::TAU;
use std::path::Path;

/// The Fuerteventura photograph (640 × 360 px) of the source tree's `tests/data`.
pub fn photo() -> Result<Image> {
    read_image(&Path::new(env!("CARGO_MANIFEST_DIR")).join(PHOTO))
}

/// Where [`photo`] reads, relative to the source tree.
pub const PHOTO: &str = "tests/data/Fuerteventura_000000.jpeg";

/// The exact displacement at frame-A position (x, y): smooth, non-integer, u ≠ v.
pub fn smooth_field(x: f64, y: f64) -> (f64, f64) {
    (
        1.35 + 0.3 * (TAU * (x + 0.5 * y) / 500.0).sin(),
        -0.85 + 0.25 * (TAU * y / 400.0 + 0.3).cos(),
    )
}

/// The light of an unevenly lit pair: a lamp over a dim ambient light, moved between the
/// frames, less exposure and a soft shadow in frame B.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// Light where the lamp does not reach, as a fraction of its peak.
    pub ambient: f64,
    /// Standard deviation (px) of the lamp's Gaussian fall-off.
    pub falloff: f64,
    pub lamp_a: (f64, f64),
    pub lamp_b: (f64, f64),
    /// Frame B's exposure relative to frame A's.
    pub exposure_b: f64,
    pub shadow_centre: (f64, f64),
    /// Fraction of the light the shadow takes at its centre.
    pub shadow_depth: f64,
    pub shadow_sigma: f64,
}

/// A lamp with an 80-px fall-off over 5 % ambient light, moved by (200, 100) px; frame B
/// 12 % darker with a shadow 80 % deep (σ 15 px): without pre-processing the multi-pass error
/// is five times that under even light, three times that after `localnorm`.
pub const UNEVEN: Light = Light {
    ambient: 0.05,
    falloff: 80.0,
    lamp_a: (150.0, 80.0),
    lamp_b: (350.0, 180.0),
    exposure_b: 0.88,
    shadow_centre: (420.0, 200.0),
    shadow_depth: 0.8,
    shadow_sigma: 15.0,
};

impl Light {
    fn lamp(&self, x: f64, y: f64, (cx, cy): (f64, f64)) -> f64 {
        let r2 = (x - cx).powi(2) + (y - cy).powi(2);
        self.ambient + (1.0 - self.ambient) * (-r2 / (2.0 * self.falloff.powi(2))).exp()
    }

    fn shadow(&self, x: f64, y: f64) -> f64 {
        let (cx, cy) = self.shadow_centre;
        let r2 = (x - cx).powi(2) + (y - cy).powi(2);
        1.0 - self.shadow_depth * (-r2 / (2.0 * self.shadow_sigma.powi(2))).exp()
    }

    /// Frame A's light at (x, y).
    pub fn a(&self, x: f64, y: f64) -> f64 {
        self.lamp(x, y, self.lamp_a)
    }

    /// Frame B's light at (x, y).
    pub fn b(&self, x: f64, y: f64) -> f64 {
        self.exposure_b * self.lamp(x, y, self.lamp_b) * self.shadow(x, y)
    }
}

/// `data` (row-major, `w` wide) under the light `light(x, y)`, rounded to 8-bit grey levels.
pub fn lit(w: usize, h: usize, data: &[f64], light: impl Fn(f64, f64) -> f64) -> Result<Image> {
    let out = data
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            (v * light(x, y)).round().clamp(0.0, 255.0) as f32
        })
        .collect();
    Image::from_vec(w, h, out)
}

/// The photograph and its warp by [`smooth_field`], under even light and under `light`.
pub struct Pairs {
    pub even: (Image, Image),
    pub uneven: (Image, Image),
}

/// The pairs of [`photo`] under even light and under `light`.
pub fn pairs(light: &Light) -> Result<Pairs> {
    let a = photo()?;
    let (w, h) = (a.width, a.height);
    let b = super::warp::warp(&a, smooth_field);
    let a64: Vec<f64> = a.data.iter().map(|&v| v as f64).collect();
    Ok(Pairs {
        even: (lit(w, h, &a64, |_, _| 1.0)?, lit(w, h, &b, |_, _| 1.0)?),
        uneven: (
            lit(w, h, &a64, |x, y| light.a(x, y))?,
            lit(w, h, &b, |x, y| light.b(x, y))?,
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_uneven_light_is_the_stated_lamp_and_shadow() {
        // At the lamp's centre: full light; far away: the ambient light.
        assert!((UNEVEN.a(150.0, 80.0) - 1.0).abs() < 1e-12);
        assert!((UNEVEN.a(5000.0, 80.0) - 0.05).abs() < 1e-12);
        // Frame B at its lamp's centre: the exposure less the shadow's tail there,
        // 0.8·exp(−(70² + 20²)/(2·15²)) ≈ 6e-6.
        let tail = 0.8 * (-(70.0f64.powi(2) + 20.0f64.powi(2)) / 450.0).exp();
        assert!((UNEVEN.b(350.0, 180.0) - 0.88 * (1.0 - tail)).abs() < 1e-12);
        // At the shadow's centre: 20 % of what the lamp gives there.
        let lamp = UNEVEN.lamp(420.0, 200.0, UNEVEN.lamp_b);
        assert!((UNEVEN.b(420.0, 200.0) - 0.88 * 0.2 * lamp).abs() < 1e-12);
        let img = lit(2, 1, &[100.0, 300.0], |x, _| 0.5 + x).unwrap();
        assert_eq!(img.data, [50.0, 255.0]);
    }
}
