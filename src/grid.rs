//! Interrogation-window layout: the single source of truth for where windows sit and how many
//! there are. Every engine, writer and filter asks the grid, never recomputes positions.
//!
//! Window (ix, iy) covers columns `[c0, c0 + wx)` and rows `[r0, r0 + wy)`; its vector sits at
//! its centre, x = c0 + (wx − 1)/2, y = r0 + (wy − 1)/2 (pixel centres at integer coordinates).
//! The grid is centred in the region of interest so that both margins are equal (±½ px).

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// A rectangle of pixels, half-open: columns `x0..x1`, rows `y0..y1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Roi {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl Roi {
    /// The whole image.
    pub fn full(width: usize, height: usize) -> Self {
        Roi {
            x0: 0,
            y0: 0,
            x1: width,
            y1: height,
        }
    }

    /// Parses `x0,y0,x1,y1` (pixels, half-open).
    pub fn parse(text: &str) -> Result<Self> {
        let parts: Vec<&str> = text.split(',').map(str::trim).collect();
        let nums: Vec<usize> = parts
            .iter()
            .map(|p| p.parse::<usize>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| {
                Error::Settings(format!("ROI '{text}': expected x0,y0,x1,y1 in pixels"))
            })?;
        if nums.len() != 4 {
            return Err(Error::Settings(format!(
                "ROI '{text}': expected four numbers x0,y0,x1,y1"
            )));
        }
        Ok(Roi {
            x0: nums[0],
            y0: nums[1],
            x1: nums[2],
            y1: nums[3],
        })
    }

    pub fn width(&self) -> usize {
        self.x1.saturating_sub(self.x0)
    }

    pub fn height(&self) -> usize {
        self.y1.saturating_sub(self.y0)
    }
}

/// What the user asks for: window size and step per axis, optional ROI.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridSpec {
    pub window_x: usize,
    pub window_y: usize,
    pub step_x: usize,
    pub step_y: usize,
    pub roi: Option<Roi>,
}

impl GridSpec {
    /// Windows of `window` (x, y) pixels, `step` (x, y) apart, over the whole frame.
    pub fn new(window: (usize, usize), step: (usize, usize)) -> Self {
        GridSpec {
            window_x: window.0,
            window_y: window.1,
            step_x: step.0,
            step_y: step.1,
            roi: None,
        }
    }

    /// Square windows with the same step in x and y.
    pub fn square(window: usize, step: usize) -> Self {
        GridSpec::new((window, window), (step, step))
    }

    /// Step from an overlap percentage (0 ≤ overlap < 100), rounded to whole pixels.
    pub fn step_from_overlap(window: usize, overlap_percent: f64) -> Result<usize> {
        if !(0.0..100.0).contains(&overlap_percent) {
            return Err(Error::Settings(format!(
                "overlap {overlap_percent} % must be at least 0 and below 100"
            )));
        }
        let step = (window as f64 * (1.0 - overlap_percent / 100.0)).round() as usize;
        Ok(step.max(1))
    }

    pub fn with_roi(mut self, roi: Roi) -> Self {
        self.roi = Some(roi);
        self
    }
}

/// The resolved layout for one image size.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Grid {
    /// Number of windows along x and y.
    pub nx: usize,
    pub ny: usize,
    /// Window size in pixels.
    pub window_x: usize,
    pub window_y: usize,
    /// Distance between neighbouring windows in pixels.
    pub step_x: usize,
    pub step_y: usize,
    /// Top-left pixel (column, row) of window (0, 0).
    pub origin_x: usize,
    pub origin_y: usize,
    /// Size of the image the grid was laid on.
    pub image_width: usize,
    pub image_height: usize,
}

impl Grid {
    /// Lays the windows of `spec` on an image of `width × height`, centred in the ROI.
    pub fn new(spec: &GridSpec, width: usize, height: usize) -> Result<Self> {
        let roi = spec.roi.unwrap_or(Roi::full(width, height));
        if spec.window_x == 0 || spec.window_y == 0 {
            return Err(Error::Settings("window size must be at least 1 px".into()));
        }
        if spec.step_x == 0 || spec.step_y == 0 {
            return Err(Error::Settings("step must be at least 1 px".into()));
        }
        if roi.x1 > width || roi.y1 > height || roi.x0 >= roi.x1 || roi.y0 >= roi.y1 {
            return Err(Error::Settings(format!(
                "ROI {},{},{},{} is empty or outside the {width}×{height} image",
                roi.x0, roi.y0, roi.x1, roi.y1
            )));
        }
        if spec.window_x > roi.width() || spec.window_y > roi.height() {
            let what = if roi == Roi::full(width, height) {
                format!("the {width}×{height} image")
            } else {
                format!("the {}×{} region of interest", roi.width(), roi.height())
            };
            return Err(Error::Settings(format!(
                "window {}×{} is larger than {what}",
                spec.window_x, spec.window_y
            )));
        }
        let nx = (roi.width() - spec.window_x) / spec.step_x + 1;
        let ny = (roi.height() - spec.window_y) / spec.step_y + 1;
        let used_x = (nx - 1) * spec.step_x + spec.window_x;
        let used_y = (ny - 1) * spec.step_y + spec.window_y;
        Ok(Grid {
            nx,
            ny,
            window_x: spec.window_x,
            window_y: spec.window_y,
            step_x: spec.step_x,
            step_y: spec.step_y,
            origin_x: roi.x0 + (roi.width() - used_x) / 2,
            origin_y: roi.y0 + (roi.height() - used_y) / 2,
            image_width: width,
            image_height: height,
        })
    }

    /// Number of windows (vectors).
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Top-left pixel (column, row) of window `k`, with x varying fastest.
    #[inline]
    pub fn window_origin(&self, k: usize) -> (usize, usize) {
        let ix = k % self.nx;
        let iy = k / self.nx;
        (
            self.origin_x + ix * self.step_x,
            self.origin_y + iy * self.step_y,
        )
    }

    /// Whether vector `k` lies at least `margin` vectors from every edge of the grid (away from
    /// the border, where stencils and windows reach past the data).
    pub fn inside(&self, k: usize, margin: usize) -> bool {
        let (ix, iy) = (k % self.nx, k / self.nx);
        ix >= margin && iy >= margin && ix + margin < self.nx && iy + margin < self.ny
    }

    /// x coordinate (pixels) of column `ix` of vectors.
    #[inline]
    pub fn x(&self, ix: usize) -> f64 {
        (self.origin_x + ix * self.step_x) as f64 + (self.window_x as f64 - 1.0) / 2.0
    }

    /// y coordinate (pixels) of row `iy` of vectors.
    #[inline]
    pub fn y(&self, iy: usize) -> f64 {
        (self.origin_y + iy * self.step_y) as f64 + (self.window_y as f64 - 1.0) / 2.0
    }

    /// All vector x coordinates.
    pub fn xs(&self) -> Vec<f64> {
        (0..self.nx).map(|i| self.x(i)).collect()
    }

    /// All vector y coordinates.
    pub fn ys(&self) -> Vec<f64> {
        (0..self.ny).map(|i| self.y(i)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_is_centred_and_counts_match() {
        let g = Grid::new(&GridSpec::square(32, 16), 100, 70).unwrap();
        assert_eq!((g.nx, g.ny), (5, 3));
        // used width 96 → margin 2 on each side; used height 64 → margin 3.
        assert_eq!((g.origin_x, g.origin_y), (2, 3));
        assert_eq!(g.x(0), 2.0 + 15.5);
        assert_eq!(g.window_origin(6), (2 + 16, 3 + 16));
        // 5 × 3 vectors: one from the edges leaves the middle row's columns 1 … 3.
        let inside: Vec<usize> = (0..g.len()).filter(|&k| g.inside(k, 1)).collect();
        assert_eq!(inside, [6, 7, 8]);
        assert!((0..g.len()).all(|k| g.inside(k, 0)) && !g.inside(7, 2));
    }

    #[test]
    fn roi_restricts_and_centres() {
        let spec = GridSpec::square(16, 8).with_roi(Roi::parse("10,20,60,50").unwrap());
        let g = Grid::new(&spec, 100, 100).unwrap();
        assert_eq!((g.nx, g.ny), (5, 2));
        assert_eq!(g.origin_x, 10 + (50 - 48) / 2);
        assert_eq!(g.origin_y, 20 + (30 - 24) / 2);
    }

    #[test]
    fn window_larger_than_image_is_an_error() {
        let e = Grid::new(&GridSpec::square(128, 32), 100, 300).unwrap_err();
        assert!(
            e.to_string().contains("larger than the 100×300 image"),
            "{e}"
        );
        let e = Grid::new(&GridSpec::square(0, 32), 100, 300).unwrap_err();
        assert!(e.to_string().contains("window size"), "{e}");
    }

    #[test]
    fn overlap_gives_step() {
        assert_eq!(GridSpec::step_from_overlap(128, 75.0).unwrap(), 32);
        assert!(GridSpec::step_from_overlap(128, 100.0).is_err());
    }
}
