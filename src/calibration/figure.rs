//! The residual-vector figure: the board photograph, dimmed, with an arrow from each detected
//! corner along the fitted map's residual (model − detected), magnified, and a labelled scale
//! arrow in the bottom-left corner. PNG, written atomically.

use super::detection::Detection;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::image_io::atomic::write_atomically;
use image::{ImageEncoder, Rgb, RgbImage};
use std::path::Path;

/// Draws the figure and writes it to `path`; returns the magnification used (arrow length per
/// px of residual). `magnification` `None` picks one so the longest arrow is about 5 % of the
/// image diagonal.
pub fn write_residual_figure(
    path: &Path,
    img: &Image,
    det: &Detection,
    residuals: &[[f64; 2]],
    magnification: Option<f64>,
) -> Result<f64> {
    let (w, h) = (img.width as u32, img.height as u32);
    let (lo, hi) = img.min_max();
    let k = if hi > lo { 160.0 / (hi - lo) } else { 0.0 };
    let mut rgb = RgbImage::from_fn(w, h, |x, y| {
        let v = ((img.data[(y * w + x) as usize] - lo) * k).clamp(0.0, 255.0) as u8;
        Rgb([v, v, v])
    });
    let longest = residuals
        .iter()
        .map(|r| r[0].hypot(r[1]))
        .fold(0.0, f64::max);
    let diag = f64::from(w).hypot(f64::from(h));
    let mag = magnification.unwrap_or_else(|| nice_below(0.05 * diag / longest.max(1e-6)));
    let thick = (w.max(h) / 1000).max(1) as i32;
    let red = Rgb([255, 60, 40]);
    let green = Rgb([60, 230, 60]);
    for (c, r) in det.corners.iter().zip(residuals) {
        let (x, y) = (c.pixel[0], c.pixel[1]);
        arrow(&mut rgb, x, y, x + r[0] * mag, y + r[1] * mag, thick, red);
        dot(&mut rgb, x, y, thick + 1, green);
    }
    // Scale arrow: a round residual length, with its value in px.
    let len = nice_below(0.15 * f64::from(w) / mag);
    let unit = (w.max(h) / 300).max(2) as i32;
    let (x0, y0) = (
        10.0 * f64::from(unit),
        f64::from(h) - 12.0 * f64::from(unit),
    );
    let yellow = Rgb([255, 230, 0]);
    arrow(&mut rgb, x0, y0, x0 + len * mag, y0, thick, yellow);
    text(
        &mut rgb,
        (x0 + len * mag + 4.0 * f64::from(unit)) as i32,
        (y0 - 2.5 * f64::from(unit)) as i32,
        &format!("{} px", trim(len)),
        unit,
        yellow,
    );
    let (rw, rh) = (rgb.width(), rgb.height());
    write_atomically(path, |out| {
        image::codecs::png::PngEncoder::new(out)
            .write_image(rgb.as_raw(), rw, rh, image::ExtendedColorType::Rgb8)
            .map_err(|e| Error::Output {
                path: path.into(),
                reason: e.to_string(),
            })
    })?;
    Ok(mag)
}

/// The largest 1, 2 or 5 × 10ᵏ not above `x`.
fn nice_below(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    let m = x / p;
    let base = if m >= 5.0 {
        5.0
    } else if m >= 2.0 {
        2.0
    } else {
        1.0
    };
    base * p
}

fn trim(x: f64) -> String {
    let s = format!("{x:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

fn put(img: &mut RgbImage, x: i32, y: i32, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

fn dot(img: &mut RgbImage, x: f64, y: f64, r: i32, c: Rgb<u8>) {
    let (cx, cy) = (x.round() as i32, y.round() as i32);
    for dy in -r..=r {
        for dx in -r..=r {
            if dx * dx + dy * dy <= r * r {
                put(img, cx + dx, cy + dy, c);
            }
        }
    }
}

fn line(img: &mut RgbImage, x0: f64, y0: f64, x1: f64, y1: f64, thick: i32, c: Rgb<u8>) {
    let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).clamp(1, 100_000);
    let half = thick / 2;
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let (x, y) = (x0 + (x1 - x0) * t, y0 + (y1 - y0) * t);
        for dy in -half..=half {
            for dx in -half..=half {
                put(img, x.round() as i32 + dx, y.round() as i32 + dy, c);
            }
        }
    }
}

fn arrow(img: &mut RgbImage, x0: f64, y0: f64, x1: f64, y1: f64, thick: i32, c: Rgb<u8>) {
    line(img, x0, y0, x1, y1, thick, c);
    let (dx, dy) = (x1 - x0, y1 - y0);
    let len = dx.hypot(dy);
    if len < 2.0 {
        return;
    }
    let head = (0.3 * len).min(6.0 + 2.0 * f64::from(thick));
    let (ux, uy) = (dx / len, dy / len);
    for s in [-1.0, 1.0] {
        let (a, b) = (0.42f64.cos(), s * 0.42f64.sin());
        let (hx, hy) = (ux * a - uy * b, ux * b + uy * a);
        line(img, x1, y1, x1 - hx * head, y1 - hy * head, thick, c);
    }
}

/// 3×5 bitmap glyphs for the scale label.
fn glyph(ch: char) -> [u8; 5] {
    match ch {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        'p' => [0, 7, 5, 7, 4],
        'x' => [0, 5, 2, 5, 0],
        _ => [0; 5],
    }
}

fn text(img: &mut RgbImage, x: i32, y: i32, s: &str, unit: i32, c: Rgb<u8>) {
    for (i, ch) in s.chars().enumerate() {
        let g = glyph(ch);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits & (4 >> col) != 0 {
                    for dy in 0..unit {
                        for dx in 0..unit {
                            put(
                                img,
                                x + (i as i32 * 4 + col) * unit + dx,
                                y + row as i32 * unit + dy,
                                c,
                            );
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_numbers() {
        assert_eq!(nice_below(7.3), 5.0);
        assert_eq!(nice_below(0.031), 0.02);
        assert_eq!(nice_below(1.0), 1.0);
        assert_eq!(trim(0.5), "0.5");
        assert_eq!(trim(20.0), "20");
    }
}
