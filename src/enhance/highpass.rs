//! High-pass: the image minus its Gaussian blur, signed (unlike `background`, nothing is
//! clipped, so dark and bright texture both survive).

use super::blur::{blur_map, gaussian_of};
use crate::image::Image;

pub fn apply(img: &mut Image, sigma: f64) {
    *img = blur_map(img, &gaussian_of(sigma), |v| v, |v, low| v - low);
}
