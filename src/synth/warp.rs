//! A real photograph moved by a known field: frame B(p) = A(x) where x + d(x) = p, so that the
//! pair obeys the project convention B(x + d(x)) = A(x) exactly up to the interpolation of A.
//! Lanczos-4 interpolation (8 × 8 taps, normalised) keeps the texture's fine detail, which a
//! bilinear or cubic resampling would blur into a bias of the measured displacement.

use crate::grid::Roi;
use crate::image::Image;
use rayon::prelude::*;

/// Lanczos kernel of order 4.
fn lanczos(t: f64) -> f64 {
    const A: f64 = 4.0;
    if t == 0.0 {
        return 1.0;
    }
    if t.abs() >= A {
        return 0.0;
    }
    let p = std::f64::consts::PI * t;
    A * p.sin() * (p / A).sin() / (p * p)
}

/// `img` at (x, y) by Lanczos-4 interpolation, edges replicated.
pub fn sample_lanczos(img: &Image, x: f64, y: f64) -> f64 {
    let (x0, y0) = (x.floor() as i64, y.floor() as i64);
    let taps = |c: f64, c0: i64| -> [(i64, f64); 8] {
        let mut t = [(0i64, 0.0); 8];
        for (i, k) in (c0 - 3..=c0 + 4).enumerate() {
            t[i] = (k, lanczos(c - k as f64));
        }
        let sum: f64 = t.iter().map(|p| p.1).sum();
        t.map(|(k, w)| (k, w / sum))
    };
    let (tx, ty) = (taps(x, x0), taps(y, y0));
    let mut s = 0.0;
    for &(ky, wy) in &ty {
        let yy = ky.clamp(0, img.height as i64 - 1) as usize;
        for &(kx, wx) in &tx {
            let xx = kx.clamp(0, img.width as i64 - 1) as usize;
            s += wy * wx * img.get(xx, yy) as f64;
        }
    }
    s
}

/// The frame-A position x with x + d(x) = p, by fixed-point iteration (it converges for any
/// field whose gradient is well below one).
pub fn source_of(p: (f64, f64), flow: &impl Fn(f64, f64) -> (f64, f64)) -> (f64, f64) {
    let (mut x, mut y) = p;
    for _ in 0..30 {
        let (u, v) = flow(x, y);
        (x, y) = (p.0 - u, p.1 - v);
    }
    (x, y)
}

/// Frame B over `region` of `a` (row-major, unquantised): each pixel p samples `a` at the
/// position x with x + flow(x) = p. Positions and `flow` are in `a`'s pixel coordinates, so a
/// crop of a large frame takes its texture from beyond the crop's edges.
pub fn warp_region(
    a: &Image,
    region: Roi,
    flow: impl Fn(f64, f64) -> (f64, f64) + Sync,
) -> Vec<f64> {
    let width = region.x1 - region.x0;
    (region.y0..region.y1)
        .into_par_iter()
        .flat_map_iter(|py| {
            let flow = &flow;
            (region.x0..region.x0 + width).map(move |px| {
                let (x, y) = source_of((px as f64, py as f64), flow);
                sample_lanczos(a, x, y)
            })
        })
        .collect()
}

/// [`warp_region`] over the whole of `a`.
pub fn warp(a: &Image, flow: impl Fn(f64, f64) -> (f64, f64) + Sync) -> Vec<f64> {
    let whole = Roi {
        x0: 0,
        y0: 0,
        x1: a.width,
        y1: a.height,
    };
    warp_region(a, whole, flow)
}

/// `values` as an image, rounded to whole grey levels and clipped to `[0, max]` when `max` is
/// given (the quantisation of the camera's frames).
pub fn to_image(width: usize, height: usize, values: &[f64], max: Option<f64>) -> Image {
    let data = values
        .iter()
        .map(|&v| match max {
            Some(m) => v.round().clamp(0.0, m) as f32,
            None => v as f32,
        })
        .collect();
    Image {
        width,
        height,
        data,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A linear ramp is reproduced by the normalised Lanczos taps, so a uniform shift of a
    /// ramp is the ramp minus the shift's projection on its gradient.
    #[test]
    fn a_shifted_ramp_is_exact() {
        let (w, h) = (40, 30);
        let data = (0..w * h)
            .map(|i| (2.0 * (i % w) as f32) + 0.5 * (i / w) as f32)
            .collect();
        let a = Image::from_vec(w, h, data).unwrap();
        let b = warp(&a, |_, _| (1.3, -0.6));
        for y in 8..h - 8 {
            for x in 8..w - 8 {
                let want = 2.0 * (x as f64 - 1.3) + 0.5 * (y as f64 + 0.6);
                assert!(
                    (b[y * w + x] - want).abs() < 0.05,
                    "{x},{y}: {}",
                    b[y * w + x]
                );
            }
        }
    }

    #[test]
    fn the_source_position_moves_back_along_the_field() {
        let flow = |x: f64, y: f64| (0.01 * y + 0.4, -0.02 * x);
        let p = (50.0, 20.0);
        let (x, y) = source_of(p, &flow);
        let (u, v) = flow(x, y);
        assert!((x + u - p.0).abs() < 1e-9 && (y + v - p.1).abs() < 1e-9);
    }
}
