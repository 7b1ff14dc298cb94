//! Resampling images onto a regular grid of the board plane.
//!
//! The exact board → image map is evaluated on a coarse lattice of output pixels and
//! interpolated bilinearly in between; the lattice is refined until that interpolation is
//! within [`LATTICE_TOLERANCE_PX`] of the exact map at every cell centre, so a 36-Mpixel image
//! costs a few thousand map evaluations instead of 36 million. Rows are resampled in parallel.

use crate::error::{Error, Result};
use crate::image::Image;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Largest allowed error of the interpolated source position, px.
pub const LATTICE_TOLERANCE_PX: f64 = 0.01;

/// Output pixel (col, row) shows board point (x0 + col·mm_per_px, y0 − row·mm_per_px): x right,
/// y up, square pixels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutputGrid {
    pub width: usize,
    pub height: usize,
    /// Board x of column 0, mm.
    pub x0_mm: f64,
    /// Board y of row 0 (the top row), mm.
    pub y0_mm: f64,
    pub mm_per_px: f64,
}

impl OutputGrid {
    /// The smallest grid at `mm_per_px` whose pixel centres cover the box `lo`–`hi` (mm).
    pub fn covering(lo: [f64; 2], hi: [f64; 2], mm_per_px: f64) -> Result<Self> {
        if !(mm_per_px.is_finite() && mm_per_px > 0.0) {
            return Err(Error::Settings(format!(
                "output resolution {mm_per_px} mm/px must be positive"
            )));
        }
        let width = ((hi[0] - lo[0]) / mm_per_px).ceil() as usize + 1;
        let height = ((hi[1] - lo[1]) / mm_per_px).ceil() as usize + 1;
        if !(lo[0].is_finite() && hi[0].is_finite() && lo[1].is_finite() && hi[1].is_finite())
            || width == 0
            || height == 0
        {
            return Err(Error::Settings("output area is empty or not finite".into()));
        }
        Ok(OutputGrid {
            width,
            height,
            x0_mm: lo[0],
            y0_mm: hi[1],
            mm_per_px,
        })
    }

    /// Board point of an output position (pixel centres at integers).
    #[inline]
    pub fn world(&self, col: f64, row: f64) -> [f64; 2] {
        [
            self.x0_mm + col * self.mm_per_px,
            self.y0_mm - row * self.mm_per_px,
        ]
    }

    /// Output position (col, row) of a board point.
    #[inline]
    pub fn pixel(&self, w: [f64; 2]) -> [f64; 2] {
        [
            (w[0] - self.x0_mm) / self.mm_per_px,
            (self.y0_mm - w[1]) / self.mm_per_px,
        ]
    }

    pub fn validate(&self) -> std::result::Result<(), String> {
        let ok = self.width > 0
            && self.height > 0
            && self.width.saturating_mul(self.height) <= 1 << 31
            && self.x0_mm.is_finite()
            && self.y0_mm.is_finite()
            && self.mm_per_px.is_finite()
            && self.mm_per_px > 0.0;
        ok.then_some(())
            .ok_or_else(|| "output grid must have a positive size and finite placement".into())
    }
}

/// How a value between pixel centres is computed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    /// Four neighbours: smooth, never overshoots.
    #[default]
    Bilinear,
    /// Sixteen neighbours, Keys' cubic convolution (a = −½): sharper, may overshoot slightly.
    Bicubic,
}

/// A board → image map sampled for one output grid and source size, ready to resample any
/// number of images of that size.
#[derive(Clone, Debug)]
pub struct Rectifier {
    grid: OutputGrid,
    src_width: usize,
    src_height: usize,
    step: usize,
    nodes_x: usize,
    /// Source positions (x, y) at output pixels (k·step, l·step), row-major.
    lattice: Vec<[f64; 2]>,
    /// Largest deviation of the interpolated from the exact map at the cell centres, px.
    lattice_error: f64,
}

impl Rectifier {
    /// Samples `to_image` (board mm → source pixel) for `grid`.
    pub fn new<F>(to_image: F, grid: OutputGrid, src_width: usize, src_height: usize) -> Self
    where
        F: Fn([f64; 2]) -> [f64; 2] + Sync,
    {
        let mut step = 32usize;
        loop {
            let r = Self::sample(&to_image, grid, src_width, src_height, step);
            if r.lattice_error <= LATTICE_TOLERANCE_PX || step == 1 {
                return r;
            }
            step /= 2;
        }
    }

    fn sample<F>(to_image: &F, grid: OutputGrid, sw: usize, sh: usize, step: usize) -> Self
    where
        F: Fn([f64; 2]) -> [f64; 2] + Sync,
    {
        let nodes_x = (grid.width - 1) / step + 2;
        let nodes_y = (grid.height - 1) / step + 2;
        let lattice: Vec<[f64; 2]> = (0..nodes_x * nodes_y)
            .into_par_iter()
            .map(|k| {
                let (i, j) = (k % nodes_x, k / nodes_x);
                to_image(grid.world((i * step) as f64, (j * step) as f64))
            })
            .collect();
        let mut r = Rectifier {
            grid,
            src_width: sw,
            src_height: sh,
            step,
            nodes_x,
            lattice,
            lattice_error: 0.0,
        };
        if step > 1 {
            // Check cell centres (a thinned subset on huge grids).
            let cells_x = nodes_x - 1;
            let cells_y = nodes_y - 1;
            let stride = ((cells_x * cells_y) / 20_000).max(1);
            let half = step as f64 / 2.0;
            r.lattice_error = (0..cells_x * cells_y)
                .into_par_iter()
                .step_by(stride)
                .map(|k| {
                    let (i, j) = (k % cells_x, k / cells_x);
                    let (c, w) = ((i * step) as f64 + half, (j * step) as f64 + half);
                    let exact = to_image(grid.world(c, w));
                    let approx = r.source_of(c, w);
                    let e = (exact[0] - approx[0]).hypot(exact[1] - approx[1]);
                    if e.is_finite() {
                        e
                    } else if exact[0].is_finite() == approx[0].is_finite() {
                        0.0
                    } else {
                        f64::INFINITY
                    }
                })
                .reduce(|| 0.0, f64::max);
        }
        r
    }

    pub fn grid(&self) -> &OutputGrid {
        &self.grid
    }

    /// Largest error of the interpolated source positions found at the cell centres, px.
    pub fn lattice_error(&self) -> f64 {
        self.lattice_error
    }

    /// Spacing of the exactly mapped lattice, output px.
    pub fn lattice_step(&self) -> usize {
        self.step
    }

    /// The source pixel position read for output position (col, row), as resampling uses it.
    pub fn source_of(&self, col: f64, row: f64) -> [f64; 2] {
        let s = self.step as f64;
        let (fx, fy) = (col / s, row / s);
        let i = (fx.floor().max(0.0) as usize).min(self.nodes_x - 2);
        let rows = self.lattice.len() / self.nodes_x;
        let j = (fy.floor().max(0.0) as usize).min(rows - 2);
        let (tx, ty) = (fx - i as f64, fy - j as f64);
        let at = |a: usize, b: usize| self.lattice[b * self.nodes_x + a];
        let (p00, p10, p01, p11) = (at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1));
        let mut out = [0.0; 2];
        for k in 0..2 {
            let top = p00[k] + (p10[k] - p00[k]) * tx;
            let bottom = p01[k] + (p11[k] - p01[k]) * tx;
            out[k] = top + (bottom - top) * ty;
        }
        out
    }

    /// Resamples `img` onto the output grid; board points that the source does not see get
    /// `fill`.
    pub fn apply(&self, img: &Image, interp: Interpolation, fill: f32) -> Result<Image> {
        if (img.width, img.height) != (self.src_width, self.src_height) {
            return Err(Error::Mismatch(format!(
                "the calibration is for {}×{} px images, this one is {}×{} px",
                self.src_width, self.src_height, img.width, img.height
            )));
        }
        let (w, h) = (self.grid.width, self.grid.height);
        let mut out = Image::zeros(w, h);
        let step = self.step;
        let nodes_x = self.nodes_x;
        out.data.par_chunks_mut(w).enumerate().for_each_init(
            || vec![[0.0f64; 2]; nodes_x],
            |line, (row, dst)| {
                let j = row / step;
                let ty = (row % step) as f64 / step as f64;
                for (i, slot) in line.iter_mut().enumerate() {
                    let a = self.lattice[j * nodes_x + i];
                    let b = self.lattice[(j + 1) * nodes_x + i];
                    *slot = [a[0] + (b[0] - a[0]) * ty, a[1] + (b[1] - a[1]) * ty];
                }
                let inv = 1.0 / step as f64;
                for (cell, chunk) in dst.chunks_mut(step).enumerate() {
                    let a = line[cell];
                    let b = line[cell + 1];
                    let (dx, dy) = ((b[0] - a[0]) * inv, (b[1] - a[1]) * inv);
                    for (k, px) in chunk.iter_mut().enumerate() {
                        let sx = a[0] + dx * k as f64;
                        let sy = a[1] + dy * k as f64;
                        *px = match interp {
                            Interpolation::Bilinear => bilinear(img, sx, sy, fill),
                            Interpolation::Bicubic => bicubic(img, sx, sy, fill),
                        };
                    }
                }
            },
        );
        Ok(out)
    }
}

/// Whether (x, y) lies on the image (within half a pixel of a pixel centre).
#[inline]
fn inside(img: &Image, x: f64, y: f64) -> bool {
    x >= -0.5 && y >= -0.5 && x <= img.width as f64 - 0.5 && y <= img.height as f64 - 0.5
}

#[inline]
fn bilinear(img: &Image, x: f64, y: f64, fill: f32) -> f32 {
    if !inside(img, x, y) {
        return fill;
    }
    let xm = (img.width - 1) as f64;
    let ym = (img.height - 1) as f64;
    let (x, y) = (x.clamp(0.0, xm), y.clamp(0.0, ym));
    let (x0, y0) = (x as usize, y as usize);
    let (x1, y1) = ((x0 + 1).min(img.width - 1), (y0 + 1).min(img.height - 1));
    let (tx, ty) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
    let r0 = &img.data[y0 * img.width..];
    let r1 = &img.data[y1 * img.width..];
    let top = r0[x0] + (r0[x1] - r0[x0]) * tx;
    let bottom = r1[x0] + (r1[x1] - r1[x0]) * tx;
    top + (bottom - top) * ty
}

/// Keys' cubic convolution weights (a = −½) for offsets −1, 0, 1, 2.
#[inline]
fn keys(t: f32) -> [f32; 4] {
    [
        ((-0.5 * t + 1.0) * t - 0.5) * t,
        (1.5 * t - 2.5) * t * t + 1.0,
        ((-1.5 * t + 2.0) * t + 0.5) * t,
        (0.5 * t - 0.5) * t * t,
    ]
}

#[inline]
fn bicubic(img: &Image, x: f64, y: f64, fill: f32) -> f32 {
    if !inside(img, x, y) {
        return fill;
    }
    let (w, h) = (img.width as isize, img.height as isize);
    let (fx, fy) = (x.floor(), y.floor());
    let (x0, y0) = (fx as isize, fy as isize);
    let wx = keys((x - fx) as f32);
    let wy = keys((y - fy) as f32);
    let cols: [usize; 4] = std::array::from_fn(|k| (x0 - 1 + k as isize).clamp(0, w - 1) as usize);
    let mut acc = 0.0f32;
    for (k, wyk) in wy.iter().enumerate() {
        let r = (y0 - 1 + k as isize).clamp(0, h - 1) as usize;
        let row = &img.data[r * img.width..(r + 1) * img.width];
        let v = row[cols[0]] * wx[0]
            + row[cols[1]] * wx[1]
            + row[cols[2]] * wx[2]
            + row[cols[3]] * wx[3];
        acc += v * wyk;
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(w: usize, h: usize) -> Image {
        let data = (0..w * h)
            .map(|k| (3 * (k % w) + 5 * (k / w)) as f32)
            .collect();
        Image::from_vec(w, h, data).unwrap()
    }

    #[test]
    fn both_interpolations_reproduce_a_linear_ramp() {
        let img = ramp(40, 30);
        for (x, y) in [(3.25, 4.5), (10.9, 20.1), (0.0, 0.0)] {
            let truth = (3.0 * x + 5.0 * y) as f32;
            assert!((bilinear(&img, x, y, -1.0) - truth).abs() < 1e-4);
            assert!((bicubic(&img, x, y, -1.0) - truth).abs() < 1e-3);
        }
        assert_eq!(bilinear(&img, -0.6, 3.0, -1.0), -1.0);
        assert_eq!(bicubic(&img, 3.0, 29.6, -1.0), -1.0);
    }

    #[test]
    fn lattice_meets_its_tolerance_on_a_curved_map() {
        let grid = OutputGrid {
            width: 300,
            height: 200,
            x0_mm: 0.0,
            y0_mm: 100.0,
            mm_per_px: 0.5,
        };
        let map = |w: [f64; 2]| {
            let (x, y) = (w[0] * 2.0, (100.0 - w[1]) * 2.0);
            let r2 = ((x - 150.0).powi(2) + (y - 100.0).powi(2)) / 1e4;
            [x * (1.0 + 0.01 * r2), y * (1.0 + 0.01 * r2)]
        };
        let r = Rectifier::new(map, grid, 400, 300);
        assert!(r.lattice_error() <= LATTICE_TOLERANCE_PX);
        for (c, w) in [(17.0, 33.0), (255.5, 190.25)] {
            let (a, b) = (r.source_of(c, w), map(grid.world(c, w)));
            assert!((a[0] - b[0]).hypot(a[1] - b[1]) < 2.0 * LATTICE_TOLERANCE_PX);
        }
    }

    #[test]
    fn identity_map_copies_the_image() {
        let img = ramp(37, 23);
        let grid = OutputGrid {
            width: 37,
            height: 23,
            x0_mm: 0.0,
            y0_mm: 0.0,
            mm_per_px: 1.0,
        };
        let r = Rectifier::new(|w| [w[0], -w[1]], grid, 37, 23);
        for interp in [Interpolation::Bilinear, Interpolation::Bicubic] {
            let out = r.apply(&img, interp, 0.0).unwrap();
            for (a, b) in out.data.iter().zip(&img.data) {
                assert!((a - b).abs() < 1e-3, "{a} {b}");
            }
        }
        assert!(r
            .apply(&ramp(10, 10), Interpolation::Bilinear, 0.0)
            .is_err());
    }
}
