//! Percentile contrast stretch (PIVlab's auto contrast, MATLAB `stretchlim`): the lo and hi
//! percentiles go to 0 and 1 and the levels beyond are clipped, so that a few saturated or
//! black pixels do not set the scale as they do for `normalize`.

use super::quantile::quantiles;
use crate::image::Image;
use rayon::prelude::*;

pub fn apply(img: &mut Image, lo_percent: f64, hi_percent: f64) {
    let [lo, hi] = quantiles(&img.data, [lo_percent / 100.0, hi_percent / 100.0]);
    let scale = if hi > lo { 1.0 / (hi - lo) } else { 0.0 };
    img.data
        .par_iter_mut()
        .for_each(|v| *v = ((*v - lo) * scale).clamp(0.0, 1.0));
}
