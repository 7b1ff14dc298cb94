//! Vector fields in physical units: positions on the board in mm (x right, y up) and
//! displacements in mm with v positive upwards; derivatives with respect to board axes.
//!
//! [`Calibration::to_physical_in`] turns a pixel field into a physical one in place: `u`, `v`
//! become mm, the positions go into [`Space::Physical`] (one per vector, because a projective
//! or polynomial map bends the grid's rows and columns), and, given Δt, the velocity is added
//! as extras `vx`, `vy` (mm/s). Validation, replacement and smoothing run before, in pixels,
//! where their thresholds are set; derivatives run after, with [`physical_derivatives`].

use super::Calibration;
use crate::derivatives::{self, Axis, Gradient, Scheme};
use crate::error::{Error, Result};
use crate::field::{PhysicalPositions, Space, Status, VectorField};

/// Which images the PIV ran on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixelSpace {
    /// The camera's images, as taken: positions go through the calibration's map, and a
    /// displacement d at x becomes map(x + d) − map(x), exact for a non-linear map.
    Source,
    /// Images rectified with this calibration: a uniform scale and a y flip.
    Rectified,
}

/// Length unit of calibrated fields.
pub const LENGTH_UNIT: &str = "mm";

impl Calibration {
    /// Converts `field` to physical units, telling from the image size the field's grid was
    /// laid on whether it came from source or rectified images.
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
            (false, false) => return Err(self.size_mismatch(size, None)),
        };
        self.to_physical_in(field, space)?;
        Ok(space)
    }

    fn size_mismatch(&self, size: (usize, usize), space: Option<PixelSpace>) -> Error {
        let expected = match space {
            Some(PixelSpace::Source) => format!(
                "the calibration is for {}×{} px source images",
                self.image_width, self.image_height
            ),
            Some(PixelSpace::Rectified) => format!(
                "its rectified images are {}×{} px",
                self.output.width, self.output.height
            ),
            None => format!(
                "the calibration is for {}×{} px source images and {}×{} px rectified ones",
                self.image_width, self.image_height, self.output.width, self.output.height
            ),
        };
        Error::Mismatch(format!(
            "the field is from {}×{} px images; {expected}",
            size.0, size.1
        ))
    }

    /// Converts a pixel field measured in `space` to board positions and displacements (mm).
    pub fn to_physical_in(&self, field: &mut VectorField, space: PixelSpace) -> Result<()> {
        if let Space::Physical(p) = &field.space {
            return Err(Error::Settings(format!(
                "the field is already in physical units ({})",
                p.unit
            )));
        }
        let g = field.grid;
        let size = (g.image_width, g.image_height);
        let want = match space {
            PixelSpace::Source => (self.image_width, self.image_height),
            PixelSpace::Rectified => (self.output.width, self.output.height),
        };
        if size != want {
            return Err(self.size_mismatch(size, Some(space)));
        }
        let n = field.len();
        let (mut xs, mut ys) = (Vec::with_capacity(n), Vec::with_capacity(n));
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
                xs.push(pos[0]);
                ys.push(pos[1]);
                field.u[k] = disp[0] as f32;
                field.v[k] = disp[1] as f32;
            }
        }
        field.space = Space::Physical(PhysicalPositions {
            unit: LENGTH_UNIT.into(),
            x: xs,
            y: ys,
        });
        if let Some(dt) = field.delta_t.filter(|t| t.is_finite() && *t > 0.0) {
            let per =
                |d: &[f32]| -> Vec<f32> { d.iter().map(|x| (f64::from(*x) / dt) as f32).collect() };
            let (vx, vy) = (per(&field.u), per(&field.v));
            let units = format!("{LENGTH_UNIT}/s");
            field.set_extra("vx", &units, "velocity along board x (right)", vx);
            field.set_extra("vy", &units, "velocity along board y (up)", vy);
        }
        Ok(())
    }
}

/// The derivative fields of `derivatives::compute` (same names), for a field in physical
/// space: gradients with respect to board x and y (up), from differences along the grid and
/// the local Jacobian of the positions (chain rule), so that a bent grid is handled too.
/// Strains are dimensionless, per pair, or per second given `dt` (else the field's Δt).
pub fn physical_derivatives(field: &mut VectorField, dt: Option<f64>) -> Result<()> {
    physical_derivatives_with(field, dt, Scheme::SecondOrder)
}

/// [`physical_derivatives`] with the finite-difference stencils of `scheme` (for the
/// differences along the grid of both the displacement and the positions).
pub fn physical_derivatives_with(
    field: &mut VectorField,
    dt: Option<f64>,
    scheme: Scheme,
) -> Result<()> {
    let Space::Physical(pos) = &field.space else {
        return Err(Error::Settings(
            "physical derivatives need a field in physical units".into(),
        ));
    };
    if let Some(x) = dt.filter(|x| !(x.is_finite() && *x > 0.0)) {
        return Err(Error::Settings(format!(
            "derivatives: dt = {x} must be a positive number"
        )));
    }
    let dt = dt.or(field.delta_t.filter(|t| t.is_finite() && *t > 0.0));
    let unit = pos.unit.clone();
    let n = field.len();
    let (grads, usable) = gradients_in(field, pos, scheme);
    let u: Vec<f64> = field.u.iter().map(|&x| f64::from(x)).collect();
    let v: Vec<f64> = field.v.iter().map(|&x| f64::from(x)).collect();
    let rate = dt.map_or(1.0, |t| 1.0 / t);
    let mut columns: Vec<Vec<f32>> = vec![Vec::with_capacity(n); derivatives::NAMES.len()];
    for k in 0..n {
        let g = &grads[k];
        let (du_dx, du_dy) = (g.du_dx * rate, g.du_dy * rate);
        let (dv_dx, dv_dy) = (g.dv_dx * rate, g.dv_dy * rate);
        let q = Gradient {
            du_dx,
            du_dy,
            dv_dx,
            dv_dy,
        }
        .quantities();
        let (mag, azimuth) = if usable[k] {
            (u[k].hypot(v[k]) * rate, v[k].atan2(u[k]).to_degrees())
        } else {
            (f64::NAN, f64::NAN)
        };
        let row = [
            du_dx, du_dy, dv_dx, dv_dy, q.exx, q.eyy, q.exy, q.omega, q.div, q.gmax, q.e1, q.e2,
            q.theta_p, q.i1, q.i2, mag, azimuth,
        ];
        for (col, x) in columns.iter_mut().zip(row) {
            col.push(x as f32);
        }
    }
    let described = derivatives::descriptions(dt.is_some(), &unit, true);
    for ((name, values), (units, long_name)) in
        derivatives::NAMES.iter().zip(columns).zip(described)
    {
        field.set_extra(name, &units, &long_name, values);
    }
    Ok(())
}

/// The displacement gradient with respect to board x and y (up) at every vector of a field
/// in physical space (NaN where it is not usable), as [`physical_derivatives`] takes it:
/// differences along the grid and the local Jacobian of the positions (chain rule). Exact for
/// a displacement affine in board coordinates, however bent the grid.
pub fn board_gradients(field: &VectorField, scheme: Scheme) -> Result<Vec<Gradient>> {
    let Space::Physical(pos) = &field.space else {
        return Err(Error::Settings(
            "board gradients need a field in physical units".into(),
        ));
    };
    pos.check_count(field.len())?;
    Ok(gradients_in(field, pos, scheme).0)
}

/// Board gradients at every vector, and which vectors are usable.
fn gradients_in(
    field: &VectorField,
    pos: &PhysicalPositions,
    scheme: Scheme,
) -> (Vec<Gradient>, Vec<bool>) {
    let (nx, ny, n) = (field.grid.nx, field.grid.ny, field.len());
    let usable: Vec<bool> = (0..n)
        .map(|k| {
            (field.status[k] == Status::Valid || field.interpolated[k])
                && field.u[k].is_finite()
                && field.v[k].is_finite()
                && pos.x[k].is_finite()
                && pos.y[k].is_finite()
        })
        .collect();
    let placed: Vec<bool> = (0..n)
        .map(|k| pos.x[k].is_finite() && pos.y[k].is_finite())
        .collect();
    let u: Vec<f64> = field.u.iter().map(|&x| f64::from(x)).collect();
    let v: Vec<f64> = field.v.iter().map(|&x| f64::from(x)).collect();
    // Differences per grid step; the positions use every placed vector, a smooth map.
    let along = |values: &[f64], mask: &[bool], axis| {
        derivatives::gradient_with(values, mask, nx, ny, axis, 1.0, scheme)
    };
    let (ui, uj) = (along(&u, &usable, Axis::X), along(&u, &usable, Axis::Y));
    let (vi, vj) = (along(&v, &usable, Axis::X), along(&v, &usable, Axis::Y));
    let (xi, xj) = (
        along(&pos.x, &placed, Axis::X),
        along(&pos.x, &placed, Axis::Y),
    );
    let (yi, yj) = (
        along(&pos.y, &placed, Axis::X),
        along(&pos.y, &placed, Axis::Y),
    );
    let grads = (0..n)
        .map(|k| {
            // [du/dX du/dY] = [du/di du/dj] · J⁻¹ with J = ∂(X, Y)/∂(i, j).
            let det = xi[k] * yj[k] - xj[k] * yi[k];
            let inv =
                |a: f64, b: f64| ((a * yj[k] - b * yi[k]) / det, (b * xi[k] - a * xj[k]) / det);
            let (du_dx, du_dy) = inv(ui[k], uj[k]);
            let (dv_dx, dv_dy) = inv(vi[k], vj[k]);
            Gradient {
                du_dx,
                du_dy,
                dv_dx,
                dv_dy,
            }
        })
        .collect();
    (grads, usable)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Grid, GridSpec};

    /// A physical field on a sheared, rotated grid with an affine displacement: the
    /// gradient with respect to board axes is the affine matrix, whatever the grid.
    #[test]
    fn derivatives_follow_board_axes_on_a_bent_grid() {
        let grid = Grid::new(&GridSpec::square(16, 8), 16 + 8 * 6, 16 + 8 * 5).unwrap();
        let mut f = VectorField::zeros(grid);
        let (a, b, c, d) = (0.01, -0.004, 0.003, 0.002);
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        for iy in 0..grid.ny {
            for ix in 0..grid.nx {
                let (i, j) = (ix as f64, iy as f64);
                // Positions: x = 3i + 0.5j, y = −2.5j + 0.4i (rows go down the board).
                let (x, y) = (10.0 + 3.0 * i + 0.5 * j, 50.0 - 2.5 * j + 0.4 * i);
                let k = f.index(ix, iy);
                f.u[k] = (0.2 + a * x + b * y) as f32;
                f.v[k] = (-0.1 + c * x + d * y) as f32;
                xs.push(x);
                ys.push(y);
            }
        }
        f.space = Space::Physical(PhysicalPositions {
            unit: "mm".into(),
            x: xs,
            y: ys,
        });
        physical_derivatives(&mut f, Some(2.0)).unwrap();
        let get = |name: &str| f.extra(name).unwrap().values.clone();
        for (name, want) in [("du_dx", a), ("du_dy", b), ("dv_dx", c), ("dv_dy", d)] {
            for value in get(name) {
                assert!(
                    (f64::from(value) - want / 2.0).abs() < 1e-6,
                    "{name} {value}"
                );
            }
        }
        assert_eq!(f.extra("exx").unwrap().units, "1/s");
        assert_eq!(f.extra("mag").unwrap().units, "mm/s");
        let omega = get("omega")[7];
        assert!((f64::from(omega) - (c - b) / 2.0).abs() < 1e-6);
        assert!(physical_derivatives(&mut VectorField::zeros(grid), None).is_err());
    }
}
