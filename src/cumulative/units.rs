//! The units of a series' increments — pixels, rectified mm (a scaled, y-flipped copy of the
//! pixel grid) or mm through the calibration's map of frames as taken — and their way back to
//! the pixels the sums are made in and to the board's axes the series is written in.

use crate::calibration::models::Model;
use crate::calibration::Calibration;
use crate::error::{Error, Result};
use crate::field::{ExtraField, PhysicalPositions, Space, Status, VectorField};
use std::borrow::Cow;

/// Board positions of a rectified field's grid: X = x0 + s·x, Y = y0 − s·y (x, y in pixels).
#[derive(Clone, Debug, PartialEq)]
pub(super) struct LinearMap {
    unit: String,
    s: f64,
    x0: f64,
    y0: f64,
}

/// Cumulative fields odd under y → −y: F = D·F·D, U = D·U·D, angles and the shear and
/// vorticity of the Eulerian total change sign (D = diag(1, −1)).
const ODD_IN_Y: [&str; 9] = [
    "eul_exy",
    "eul_omega",
    "eul_theta_p",
    "f_xy",
    "f_yx",
    "rotation",
    "u_xy",
    "s1_azimuth",
    "s1_azimuth_ref",
];

impl LinearMap {
    /// The map of a physical field, or an error when its positions are not a scaled,
    /// y-flipped copy of its pixel grid (frames correlated as taken, through a perspective
    /// or polynomial map, which pixel sums cannot follow).
    fn of(field: &VectorField) -> Result<Option<LinearMap>> {
        let Space::Physical(p) = &field.space else {
            return Ok(None);
        };
        let g = field.grid;
        if field.is_empty() {
            return Err(p.count_error(0));
        }
        p.check_count(field.len())?;
        let (xa, ya) = (g.x(0), g.y(0));
        let k_last = field.len() - 1;
        let (xb, yb) = (g.x(g.nx - 1), g.y(g.ny - 1));
        let s = if g.nx > 1 {
            (p.x[k_last] - p.x[0]) / (xb - xa)
        } else if g.ny > 1 {
            (p.y[0] - p.y[k_last]) / (yb - ya)
        } else {
            f64::NAN
        };
        let not_linear = || {
            Error::Mismatch(format!(
                "the increments are in {} on a grid that is not a uniform scale of the pixel \
                 grid (frames not rectified): cumulative sums need rectified frames, or the \
                 calibration that mapped them (SeriesOptions::calibration)",
                p.unit
            ))
        };
        if !(s.is_finite() && s > 0.0) {
            return Err(not_linear());
        }
        let map = LinearMap {
            unit: p.unit.clone(),
            s,
            x0: p.x[0] - s * xa,
            y0: p.y[0] + s * ya,
        };
        // Rounding of the stored positions, far below any grid step.
        let tol = 1e-6 * s * (g.image_width + g.image_height) as f64;
        for iy in 0..g.ny {
            for ix in 0..g.nx {
                let k = field.index(ix, iy);
                let (x, y) = (map.x0 + s * g.x(ix), map.y0 - s * g.y(iy));
                if (p.x[k] - x).abs() > tol || (p.y[k] - y).abs() > tol {
                    return Err(not_linear());
                }
            }
        }
        Ok(Some(map))
    }

    /// The increment in pixels of its grid (x right, y down), without its extras.
    pub(super) fn to_pixels(&self, field: &VectorField) -> VectorField {
        let mut f = VectorField {
            extra: Vec::new(),
            space: Space::Pixels,
            ..field.clone()
        };
        let s = self.s as f32;
        f.u.iter_mut().for_each(|x| *x /= s);
        f.v.iter_mut().for_each(|x| *x = -*x / s);
        f
    }

    /// A cumulative field of the pixel sums in board units and axes (x right, y up).
    pub(super) fn to_board(&self, mut e: ExtraField) -> ExtraField {
        let s = self.s as f32;
        match e.name.as_str() {
            "u_eul" | "u_lag" | "path_length" => {
                e.values.iter_mut().for_each(|x| *x *= s);
                e.units = self.unit.clone();
            }
            "v_eul" | "v_lag" => {
                e.values.iter_mut().for_each(|x| *x *= -s);
                e.units = self.unit.clone();
            }
            name if ODD_IN_Y.contains(&name) => {
                let angle = e.units == "degree";
                for x in e.values.iter_mut() {
                    *x = -*x;
                    // Axis azimuths stay in (−90, 90].
                    if angle && name != "rotation" && *x <= -90.0 {
                        *x += 180.0;
                    }
                }
            }
            _ => {}
        }
        e.long_name = board_long_name(&e.name, &e.long_name);
        e
    }
}

/// The long name of cumulative field `name` in board axes (y up) instead of image axes.
pub(super) fn board_long_name(name: &str, long: &str) -> String {
    let mut long = long.to_string();
    if matches!(name, "v_eul" | "v_lag") {
        long = long.replace("y displacement", "y displacement (up)");
    }
    if ODD_IN_Y.contains(&name) {
        long = long.replace("(clockwise on image)", "(counterclockwise)");
    }
    long
}

/// Board positions of the pixel grid of increments correlated as taken, through the
/// calibration's map W, and the state that the cumulative fields in board units need.
#[derive(Clone, Debug)]
pub(super) struct SourceMap {
    model: Model,
    pub(super) unit: String,
    /// W at each grid point (NaN where the map has no answer): the fixed Eulerian points and
    /// the Lagrangian points' start.
    pub(super) at: Vec<[f64; 2]>,
    /// W at each Lagrangian point's current position.
    pub(super) now: Vec<[f64; 2]>,
    /// Length of each point's path on the board.
    pub(super) path: Vec<f64>,
}

impl SourceMap {
    /// The map of `calibration` for the grid of `field`, which must be in physical units with
    /// the positions that map gives (else the field came from elsewhere).
    fn of(calibration: &Calibration, field: &VectorField) -> Result<SourceMap> {
        let Space::Physical(p) = &field.space else {
            return Err(Error::Mismatch(
                "the increments are in pixels but the series was given a calibration for \
                 frames correlated as taken"
                    .into(),
            ));
        };
        let g = field.grid;
        p.check_count(field.len())?;
        let mut at = Vec::with_capacity(field.len());
        for iy in 0..g.ny {
            for ix in 0..g.nx {
                at.push(
                    calibration
                        .model
                        .to_world([g.x(ix), g.y(iy)])
                        .unwrap_or([f64::NAN; 2]),
                );
            }
        }
        let map = SourceMap {
            model: calibration.model.clone(),
            unit: p.unit.clone(),
            now: at.clone(),
            path: vec![0.0; at.len()],
            at,
        };
        map.check(field)?;
        Ok(map)
    }

    /// Refuses an increment whose positions are not W of its grid.
    fn check(&self, field: &VectorField) -> Result<()> {
        let Space::Physical(p) = &field.space else {
            return Err(Error::Mismatch(
                "an increment is in pixels but the first one was in mm through the \
                 calibration's map"
                    .into(),
            ));
        };
        if p.x.len() != self.at.len() || p.y.len() != self.at.len() || p.unit != self.unit {
            return Err(Error::Mismatch(format!(
                "an increment has {} positions in {} but the first one {} in {}",
                p.x.len(),
                p.unit,
                self.at.len(),
                self.unit
            )));
        }
        // The per-pair files store the positions as f64: they agree to rounding.
        let same = |a: f64, b: f64| {
            (a.is_nan() && b.is_nan()) || (a - b).abs() <= 1e-9 * (1.0 + a.abs() + b.abs())
        };
        if let Some(k) = (0..self.at.len())
            .find(|&k| !(same(p.x[k], self.at[k][0]) && same(p.y[k], self.at[k][1])))
        {
            return Err(Error::Mismatch(format!(
                "vector {k} of an increment is at ({}, {}) {} but the calibration's map puts \
                 its grid point at ({}, {}): the increments were not made with this \
                 calibration",
                p.x[k], p.y[k], p.unit, self.at[k][0], self.at[k][1]
            )));
        }
        Ok(())
    }

    /// The increment in pixels of its grid (x right, y down), without its extras:
    /// d_px = W⁻¹(W(x) + d_mm) − x. A usable vector that has no way back (off the map)
    /// becomes "no correlation".
    pub(super) fn to_pixels(&self, field: &VectorField) -> VectorField {
        let mut f = VectorField {
            extra: Vec::new(),
            space: Space::Pixels,
            ..field.clone()
        };
        let g = field.grid;
        for iy in 0..g.ny {
            for ix in 0..g.nx {
                let k = f.index(ix, iy);
                let (x, w) = ([g.x(ix), g.y(iy)], self.at[k]);
                let d = [f64::from(f.u[k]), f64::from(f.v[k])];
                if !(d[0].is_finite() && d[1].is_finite()) {
                    continue;
                }
                let back = self
                    .model
                    .to_image_exact([w[0] + d[0], w[1] + d[1]], None)
                    .filter(|_| w[0].is_finite() && w[1].is_finite());
                match back {
                    Some(p) => {
                        f.u[k] = (p[0] - x[0]) as f32;
                        f.v[k] = (p[1] - x[1]) as f32;
                    }
                    None => {
                        f.u[k] = f32::NAN;
                        f.v[k] = f32::NAN;
                        if f.status[k] == Status::Valid || f.interpolated[k] {
                            f.status[k] = Status::NoCorrelation;
                            f.interpolated[k] = false;
                        }
                    }
                }
            }
        }
        f
    }

    /// Moves the board positions of the points to their new pixel positions, adding each
    /// step's length on the board to the paths.
    pub(super) fn follow(&mut self, positions: &[(f64, f64)], before: &[(f64, f64)]) {
        for (k, (p, q)) in positions.iter().zip(before).enumerate() {
            if p == q {
                continue;
            }
            let w = self.model.to_world([p.0, p.1]).unwrap_or([f64::NAN; 2]);
            let old = self.now[k];
            self.path[k] += (w[0] - old[0]).hypot(w[1] - old[1]);
            self.now[k] = w;
        }
    }

    /// Physical positions of the grid points.
    pub(super) fn positions(&self) -> Space {
        Space::Physical(PhysicalPositions {
            unit: self.unit.clone(),
            x: self.at.iter().map(|w| w[0]).collect(),
            y: self.at.iter().map(|w| w[1]).collect(),
        })
    }
}

/// How increments relate to the pixel grid the sums are made on.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Units {
    Pixels,
    Rectified(LinearMap),
    /// Frames correlated as taken, in mm through the calibration's map.
    Source,
}

impl Units {
    fn describe(&self) -> String {
        match self {
            Units::Pixels => "pixels".into(),
            Units::Rectified(m) => format!("{} at {} {0}/px", m.unit, m.s),
            Units::Source => "mm through the calibration's map (frames as taken)".into(),
        }
    }
}

/// The units of a series' increments, fixed by the first one, and their way back to the
/// pixels of their grid: what the sums, the material points and a followed region move in.
pub struct IncrementUnits {
    units: Option<Units>,
    calibration: Option<Calibration>,
    /// The calibration's map on this grid, once an increment from frames as taken came.
    pub(super) source: Option<SourceMap>,
}

impl IncrementUnits {
    /// `calibration`: the map of frames correlated as taken (see [`SeriesOptions`]).
    pub fn new(calibration: Option<Calibration>) -> Self {
        IncrementUnits {
            units: None,
            calibration,
            source: None,
        }
    }

    /// The units of `increment`: from frames as taken when a calibration was given and the
    /// increment's grid was laid on its source images, else pixels or rectified.
    fn units_of(&mut self, increment: &VectorField) -> Result<Units> {
        if let (Some(cal), Space::Physical(_)) = (&self.calibration, &increment.space) {
            let g = increment.grid;
            if (g.image_width, g.image_height) == (cal.image_width, cal.image_height) {
                match &self.source {
                    Some(map) => map.check(increment)?,
                    None => self.source = Some(SourceMap::of(cal, increment)?),
                }
                return Ok(Units::Source);
            }
        }
        Ok(match LinearMap::of(increment)? {
            Some(m) => Units::Rectified(m),
            None => Units::Pixels,
        })
    }

    /// The units of `increment`, which must be those of the first.
    pub(super) fn check(&mut self, increment: &VectorField) -> Result<Units> {
        let units = self.units_of(increment)?;
        match &self.units {
            None => self.units = Some(units.clone()),
            Some(first) if *first != units => {
                return Err(Error::Mismatch(format!(
                    "an increment is in {} but the first one was in {}",
                    units.describe(),
                    first.describe()
                )));
            }
            Some(_) => {}
        }
        Ok(units)
    }

    /// `increment` in pixels of its grid (x right, y down): itself when it is in pixels, else
    /// a converted copy without its extras.
    pub fn to_pixels<'a>(&mut self, increment: &'a VectorField) -> Result<Cow<'a, VectorField>> {
        Ok(match self.check(increment)? {
            Units::Pixels => Cow::Borrowed(increment),
            Units::Rectified(m) => Cow::Owned(m.to_pixels(increment)),
            Units::Source => Cow::Owned(
                self.source
                    .as_ref()
                    .expect("set by units_of")
                    .to_pixels(increment),
            ),
        })
    }
}
