//! Linear grey from raw samples, without gamma or contrast stretch: 0 is the black level and
//! 65535 the white level.
//!
//! - **Super-pixel** (default for PIV): each 2×2 CFA cell (one R, two G, one B for a Bayer
//!   sensor) becomes one pixel, the plain mean of its four linear samples. Half resolution, no
//!   interpolation, and the mean of four photon counts keeps the best signal-to-noise ratio.
//!   Output pixel (i, j) covers raw rows 2i, 2i+1 and columns 2j, 2j+1 (of the active area);
//!   an odd last row or column is dropped.
//! - **Demosaic**: bilinear interpolation of each colour from the same-coloured samples of the
//!   3×3 neighbourhood (5×5 where the pattern leaves a colour out of the 3×3), then the Rec. 709
//!   luminance of camera RGB (no white balance, no colour matrix). Full resolution.
//! - Monochrome and LinearRaw files are already one value (or RGB) per pixel: both modes give
//!   full resolution, RGB through the same luminance.
//!
//! Averages are taken before clamping to [black, white], so noise around black stays unbiased.

use super::decode::{CfaPattern, Layout, RawData};
use crate::error::{Error, Result};
use crate::image::Image;
use crate::image_io::luma;
use rayon::prelude::*;
use std::path::Path;

/// How CFA data becomes grey.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GreyMode {
    /// 2×2 super-pixel, half resolution.
    #[default]
    Superpixel,
    /// Bilinear demosaic and luminance, full resolution.
    Demosaic,
}

/// Full scale of the output: the white level maps here.
pub const FULL_SCALE: f32 = 65535.0;

#[inline]
fn scale(v: f32) -> f32 {
    v.clamp(0.0, 1.0) * FULL_SCALE
}

/// Converts raw samples to a grey plane in 0–65535.
pub fn to_grey(path: &Path, d: &RawData, mode: GreyMode) -> Result<Image> {
    match (&d.layout, mode) {
        (Layout::Cfa(p), GreyMode::Superpixel) => superpixel(path, d, p),
        (Layout::Cfa(p), GreyMode::Demosaic) => demosaic(d, p),
        (Layout::Mono, _) => Ok(per_pixel(d, |r, c| d.linear(r, c, 0))),
        (Layout::LinearRgb, _) => Ok(per_pixel(d, |r, c| {
            luma::luminance(d.linear(r, c, 0), d.linear(r, c, 1), d.linear(r, c, 2))
        })),
    }
}

fn per_pixel(d: &RawData, f: impl Fn(usize, usize) -> f32 + Sync) -> Image {
    let mut out = Image::zeros(d.width, d.height);
    out.data
        .par_chunks_mut(d.width)
        .enumerate()
        .for_each(|(r, row)| {
            for (c, v) in row.iter_mut().enumerate() {
                *v = scale(f(r, c));
            }
        });
    out
}

fn superpixel(path: &Path, d: &RawData, p: &CfaPattern) -> Result<Image> {
    let has_rgb = (0..3).all(|k| p.colours.contains(&k));
    if (p.width, p.height) != (2, 2) || !has_rgb {
        return Err(Error::Unsupported {
            path: path.into(),
            reason: format!(
                "super-pixel grey needs a 2×2 RGB colour filter pattern, this file has {}×{} ({}); use demosaic mode",
                p.width,
                p.height,
                p.name()
            ),
        });
    }
    let (w, h) = (d.width / 2, d.height / 2);
    if w == 0 || h == 0 {
        return Err(Error::bad_image(
            path,
            format!("raw image of {}×{} px has no 2×2 cell", d.width, d.height),
        ));
    }
    let mut out = Image::zeros(w, h);
    out.data.par_chunks_mut(w).enumerate().for_each(|(i, row)| {
        let (r0, r1) = (2 * i, 2 * i + 1);
        for (j, v) in row.iter_mut().enumerate() {
            let (c0, c1) = (2 * j, 2 * j + 1);
            let sum = d.linear(r0, c0, 0)
                + d.linear(r0, c1, 0)
                + d.linear(r1, c0, 0)
                + d.linear(r1, c1, 0);
            *v = scale(0.25 * sum);
        }
    });
    Ok(out)
}

/// For each position in the pattern and each colour, the offsets of the neighbours that carry
/// that colour (the pixel itself when it does).
fn neighbour_table(p: &CfaPattern) -> Vec<[Vec<(isize, isize)>; 3]> {
    let mut table = Vec::with_capacity(p.width * p.height);
    for pr in 0..p.height {
        for pc in 0..p.width {
            let colour_at = |dr: isize, dc: isize| {
                let r = (pr as isize + dr).rem_euclid(p.height as isize) as usize;
                let c = (pc as isize + dc).rem_euclid(p.width as isize) as usize;
                p.colour_at(r, c)
            };
            let entry: [Vec<(isize, isize)>; 3] = std::array::from_fn(|k| {
                if colour_at(0, 0) == k as u8 {
                    return vec![(0, 0)];
                }
                for radius in 1..=2isize {
                    let found: Vec<_> = (-radius..=radius)
                        .flat_map(|dr| (-radius..=radius).map(move |dc| (dr, dc)))
                        .filter(|&(dr, dc)| colour_at(dr, dc) == k as u8)
                        .collect();
                    if !found.is_empty() {
                        return found;
                    }
                }
                Vec::new()
            });
            table.push(entry);
        }
    }
    table
}

fn demosaic(d: &RawData, p: &CfaPattern) -> Result<Image> {
    let table = neighbour_table(p);
    let (w, h) = (d.width as isize, d.height as isize);
    Ok(per_pixel(d, |r, c| {
        let offsets = &table[(r % p.height) * p.width + c % p.width];
        let mut rgb = [0.0f32; 3];
        for (k, list) in offsets.iter().enumerate() {
            let (mut sum, mut n) = (0.0f32, 0u32);
            for &(dr, dc) in list {
                let (rr, cc) = (r as isize + dr, c as isize + dc);
                if rr >= 0 && rr < h && cc >= 0 && cc < w {
                    sum += d.linear(rr as usize, cc as usize, 0);
                    n += 1;
                }
            }
            rgb[k] = if n > 0 { sum / n as f32 } else { 0.0 };
        }
        luma::luminance(rgb[0], rgb[1], rgb[2])
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image_io::raw::decode::Samples;

    fn bayer(w: usize, h: usize, f: impl Fn(usize, usize) -> u16) -> RawData {
        let samples = (0..h)
            .flat_map(|r| (0..w).map(move |c| (r, c)))
            .map(|(r, c)| f(r, c))
            .collect();
        RawData {
            width: w,
            height: h,
            cpp: 1,
            layout: Layout::Cfa(CfaPattern {
                width: 2,
                height: 2,
                colours: vec![0, 1, 1, 2],
            }),
            samples: Samples::U16(samples),
            black: vec![100.0, 104.0, 108.0, 112.0],
            black_width: 2,
            black_height: 2,
            white: vec![4100.0],
            bits_per_sample: 12,
            active_area: [0, 0, w, h],
            orientation: 1,
            make: String::new(),
            model: String::new(),
        }
    }

    /// A flat field at a quarter of the range (per-site black levels chosen so that a quarter
    /// is an integer) gives a flat grey of a quarter of full scale in both modes.
    #[test]
    fn flat_field_both_modes() {
        let black = [[100.0, 104.0], [108.0, 112.0]];
        let d = bayer(6, 4, |r, c| {
            let b: f32 = black[r % 2][c % 2];
            (b + 0.25 * (4100.0 - b)) as u16
        });
        let sp = to_grey(Path::new("x.dng"), &d, GreyMode::Superpixel).unwrap();
        assert_eq!((sp.width, sp.height), (3, 2));
        let dm = to_grey(Path::new("x.dng"), &d, GreyMode::Demosaic).unwrap();
        assert_eq!((dm.width, dm.height), (6, 4));
        for v in sp.data.iter().chain(&dm.data) {
            assert!((v - 0.25 * 65535.0).abs() < 0.01, "{v}");
        }
    }

    /// Bilinear demosaic of a pattern whose colours are constant planes reproduces them, so
    /// the luminance is the weighted sum of the three levels everywhere (borders included).
    #[test]
    fn demosaic_of_constant_colour_planes() {
        let level = [0.8f32, 0.5, 0.1];
        let d = bayer(8, 6, |r, c| {
            let k = [[0, 1], [1, 2]][r % 2][c % 2];
            let b = [[100.0, 104.0], [108.0, 112.0]][r % 2][c % 2];
            (b + level[k] * (4100.0 - b)).round() as u16
        });
        let dm = to_grey(Path::new("x.dng"), &d, GreyMode::Demosaic).unwrap();
        let want = (0.2126 * 0.8 + 0.7152 * 0.5 + 0.0722 * 0.1) * 65535.0;
        for v in &dm.data {
            assert!((v - want).abs() < 10.0, "{v} vs {want}");
        }
    }

    #[test]
    fn superpixel_refuses_other_patterns() {
        let mut d = bayer(6, 6, |_, _| 0);
        d.layout = Layout::Cfa(CfaPattern {
            width: 3,
            height: 1,
            colours: vec![0, 1, 2],
        });
        let e = to_grey(Path::new("odd.dng"), &d, GreyMode::Superpixel).unwrap_err();
        assert!(e.to_string().contains("odd.dng") && e.to_string().contains("demosaic"));
        assert!(to_grey(Path::new("odd.dng"), &d, GreyMode::Demosaic).is_ok());
    }
}
