//! High-pass: the image minus its Gaussian blur, signed (unlike `background`, nothing is
//! clipped, so dark and bright texture both survive).

use super::blur::gaussian;
use crate::image::Image;
use rayon::prelude::*;

pub fn apply(img: &mut Image, sigma: f64) {
    let low = gaussian(img, sigma);
    img.data
        .par_iter_mut()
        .zip(low.data.par_iter())
        .for_each(|(v, &l)| *v -= l);
}
