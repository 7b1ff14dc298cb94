//! Intensity capping (Shavit, Lowe & Steinbuck 2007): grey levels above median + k·σ of the
//! frame are set to that level, so that a few glints or saturated grains do not dominate the
//! correlation peak of their windows.

use super::quantile::{mean_std, quantile};
use crate::image::Image;
use rayon::prelude::*;

pub fn apply(img: &mut Image, k: f64) {
    let level = cap_level(&img.data, k);
    img.data.par_iter_mut().for_each(|v| *v = v.min(level));
}

/// median + k·σ (population σ) of the frame.
pub fn cap_level(data: &[f32], k: f64) -> f32 {
    let (_, std) = mean_std(data);
    (quantile(data, 0.5) as f64 + k * std) as f32
}
