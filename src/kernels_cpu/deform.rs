//! Twin of `shaders/deform.wgsl`: resamples a frame along a displacement predictor given on the
//! vector grid, out(x) = image(x + factor·d(x)), with d interpolated bilinearly between the grid's
//! vectors (held constant beyond the outermost ones) and the image sampled bilinearly, by Keys'
//! bicubic convolution, or by a cubic B-spline (the image buffer then holds B-spline
//! coefficients, see [`bspline_coefficients`]). Samples outside the frame take the edge value.
//!
//! `factor` is 1 to deform frame B only, and −½ / +½ for frames A / B in symmetric deformation.
//!
//! Bindings: 0 `params` (uniform [`DeformParams`]), 1 `image` (storage f32, width × height),
//! 2 `grid_u` and 3 `grid_v` (storage f32, grid_ny × grid_nx, x fastest), 4 `out` (storage f32).

use bytemuck::{Pod, Zeroable};
use rayon::prelude::*;

pub const INTERP_BILINEAR: u32 = 0;
pub const INTERP_BICUBIC: u32 = 1;
pub const INTERP_BSPLINE: u32 = 2;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct DeformParams {
    pub width: u32,
    pub height: u32,
    pub grid_nx: u32,
    pub grid_ny: u32,
    /// Position (pixels) of vector (0, 0).
    pub grid_x0: f32,
    pub grid_y0: f32,
    /// Distance between neighbouring vectors (pixels).
    pub grid_dx: f32,
    pub grid_dy: f32,
    pub factor: f32,
    pub interpolation: u32,
    pub _pad: [u32; 2],
}

/// The predictor at pixel position (x, y): bilinear between grid vectors, clamped at the edges.
#[inline]
pub fn predictor_at(
    p: &DeformParams,
    grid_u: &[f32],
    grid_v: &[f32],
    x: f32,
    y: f32,
) -> (f32, f32) {
    let (nx, ny) = (p.grid_nx as usize, p.grid_ny as usize);
    let gx = ((x - p.grid_x0) / p.grid_dx).clamp(0.0, (nx - 1) as f32);
    let gy = ((y - p.grid_y0) / p.grid_dy).clamp(0.0, (ny - 1) as f32);
    let (i0, j0) = (
        (gx as usize).min(nx.saturating_sub(2)),
        (gy as usize).min(ny.saturating_sub(2)),
    );
    let (i1, j1) = ((i0 + 1).min(nx - 1), (j0 + 1).min(ny - 1));
    let (fx, fy) = (gx - i0 as f32, gy - j0 as f32);
    let lerp2 = |g: &[f32]| {
        let top = g[j0 * nx + i0] * (1.0 - fx) + g[j0 * nx + i1] * fx;
        let bottom = g[j1 * nx + i0] * (1.0 - fx) + g[j1 * nx + i1] * fx;
        top * (1.0 - fy) + bottom * fy
    };
    (lerp2(grid_u), lerp2(grid_v))
}

/// Keys' cubic convolution kernel (a = −½) weights for the four taps around fraction t.
#[inline]
fn keys_weights(t: f32) -> [f32; 4] {
    let a = -0.5f32;
    let w = |x: f32| {
        let x = x.abs();
        if x <= 1.0 {
            (a + 2.0) * x * x * x - (a + 3.0) * x * x + 1.0
        } else if x < 2.0 {
            a * x * x * x - 5.0 * a * x * x + 8.0 * a * x - 4.0 * a
        } else {
            0.0
        }
    };
    [w(1.0 + t), w(t), w(1.0 - t), w(2.0 - t)]
}

/// Cubic B-spline basis weights for the four taps around fraction t.
#[inline]
fn bspline_weights(t: f32) -> [f32; 4] {
    let s = 1.0 - t;
    [
        s * s * s / 6.0,
        (4.0 - 6.0 * t * t + 3.0 * t * t * t) / 6.0,
        (1.0 + 3.0 * t + 3.0 * t * t - 3.0 * t * t * t) / 6.0,
        t * t * t / 6.0,
    ]
}

/// The image (or coefficient plane) sampled at (x, y).
#[inline]
pub fn sample(p: &DeformParams, image: &[f32], x: f32, y: f32) -> f32 {
    let (w, h) = (p.width as i64, p.height as i64);
    let at = |i: i64, j: i64| image[(j.clamp(0, h - 1) * w + i.clamp(0, w - 1)) as usize];
    let (x0, y0) = (x.floor(), y.floor());
    let (tx, ty) = (x - x0, y - y0);
    let (i, j) = (x0 as i64, y0 as i64);
    if p.interpolation == INTERP_BILINEAR {
        let top = at(i, j) * (1.0 - tx) + at(i + 1, j) * tx;
        let bottom = at(i, j + 1) * (1.0 - tx) + at(i + 1, j + 1) * tx;
        return top * (1.0 - ty) + bottom * ty;
    }
    let (wx, wy) = if p.interpolation == INTERP_BICUBIC {
        (keys_weights(tx), keys_weights(ty))
    } else {
        (bspline_weights(tx), bspline_weights(ty))
    };
    let mut sum = 0.0;
    for (b, &wyb) in wy.iter().enumerate() {
        let mut row = 0.0;
        for (a, &wxa) in wx.iter().enumerate() {
            row += wxa * at(i + a as i64 - 1, j + b as i64 - 1);
        }
        sum += wyb * row;
    }
    sum
}

/// One invocation's work: output pixel (x, y).
#[inline]
pub fn deform_pixel(
    p: &DeformParams,
    image: &[f32],
    grid_u: &[f32],
    grid_v: &[f32],
    x: usize,
    y: usize,
) -> f32 {
    let (fx, fy) = (x as f32, y as f32);
    let (u, v) = predictor_at(p, grid_u, grid_v, fx, fy);
    sample(p, image, fx + p.factor * u, fy + p.factor * v)
}

/// The whole dispatch, rows in parallel: [`deform_pixel`] for every pixel, with the work that
/// is the same along a row done once per row (the predictor's interpolation between grid
/// rows) and no edge clamping for samples whose taps are all inside the frame. Equal to
/// [`deform_pixel`] up to f32 rounding.
pub fn run(p: &DeformParams, image: &[f32], grid_u: &[f32], grid_v: &[f32], out: &mut [f32]) {
    let w = p.width as usize;
    let (nx, ny) = (p.grid_nx as usize, p.grid_ny as usize);
    out.par_chunks_mut(w).enumerate().for_each_init(
        || (vec![0.0f32; nx], vec![0.0f32; nx]),
        |(ru, rv), (y, row)| {
            // The predictor along grid row position gy, for every grid column.
            let gy = ((y as f32 - p.grid_y0) / p.grid_dy).clamp(0.0, (ny - 1) as f32);
            let j0 = (gy as usize).min(ny.saturating_sub(2));
            let j1 = (j0 + 1).min(ny - 1);
            let fy = gy - j0 as f32;
            for i in 0..nx {
                ru[i] = grid_u[j0 * nx + i] * (1.0 - fy) + grid_u[j1 * nx + i] * fy;
                rv[i] = grid_v[j0 * nx + i] * (1.0 - fy) + grid_v[j1 * nx + i] * fy;
            }
            let fyp = y as f32;
            for (x, o) in row.iter_mut().enumerate() {
                let fxp = x as f32;
                let gx = ((fxp - p.grid_x0) / p.grid_dx).clamp(0.0, (nx - 1) as f32);
                let i0 = (gx as usize).min(nx.saturating_sub(2));
                let i1 = (i0 + 1).min(nx - 1);
                let fx = gx - i0 as f32;
                let u = ru[i0] * (1.0 - fx) + ru[i1] * fx;
                let v = rv[i0] * (1.0 - fx) + rv[i1] * fx;
                *o = sample_fast(p, image, fxp + p.factor * u, fyp + p.factor * v);
            }
        },
    );
}

/// [`sample`] without edge clamping where every tap lies inside the frame.
#[inline]
fn sample_fast(p: &DeformParams, image: &[f32], x: f32, y: f32) -> f32 {
    let (w, h) = (p.width as usize, p.height as usize);
    let (x0, y0) = (x.floor(), y.floor());
    let inside = x0 >= 1.0 && y0 >= 1.0 && (x0 as usize) + 2 < w && (y0 as usize) + 2 < h;
    if !inside || p.interpolation == INTERP_BILINEAR {
        return sample(p, image, x, y);
    }
    let (tx, ty) = (x - x0, y - y0);
    let (wx, wy) = if p.interpolation == INTERP_BICUBIC {
        (keys_weights(tx), keys_weights(ty))
    } else {
        (bspline_weights(tx), bspline_weights(ty))
    };
    let (i, j) = (x0 as usize - 1, y0 as usize - 1);
    let mut sum = 0.0;
    for (b, &wyb) in wy.iter().enumerate() {
        let r = &image[(j + b) * w + i..(j + b) * w + i + 4];
        sum += wyb * (wx[0] * r[0] + wx[1] * r[1] + wx[2] * r[2] + wx[3] * r[3]);
    }
    sum
}

/// The buffers must match the frame and grid sizes of `p` (the kernel has no bounds logic).
pub fn check_sizes(
    p: &DeformParams,
    image: &[f32],
    grid_u: &[f32],
    grid_v: &[f32],
) -> crate::error::Result<()> {
    let n = p.width as usize * p.height as usize;
    let cells = p.grid_nx as usize * p.grid_ny as usize;
    if image.len() != n || grid_u.len() != cells || grid_v.len() != cells || cells == 0 {
        return Err(crate::error::Error::Mismatch(format!(
            "deformation of a {}×{} frame on a {}×{} grid got {} pixels and {}/{} vectors",
            p.width,
            p.height,
            p.grid_nx,
            p.grid_ny,
            image.len(),
            grid_u.len(),
            grid_v.len()
        )));
    }
    Ok(())
}

/// [`run`] into a new frame, after [`check_sizes`].
pub fn run_checked(
    p: &DeformParams,
    image: &[f32],
    grid_u: &[f32],
    grid_v: &[f32],
) -> crate::error::Result<Vec<f32>> {
    check_sizes(p, image, grid_u, grid_v)?;
    let mut out = vec![0.0; image.len()];
    run(p, image, grid_u, grid_v, &mut out);
    Ok(out)
}

/// Cubic B-spline coefficients of an image (Unser's recursive prefilter, pole √3 − 2, mirror
/// boundaries), so that B-spline sampling interpolates the pixels exactly.
pub fn bspline_coefficients(image: &[f32], width: usize, height: usize) -> Vec<f32> {
    let mut c = image.to_vec();
    c.par_chunks_mut(width).for_each(prefilter_line);
    // Columns: transpose, filter rows, transpose back (keeps memory access contiguous).
    let mut t = vec![0.0; c.len()];
    for y in 0..height {
        for x in 0..width {
            t[x * height + y] = c[y * width + x];
        }
    }
    t.par_chunks_mut(height).for_each(prefilter_line);
    for x in 0..width {
        for y in 0..height {
            c[y * width + x] = t[x * height + y];
        }
    }
    c
}

fn prefilter_line(line: &mut [f32]) {
    let n = line.len();
    if n < 2 {
        return;
    }
    let z = 3.0f64.sqrt() - 2.0;
    let gain = (1.0 - z) * (1.0 - 1.0 / z);
    let mut d: Vec<f64> = line.iter().map(|&v| v as f64 * gain).collect();
    // Causal initialisation with a truncated mirror sum.
    let horizon = n.min(((1e-7f64).ln() / z.abs().ln()).ceil() as usize);
    let mut zn = z;
    let mut sum = d[0];
    for &v in d.iter().take(horizon).skip(1) {
        sum += zn * v;
        zn *= z;
    }
    d[0] = sum;
    for k in 1..n {
        d[k] += z * d[k - 1];
    }
    d[n - 1] = (z / (z * z - 1.0)) * (z * d[n - 2] + d[n - 1]);
    for k in (0..n - 1).rev() {
        d[k] = z * (d[k + 1] - d[k]);
    }
    for (o, v) in line.iter_mut().zip(d) {
        *o = v as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(w: usize, h: usize, interpolation: u32) -> DeformParams {
        DeformParams {
            width: w as u32,
            height: h as u32,
            grid_nx: 2,
            grid_ny: 2,
            grid_x0: 0.0,
            grid_y0: 0.0,
            grid_dx: (w - 1) as f32,
            grid_dy: (h - 1) as f32,
            factor: 1.0,
            interpolation,
            _pad: [0; 2],
        }
    }

    #[test]
    fn every_interpolation_reproduces_pixels_and_linear_ramps() {
        let (w, h) = (20, 16);
        let img: Vec<f32> = (0..w * h)
            .map(|i| 3.0 * (i % w) as f32 + 2.0 * (i / w) as f32)
            .collect();
        for interp in [INTERP_BILINEAR, INTERP_BICUBIC, INTERP_BSPLINE] {
            let p = params(w, h, interp);
            let data = if interp == INTERP_BSPLINE {
                bspline_coefficients(&img, w, h)
            } else {
                img.clone()
            };
            // Interior sample points away from the clamped border.
            for &(x, y) in &[(8.0f32, 7.0f32), (7.3, 8.6), (10.5, 7.25)] {
                let expect = 3.0 * x + 2.0 * y;
                let got = sample(&p, &data, x, y);
                assert!(
                    (got - expect).abs() < 1e-3,
                    "interp {interp} at ({x},{y}): {got} vs {expect}"
                );
            }
        }
    }

    #[test]
    fn cubic_methods_are_exact_on_quadratics_where_bilinear_is_not() {
        let (w, h) = (32, 32);
        let f = |x: f32, y: f32| 0.05 * x * x - 0.03 * x * y + 0.02 * y * y;
        let img: Vec<f32> = (0..w * h)
            .map(|i| f((i % w) as f32, (i / w) as f32))
            .collect();
        let (x, y) = (15.4f32, 13.7f32);
        let bilinear = sample(&params(w, h, INTERP_BILINEAR), &img, x, y);
        let bicubic = sample(&params(w, h, INTERP_BICUBIC), &img, x, y);
        let coeffs = bspline_coefficients(&img, w, h);
        let bspline = sample(&params(w, h, INTERP_BSPLINE), &coeffs, x, y);
        assert!((bilinear - f(x, y)).abs() > 5e-3);
        assert!((bicubic - f(x, y)).abs() < 2e-3, "{bicubic} vs {}", f(x, y));
        assert!((bspline - f(x, y)).abs() < 2e-3, "{bspline} vs {}", f(x, y));
    }

    #[test]
    fn the_row_wise_dispatch_equals_the_per_pixel_kernel() {
        let (w, h) = (40, 30);
        let img: Vec<f32> = (0..w * h)
            .map(|i| ((i * 7919) % 255) as f32 + 0.25 * (i % 13) as f32)
            .collect();
        let u: Vec<f32> = (0..12).map(|k| 0.7 * (k as f32 - 5.0)).collect();
        let v: Vec<f32> = (0..12).map(|k| 0.3 * (k as f32 % 4.0) - 0.9).collect();
        for interp in [INTERP_BILINEAR, INTERP_BICUBIC, INTERP_BSPLINE] {
            let p = DeformParams {
                grid_nx: 4,
                grid_ny: 3,
                grid_x0: 5.0,
                grid_y0: 4.0,
                grid_dx: 10.0,
                grid_dy: 11.0,
                factor: -0.5,
                ..params(w, h, interp)
            };
            let mut out = vec![0.0; w * h];
            run(&p, &img, &u, &v, &mut out);
            for y in 0..h {
                for x in 0..w {
                    let d = deform_pixel(&p, &img, &u, &v, x, y);
                    let o = out[y * w + x];
                    assert!(
                        (o - d).abs() <= 1e-4 * d.abs().max(1.0),
                        "{interp} ({x},{y}): {o} vs {d}"
                    );
                }
            }
        }
    }

    #[test]
    fn predictor_is_bilinear_between_vectors_and_constant_beyond() {
        let p = DeformParams {
            grid_nx: 3,
            grid_ny: 2,
            grid_x0: 10.0,
            grid_y0: 20.0,
            grid_dx: 8.0,
            grid_dy: 4.0,
            ..params(64, 64, INTERP_BILINEAR)
        };
        let u = [0.0, 8.0, 16.0, 1.0, 9.0, 17.0];
        let v = [0.0; 6];
        assert!((predictor_at(&p, &u, &v, 14.0, 22.0).0 - 4.5).abs() < 1e-6);
        assert_eq!(predictor_at(&p, &u, &v, 0.0, 0.0).0, 0.0);
        assert_eq!(predictor_at(&p, &u, &v, 100.0, 100.0).0, 17.0);
    }
}
