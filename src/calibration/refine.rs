//! Sub-pixel corner refinement by gradient orthogonality (Förstner; the idea behind OpenCV's
//! cornerSubPix): at the true corner c, the image gradient at every nearby pixel q is
//! perpendicular to q − c, so c solves Σ w g gᵀ c = Σ w g gᵀ q. Iterated with a Gaussian window
//! re-centred on the estimate. On a synthetic board with noise it brings the detector's
//! corners (ChESS centre of mass) from about 0.2 px to a few hundredths of a pixel.

use crate::image::Image;

/// The refined position of a corner seen near `p`, using pixels within `radius` px; `None`
/// when the neighbourhood has no corner structure or the estimate leaves the window.
pub fn refine_corner(img: &Image, p: [f64; 2], radius: f64) -> Option<[f64; 2]> {
    let (w, h) = (img.width as i64, img.height as i64);
    let reach = radius.ceil() as i64;
    let sigma2 = (0.5 * radius).powi(2);
    let mut c = p;
    for _ in 0..40 {
        let (cx, cy) = (c[0].round() as i64, c[1].round() as i64);
        let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for y in (cy - reach).max(1)..=(cy + reach).min(h - 2) {
            for x in (cx - reach).max(1)..=(cx + reach).min(w - 2) {
                let (dx, dy) = (x as f64 - c[0], y as f64 - c[1]);
                let d2 = dx * dx + dy * dy;
                if d2 > radius * radius {
                    continue;
                }
                let at = |xx: i64, yy: i64| f64::from(img.data[(yy * w + xx) as usize]);
                let gx = 0.5 * (at(x + 1, y) - at(x - 1, y));
                let gy = 0.5 * (at(x, y + 1) - at(x, y - 1));
                let wt = (-d2 / (2.0 * sigma2)).exp();
                let (gxx, gxy, gyy) = (wt * gx * gx, wt * gx * gy, wt * gy * gy);
                a11 += gxx;
                a12 += gxy;
                a22 += gyy;
                b1 += gxx * x as f64 + gxy * y as f64;
                b2 += gxy * x as f64 + gyy * y as f64;
            }
        }
        let det = a11 * a22 - a12 * a12;
        // Both gradient directions must be present (a corner, not an edge).
        let enough = det > 1e-6 * (a11 + a22).powi(2) && det > 0.0;
        if !enough {
            return None;
        }
        let next = [(a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det];
        if (next[0] - p[0]).hypot(next[1] - p[1]) > radius {
            return None;
        }
        let moved = (next[0] - c[0]).hypot(next[1] - c[1]);
        c = next;
        if moved < 1e-4 {
            break;
        }
    }
    Some(c)
}

/// Distance from each point to its nearest other point (the local grid spacing), px.
pub fn nearest_spacing(points: &[[f64; 2]]) -> Vec<f64> {
    points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            points
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
                .fold(f64::INFINITY, f64::min)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A blurred checker corner at (cx, cy), rotated by `angle`, supersampled.
    fn corner_image(cx: f64, cy: f64, angle: f64) -> Image {
        let (w, h) = (41, 41);
        let (s, c) = angle.sin_cos();
        let mut data = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let mut acc = 0.0;
                for sy in 0..8 {
                    for sx in 0..8 {
                        let px = x as f64 + (sx as f64 + 0.5) / 8.0 - 0.5 - cx;
                        let py = y as f64 + (sy as f64 + 0.5) / 8.0 - 0.5 - cy;
                        let (u, v) = (c * px + s * py, -s * px + c * py);
                        acc += if (u > 0.0) == (v > 0.0) { 200.0 } else { 40.0 };
                    }
                }
                data.push((acc / 64.0) as f32);
            }
        }
        Image::from_vec(w, h, data).unwrap()
    }

    #[test]
    fn finds_a_corner_to_a_twentieth_of_a_pixel() {
        for (cx, cy, a) in [(20.3, 19.8, 0.3), (19.62, 20.41, -0.5), (20.0, 20.0, 0.0)] {
            let img = corner_image(cx, cy, a);
            let r = refine_corner(&img, [cx + 0.8, cy - 0.6], 8.0).unwrap();
            assert!(
                // 8×8 supersampling of a hard edge quantises the corner at about 1/16 px.
                (r[0] - cx).abs() < 0.05 && (r[1] - cy).abs() < 0.05,
                "{r:?} vs {cx},{cy}"
            );
        }
        let flat = Image::from_vec(41, 41, vec![7.0; 41 * 41]).unwrap();
        assert!(refine_corner(&flat, [20.0, 20.0], 8.0).is_none());
    }
}
