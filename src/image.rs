//! The in-memory image every stage works on: one grey plane of `f32`, row-major.
//!
//! Values keep the file's native scale (0–255 for 8-bit, 0–65535 for 16-bit, as stored for
//! float files), so that what was measured is never rescaled behind the user's back.

use crate::error::{Error, Result};

/// A grey image: `data[row * width + col]`, pixel centres at x = col, y = row.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl Image {
    /// "`path` is W×H": how an error about sizes that differ names each image.
    pub fn named_size(&self, path: &std::path::Path) -> String {
        format!("{} is {}×{}", path.display(), self.width, self.height)
    }

    /// A black image.
    pub fn zeros(width: usize, height: usize) -> Self {
        Image {
            width,
            height,
            data: vec![0.0; width * height],
        }
    }

    /// Wraps a buffer, checking that its length matches the size.
    pub fn from_vec(width: usize, height: usize, data: Vec<f32>) -> Result<Self> {
        if data.len() != width * height {
            return Err(Error::Mismatch(format!(
                "image buffer of {} values for {width}×{height} pixels",
                data.len()
            )));
        }
        Ok(Image {
            width,
            height,
            data,
        })
    }

    /// The pixel at column `x`, row `y`.
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }

    /// One row as a slice.
    #[inline]
    pub fn row(&self, y: usize) -> &[f32] {
        &self.data[y * self.width..(y + 1) * self.width]
    }

    /// Smallest and largest value (NaN ignored); (0, 0) for an empty image.
    pub fn min_max(&self) -> (f32, f32) {
        let mut lo = f32::INFINITY;
        let mut hi = f32::NEG_INFINITY;
        for &v in &self.data {
            if v < lo {
                lo = v;
            }
            if v > hi {
                hi = v;
            }
        }
        if lo > hi {
            (0.0, 0.0)
        } else {
            (lo, hi)
        }
    }
}
