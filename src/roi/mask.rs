//! Static masks: pixels outside the model (frame, walls, shadows) from a mask image or a
//! polygon, and the vectors whose windows they cover.

use super::polygon::Polygon;
use crate::error::{Error, Result};
use crate::field::VectorField;
use crate::grid::Grid;
use std::path::Path;

/// A per-pixel mask: true where the pixel is masked.
#[derive(Clone, Debug, PartialEq)]
pub struct PixelMask {
    pub width: usize,
    pub height: usize,
    masked: Vec<bool>,
}

impl PixelMask {
    /// Reads a mask image (any format [`crate::image_io::read_image`] reads): non-zero pixels
    /// are masked.
    pub fn from_image(path: &Path) -> Result<Self> {
        let img = crate::image_io::read_image(path)?;
        Ok(PixelMask {
            width: img.width,
            height: img.height,
            masked: img.data.iter().map(|&x| x != 0.0).collect(),
        })
    }

    /// Masks the pixels whose centres lie inside (or, with `outside`, outside) `polygon`.
    pub fn from_polygon(width: usize, height: usize, polygon: &Polygon, outside: bool) -> Self {
        let masked = (0..height)
            .flat_map(|i| (0..width).map(move |j| (j as f64, i as f64)))
            .map(|(x, y)| polygon.contains(x, y) != outside)
            .collect();
        PixelMask {
            width,
            height,
            masked,
        }
    }

    /// The pixels masked by either mask.
    pub fn union(&self, other: &PixelMask) -> Result<PixelMask> {
        if (self.width, self.height) != (other.width, other.height) {
            return Err(Error::Mismatch(format!(
                "masks of {}×{} and {}×{} pixels cannot be combined",
                self.width, self.height, other.width, other.height
            )));
        }
        Ok(PixelMask {
            width: self.width,
            height: self.height,
            masked: self
                .masked
                .iter()
                .zip(&other.masked)
                .map(|(a, b)| *a || *b)
                .collect(),
        })
    }

    pub fn is_masked(&self, col: usize, row: usize) -> bool {
        self.masked[row * self.width + col]
    }

    /// Number of masked pixels.
    pub fn count(&self) -> usize {
        self.masked.iter().filter(|&&m| m).count()
    }

    /// Fraction of each window of `grid` that is masked (summed-area table: cost independent
    /// of the window size).
    pub fn window_fractions(&self, grid: &Grid) -> Result<Vec<f64>> {
        if (grid.image_width, grid.image_height) != (self.width, self.height) {
            return Err(Error::Mismatch(format!(
                "mask is {}×{} but the grid was laid on {}×{} images",
                self.width, self.height, grid.image_width, grid.image_height
            )));
        }
        let w1 = self.width + 1;
        let mut sat = vec![0u32; w1 * (self.height + 1)];
        for i in 0..self.height {
            let mut row = 0u32;
            for j in 0..self.width {
                row += u32::from(self.masked[i * self.width + j]);
                sat[(i + 1) * w1 + j + 1] = sat[i * w1 + j + 1] + row;
            }
        }
        let area = (grid.window_x * grid.window_y) as f64;
        Ok((0..grid.len())
            .map(|k| {
                let (c0, r0) = grid.window_origin(k);
                let (c1, r1) = (c0 + grid.window_x, r0 + grid.window_y);
                let s =
                    sat[r1 * w1 + c1] + sat[r0 * w1 + c0] - sat[r0 * w1 + c1] - sat[r1 * w1 + c0];
                f64::from(s) / area
            })
            .collect())
    }

    /// Marks masked the vectors whose windows are masked by more than `max_fraction`
    /// (0.5: the vector's own position is, roughly; 0: any masked pixel). Returns how many.
    pub fn apply(&self, field: &mut VectorField, max_fraction: f64) -> Result<usize> {
        if !(0.0..=1.0).contains(&max_fraction) {
            return Err(Error::Settings(format!(
                "masked fraction {max_fraction} must be between 0 and 1"
            )));
        }
        let fractions = self.window_fractions(&field.grid)?;
        let which: Vec<bool> = fractions.iter().map(|&f| f > max_fraction).collect();
        super::apply_mask(field, &which)
    }
}
