//! Vector fields in physical units: positions on the board in mm (x right, y up) and
//! displacements in mm, with v positive upwards; rates in mm/s when the field knows Δt.
//!
//! The pixel field stays as it is (`x`, `y`, `u`, `v` in px, y down); the physical quantities
//! are added as extra per-vector fields with their units, which every writer carries:
//! `x_mm`, `y_mm`, `u_mm`, `v_mm` and, given Δt, `vx_mm_s`, `vy_mm_s`.

use super::Calibration;
use crate::error::{Error, Result};
use crate::field::VectorField;

/// Which images the PIV ran on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixelSpace {
    /// The camera's images, as taken: positions go through the calibration's map, and a
    /// displacement d at x becomes map(x + d) − map(x), exact for a non-linear map.
    Source,
    /// Images rectified with this calibration: a uniform scale and a y flip.
    Rectified,
}

impl Calibration {
    /// Adds physical positions and displacements to `field`, telling from the image size the
    /// field's grid was laid on whether it came from source or rectified images.
    pub fn to_physical(&self, field: &mut VectorField) -> Result<PixelSpace> {
        let size = (field.grid.image_width, field.grid.image_height);
        let source = size == (self.image_width, self.image_height);
        let rectified = size == (self.output.width, self.output.height);
        let space = match (source, rectified) {
            (true, false) => PixelSpace::Source,
            (false, true) => PixelSpace::Rectified,
            (true, true) => {
                return Err(Error::Settings(format!(
                    "source and rectified images are both {}×{} px: say which the field came \
                     from",
                    size.0, size.1
                )))
            }
            (false, false) => {
                return Err(Error::Mismatch(format!(
                    "the field is from {}×{} px images; the calibration is for {}×{} px source \
                     images and {}×{} px rectified ones",
                    size.0,
                    size.1,
                    self.image_width,
                    self.image_height,
                    self.output.width,
                    self.output.height
                )))
            }
        };
        self.to_physical_in(field, space)?;
        Ok(space)
    }

    /// Adds physical positions and displacements for a field measured in `space`.
    pub fn to_physical_in(&self, field: &mut VectorField, space: PixelSpace) -> Result<()> {
        let g = field.grid;
        let n = field.len();
        let (mut xs, mut ys, mut us, mut vs) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for iy in 0..g.ny {
            for ix in 0..g.nx {
                let k = field.index(ix, iy);
                let p = [g.x(ix), g.y(iy)];
                let d = [f64::from(field.u[k]), f64::from(field.v[k])];
                let (pos, disp) = match space {
                    PixelSpace::Rectified => {
                        let s = self.output.mm_per_px;
                        (self.output.world(p[0], p[1]), Some([d[0] * s, -d[1] * s]))
                    }
                    PixelSpace::Source => {
                        let at = self.model.to_world(p).unwrap_or([f64::NAN; 2]);
                        let moved = if d[0].is_finite() && d[1].is_finite() {
                            self.model.to_world([p[0] + d[0], p[1] + d[1]])
                        } else {
                            None
                        };
                        (at, moved.map(|m| [m[0] - at[0], m[1] - at[1]]))
                    }
                };
                let disp = disp.unwrap_or([f64::NAN; 2]);
                xs.push(pos[0] as f32);
                ys.push(pos[1] as f32);
                us.push(disp[0] as f32);
                vs.push(disp[1] as f32);
            }
        }
        let rate = field.delta_t.filter(|t| t.is_finite() && *t > 0.0);
        let rates = rate.map(|dt| {
            let per =
                |d: &[f32]| -> Vec<f32> { d.iter().map(|x| (f64::from(*x) / dt) as f32).collect() };
            (per(&us), per(&vs))
        });
        field.set_extra("x_mm", "mm", "board x of the vector (right)", xs);
        field.set_extra("y_mm", "mm", "board y of the vector (up)", ys);
        field.set_extra("u_mm", "mm", "displacement along board x", us);
        field.set_extra("v_mm", "mm", "displacement along board y (up)", vs);
        if let Some((vx, vy)) = rates {
            field.set_extra("vx_mm_s", "mm/s", "velocity along board x", vx);
            field.set_extra("vy_mm_s", "mm/s", "velocity along board y (up)", vy);
        }
        Ok(())
    }
}
