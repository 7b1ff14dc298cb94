//! Regions of interest and masks: static masks from a mask image or a polygon, a rectangle
//! whose edges follow the model (TecPIV §3.3), and a polygon advected vertex by vertex.
//!
//! Masked vectors get [`Status::Masked`] and NaN displacement: they lie outside the model, so
//! replacement never fills them and no derivative uses them.

mod advected;
mod mask;
mod polygon;
mod rect;

pub use advected::AdvectedPolygon;
pub use mask::PixelMask;
pub use polygon::Polygon;
pub use rect::AdvectedRect;

use crate::error::{Error, Result};
use crate::field::{Status, VectorField};

/// Masks the vectors where `which` is true; returns how many were masked.
pub fn apply_mask(field: &mut VectorField, which: &[bool]) -> Result<usize> {
    if which.len() != field.len() {
        return Err(Error::Mismatch(format!(
            "mask of {} vectors for a field of {}",
            which.len(),
            field.len()
        )));
    }
    let mut n = 0;
    for (k, _) in which.iter().enumerate().filter(|(_, &m)| m) {
        field.status[k] = Status::Masked;
        field.interpolated[k] = false;
        field.u[k] = f32::NAN;
        field.v[k] = f32::NAN;
        n += 1;
    }
    Ok(n)
}
