//! The separable Gaussian blur with replicated edges that the background, high-pass and
//! local-normalisation steps share (and the `enhance_blur` kernel's twin reproduces).

use super::Background;
use crate::image::Image;
use rayon::prelude::*;

/// Image minus its Gaussian blur, clipped at zero (particles are brighter than the background).
pub fn subtract_background(img: &mut Image, bg: &Background) {
    let blurred = gaussian_blur(img, bg);
    img.data
        .par_iter_mut()
        .zip(blurred.data.par_iter())
        .for_each(|(v, &b)| *v = (*v - b).max(0.0));
}

/// Gaussian blur of σ px with a kernel reaching 3σ each side.
pub fn gaussian(img: &Image, sigma: f64) -> Image {
    gaussian_blur(img, &gaussian_of(sigma))
}

/// The blur of [`gaussian`]: σ px, the kernel reaching 3σ each side.
pub fn gaussian_of(sigma: f64) -> Background {
    Background {
        window: 2 * (3.0 * sigma).ceil() as usize,
        sigma,
    }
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
    // Each row padded with its replicated edge pixels, so that the tap loop runs over
    // contiguous slices without a clamp and the compiler vectorises it; the taps still add
    // in the order the kernel twin adds them.
    let pad = r as usize;
    rows.data
        .par_chunks_mut(w.max(1))
        .zip(img.data.par_chunks(w.max(1)))
        .for_each_init(
            || vec![0.0f32; w + 2 * pad],
            |padded, (out, src)| {
                let (first, last) = (src[0], src[w - 1]);
                padded[..pad].fill(first);
                padded[pad..pad + w].copy_from_slice(src);
                padded[pad + w..].fill(last);
                for (i, &k) in kernel.iter().enumerate() {
                    for (o, &s) in out.iter_mut().zip(&padded[i..i + w]) {
                        *o += k * s;
                    }
                }
            },
        );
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
