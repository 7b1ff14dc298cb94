//! Image enhancement applied on the fly to both frames before correlation and never stored
//! (TecPIV §3.2.2): inversion, Gaussian background subtraction, intensity normalisation.
//! All off by default; applied in that order.

use crate::error::{Error, Result};
use crate::image::Image;
use crate::kernels_cpu::enhance_affine;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// A Gaussian low-pass estimate of the background, subtracted from the image.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Background {
    /// Extent of the filter kernel in pixels (TecPIV used 100).
    pub window: usize,
    /// Standard deviation of the Gaussian in pixels (TecPIV used 10).
    pub sigma: f64,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnhanceSettings {
    /// Dark particles on a bright model become bright: v → (min + max) − v.
    pub invert: bool,
    pub background: Option<Background>,
    /// Linear stretch of the frame's range to [0, 1].
    pub normalize: bool,
}

impl EnhanceSettings {
    pub fn is_identity(&self) -> bool {
        !self.invert && self.background.is_none() && !self.normalize
    }

    pub fn check(&self) -> Result<()> {
        if let Some(bg) = self.background {
            if bg.window < 1 || bg.sigma.is_nan() || bg.sigma <= 0.0 {
                return Err(Error::Settings(format!(
                    "background subtraction needs a window ≥ 1 px and σ > 0 (got {} px, σ = {})",
                    bg.window, bg.sigma
                )));
            }
        }
        Ok(())
    }
}

/// Returns the enhanced copy of `img` (or a plain copy when nothing is enabled).
pub fn apply(img: &Image, settings: &EnhanceSettings) -> Result<Image> {
    settings.check()?;
    let mut out = img.clone();
    if settings.invert {
        invert(&mut out);
    }
    if let Some(bg) = settings.background {
        subtract_background(&mut out, &bg);
    }
    if settings.normalize {
        normalize(&mut out);
    }
    Ok(out)
}

pub fn invert(img: &mut Image) {
    affine(img, enhance_affine::MODE_INVERT);
}

/// Image minus its Gaussian blur, clipped at zero (particles are brighter than the background).
pub fn subtract_background(img: &mut Image, bg: &Background) {
    let blurred = gaussian_blur(img, bg);
    img.data
        .par_iter_mut()
        .zip(blurred.data.par_iter())
        .for_each(|(v, &b)| *v = (*v - b).max(0.0));
}

/// Linear stretch of [min, max] to [0, 1]; a constant image becomes 0.
pub fn normalize(img: &mut Image) {
    affine(img, enhance_affine::MODE_NORMALIZE);
}

/// The grey-level maps of the `enhance_affine` kernel, with its coefficients.
fn affine(img: &mut Image, mode: u32) {
    let (lo, hi) = img.min_max();
    let (offset, scale) = enhance_affine::coefficients(mode, lo, hi);
    img.data
        .par_iter_mut()
        .for_each(|v| *v = (*v - offset) * scale);
}

/// Normalised Gaussian weights for offsets −r … r, r = window / 2.
pub fn gaussian_kernel(bg: &Background) -> Vec<f32> {
    let r = (bg.window / 2) as i64;
    let w: Vec<f64> = (-r..=r)
        .map(|k| (-(k as f64).powi(2) / (2.0 * bg.sigma * bg.sigma)).exp())
        .collect();
    let sum: f64 = w.iter().sum();
    w.iter().map(|&x| (x / sum) as f32).collect()
}

/// Separable Gaussian blur with edge pixels replicated.
pub fn gaussian_blur(img: &Image, bg: &Background) -> Image {
    let kernel = gaussian_kernel(bg);
    let r = (kernel.len() / 2) as i64;
    let (w, h) = (img.width, img.height);
    let mut rows = Image::zeros(w, h);
    rows.data
        .par_chunks_mut(w)
        .zip(img.data.par_chunks(w))
        .for_each(|(out, src)| {
            for (x, o) in out.iter_mut().enumerate() {
                *o = kernel
                    .iter()
                    .enumerate()
                    .map(|(i, &k)| {
                        k * src[(x as i64 + i as i64 - r).clamp(0, w as i64 - 1) as usize]
                    })
                    .sum();
            }
        });
    let mut out = Image::zeros(w, h);
    out.data.par_chunks_mut(w).enumerate().for_each(|(y, dst)| {
        for (i, &k) in kernel.iter().enumerate() {
            let sy = (y as i64 + i as i64 - r).clamp(0, h as i64 - 1) as usize;
            for (d, &s) in dst.iter_mut().zip(rows.row(sy)) {
                *d += k * s;
            }
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invert_keeps_the_range() {
        let mut img = Image::from_vec(3, 1, vec![10.0, 20.0, 250.0]).unwrap();
        invert(&mut img);
        assert_eq!(img.data, vec![250.0, 240.0, 10.0]);
    }

    #[test]
    fn background_of_a_ramp_plus_spike_leaves_the_spike() {
        // A linear ramp is preserved by a symmetric normalised blur away from the edges, so only
        // the spike survives the subtraction there.
        let (w, h) = (64, 64);
        let mut data: Vec<f32> = (0..w * h).map(|i| 100.0 + (i % w) as f32).collect();
        data[32 * w + 32] += 500.0;
        let mut img = Image::from_vec(w, h, data).unwrap();
        let bg = Background {
            window: 20,
            sigma: 4.0,
        };
        let k = gaussian_kernel(&bg);
        subtract_background(&mut img, &bg);
        let centre = k[k.len() / 2];
        assert!((img.get(32, 32) - 500.0 * (1.0 - centre * centre)).abs() < 1e-2);
        assert!(img.get(20, 20).abs() < 1e-3);
    }

    #[test]
    fn normalize_maps_to_unit_range_and_rejects_bad_settings() {
        let mut img = Image::from_vec(2, 1, vec![5.0, 9.0]).unwrap();
        normalize(&mut img);
        assert_eq!(img.data, vec![0.0, 1.0]);
        let s = EnhanceSettings {
            background: Some(Background {
                window: 10,
                sigma: 0.0,
            }),
            ..Default::default()
        };
        assert!(apply(&img, &s).is_err());
    }
}
