//! Pre-processing applied on the fly to both frames before correlation and never stored: an
//! ordered chain of steps (one module each), so that lamps, exposure flicker and shadows of a
//! real experiment do not decide the correlation. The project's and the command line's older
//! switches (`invert`, `background`, `normalize`) run first, in that order, then `steps`.

mod blur;
mod cap;
pub(crate) mod clahe;
mod convolve;
mod highpass;
pub(crate) mod localnorm;
mod quantile;
mod step;
mod stretch;
pub mod temporal;
mod wiener;

pub use blur::{gaussian, gaussian_blur, gaussian_kernel, gaussian_of, subtract_background};
pub use step::{parse_chain, steps_help, Step};
pub use temporal::{FrameSpan, TemporalMode, TemporalSource};

use crate::error::{Error, Result};
use crate::image::Image;
use crate::image_io::Grey;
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

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnhanceSettings {
    /// How colour frames become grey when read (Rec. 709 luminance unless set).
    #[serde(skip_serializing_if = "Grey::is_default")]
    pub grey: Grey,
    /// Dark particles on a bright model become bright: v → (min + max) − v.
    pub invert: bool,
    pub background: Option<Background>,
    /// Linear stretch of the frame's range to [0, 1].
    pub normalize: bool,
    /// The chain after the switches above, in order (`["cap:2", "clahe:64:0.01"]`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub steps: Vec<Step>,
    /// A background subtracted from every frame of a series as it is read, before the chain
    /// (`tecpiv run` only): the min, mean or median of the frames, or an image file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub temporal_background: Option<TemporalSource>,
    /// The frames a computed background is made of, `A:B[:STEP]` (all when absent).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub temporal_frames: Option<FrameSpan>,
    /// Memory the background's first pass may hold, MiB (4096 when absent).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub temporal_memory_mib: Option<u64>,
    /// The background a batch subtracted (file, SHA-256 of its values, frames), written into
    /// each output's provenance; set by the batch, never read from a project.
    #[serde(skip_deserializing, skip_serializing_if = "Option::is_none")]
    pub temporal_background_used: Option<String>,
}

impl EnhanceSettings {
    pub fn is_identity(&self) -> bool {
        !self.invert && self.background.is_none() && !self.normalize && self.steps.is_empty()
    }

    /// Every step in the order it runs: the switches, then `steps`.
    pub fn chain(&self) -> Vec<Step> {
        let switches = [
            self.invert.then_some(Step::Invert),
            self.background.map(Step::Background),
            self.normalize.then_some(Step::Normalize),
        ];
        switches
            .into_iter()
            .flatten()
            .chain(self.steps.iter().copied())
            .collect()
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
        self.steps.iter().try_for_each(Step::check)
    }
}

/// Returns the pre-processed copy of `img` (or a plain copy when the chain is empty).
pub fn apply(img: &Image, settings: &EnhanceSettings) -> Result<Image> {
    settings.check()?;
    let mut out = img.clone();
    for step in settings.chain() {
        step.apply(&mut out);
    }
    Ok(out)
}

pub fn invert(img: &mut Image) {
    affine(img, enhance_affine::MODE_INVERT);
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
