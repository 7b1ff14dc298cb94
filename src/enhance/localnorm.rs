//! Local mean and variance normalisation: h = I − G_s1·I, out = h / sqrt(G_s2·h² + ε).
//! A lamp's gradient, an exposure change or a soft shadow scale the texture's contrast and
//! shift its mean over distances much larger than a particle; dividing by the local standard
//! deviation removes both, so the two frames of a pair correlate as if lit alike.

use super::blur::{blur_map, blur_map_into, gaussian_of};
use crate::image::Image;
use rayon::prelude::*;

/// Floor of the local variance, as a fraction of the frame's mean local variance: a blank or
/// saturated patch stays near zero instead of amplifying its noise without bound.
pub const VARIANCE_FLOOR: f64 = 1e-4;

pub fn apply(img: &mut Image, sigma_mean: f64, sigma_var: f64) {
    // The frame's own buffer, free once h is made, takes the local variance.
    let h = blur_map(img, &gaussian_of(sigma_mean), |v| v, |v, m| v - m);
    let mut var = std::mem::replace(img, h);
    blur_map_into(img, &gaussian_of(sigma_var), |h| h * h, |_, s| s, &mut var);
    let mean_var =
        var.data.par_iter().map(|&v| v as f64).sum::<f64>() / var.data.len().max(1) as f64;
    let floor = (VARIANCE_FLOOR * mean_var) as f32;
    img.data
        .par_iter_mut()
        .zip(var.data.par_iter())
        .for_each(|(v, &s)| {
            let d = s.max(0.0) + floor;
            *v = if d > 0.0 { *v / d.sqrt() } else { 0.0 };
        });
}
