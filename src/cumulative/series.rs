//! A series file (time dimension) of incremental fields with their Eulerian and Lagrangian
//! cumulative displacement and finite strain, built while the increments stream past: only
//! the current increment and the running sums are in memory, whatever the number of pairs.
//!
//! Increments in physical units are accepted when they come from rectified frames: their
//! positions map to the pixel grid by a uniform scale s and a y flip (X = X0 + s·x,
//! Y = Y0 − s·y). They are accumulated in pixels (u/s, −v/s) and the cumulative fields are
//! turned back to the board's axes: lengths ×s with v flipped, and under the reflection
//! y → −y the quantities odd in y change sign (`ODD_IN_Y`).
//!
//! Increments from frames correlated as taken are in mm through the calibration's map W
//! (image → board, perspective or polynomial), d_mm = W(x + d_px) − W(x); given the
//! calibration ([`SeriesOptions::calibration`]) the series goes back to pixels exactly,
//! d_px = W⁻¹(W(x) + d_mm) − x (Newton's iteration on W), and tracks the material points in
//! pixels, where the increments were measured. What it writes is in board units and axes:
//! the Eulerian total is the sum of the mm increments at the fixed board points (a pixel sum
//! mapped through W would mix the map's curvature into a uniform motion); the Lagrangian
//! displacement is W(x + D_px) − W(x) at the points' start, its path length the sum of the
//! steps on the board, and its strain and deformation gradient the board gradients of that
//! displacement on the bent grid of start positions (exact for a deformation homogeneous on
//! the board, whatever the camera).

use super::eulerian::Eulerian;
use super::lagrangian::Lagrangian;
use super::sample::Interpolation;
use super::strain::{add_finite_strain_with, board_deformation_gradients, set_finite_strain};
use crate::calibration::models::Model;
use crate::calibration::physical::physical_derivatives_with;
use crate::calibration::Calibration;
use crate::derivatives::Scheme;
use crate::error::{Error, Result};
use crate::field::{ExtraField, PhysicalPositions, Space, Status, VectorField};
use crate::grid::Grid;
use crate::output::write_series_with;
use std::borrow::Cow;
use std::path::Path;

/// What the series holds besides the increments.
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesOptions {
    /// How increments are sampled at the tracked points.
    pub interpolation: Interpolation,
    /// Add the finite-strain fields of the Lagrangian cumulative displacement.
    pub finite_strain: bool,
    /// `units` of the time coordinate (e.g. "frame", "s").
    pub time_units: String,
    /// Finite differences of the Eulerian strain and the deformation gradient. The sums are
    /// smooth where the per-pair fields are noisy, so the truncation error of second-order
    /// differences on a coarse grid can dominate: [`Scheme::FourthOrder`] removes it.
    pub derivatives: Scheme,
    /// The calibration that turned increments from frames correlated as taken into mm: with
    /// it such increments are accumulated (their grid's image size is the calibration's
    /// source size); without it only pixel and rectified increments are.
    pub calibration: Option<Calibration>,
}

impl Default for SeriesOptions {
    fn default() -> Self {
        SeriesOptions {
            interpolation: Interpolation::default(),
            finite_strain: true,
            time_units: "pair".into(),
            derivatives: Scheme::default(),
            calibration: None,
        }
    }
}

/// What a written series counted.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SeriesReport {
    pub frames: usize,
    /// Vectors of the last Eulerian total short of at least one increment.
    pub eulerian_incomplete: usize,
    /// Material points not followed through every increment.
    pub lagrangian_stopped: usize,
}

/// Extra fields, besides those of the increments, that every frame of the series has.
pub const EULERIAN_NAMES: [&str; 7] = [
    "u_eul",
    "v_eul",
    "eul_missing",
    "eul_exx",
    "eul_eyy",
    "eul_exy",
    "eul_omega",
];
pub const LAGRANGIAN_NAMES: [&str; 4] = ["u_lag", "v_lag", "path_length", "tracked_pairs"];

/// Stand-in for a pair whose field could not be made or read: every vector `NoCorrelation`,
/// so the cumulative fields count it as missing instead of silently skipping a pair.
pub fn missing_increment(grid: &Grid) -> VectorField {
    let mut f = VectorField::zeros(*grid);
    f.u.iter_mut().for_each(|x| *x = f32::NAN);
    f.v.iter_mut().for_each(|x| *x = f32::NAN);
    f.status.iter_mut().for_each(|s| *s = Status::NoCorrelation);
    f
}

/// Board positions of a rectified field's grid: X = x0 + s·x, Y = y0 − s·y (x, y in pixels).
#[derive(Clone, Debug, PartialEq)]
struct LinearMap {
    unit: String,
    s: f64,
    x0: f64,
    y0: f64,
}

/// Cumulative fields odd under y → −y: F = D·F·D, U = D·U·D, angles and the shear and
/// vorticity of the Eulerian total change sign (D = diag(1, −1)).
const ODD_IN_Y: [&str; 8] = [
    "eul_exy",
    "eul_omega",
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
        if field.is_empty() || p.x.len() != field.len() || p.y.len() != field.len() {
            return Err(Error::Mismatch(format!(
                "{} positions ({}, {}) for {} vectors",
                p.unit,
                p.x.len(),
                p.y.len(),
                field.len()
            )));
        }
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
    fn to_pixels(&self, field: &VectorField) -> VectorField {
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
    fn to_board(&self, mut e: ExtraField) -> ExtraField {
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
fn board_long_name(name: &str, long: &str) -> String {
    let mut long = long.to_string();
    if matches!(name, "v_eul" | "v_lag") {
        long = long.replace("along y", "along board y (up)");
    }
    if ODD_IN_Y.contains(&name) {
        long = long
            .replace("(clockwise on the image)", "(counterclockwise)")
            .replace(
                "in image axes (y down): positive is clockwise as seen on the image",
                "in board axes (y up): positive is counterclockwise",
            );
    }
    if matches!(name, "rotation" | "s1_azimuth" | "s1_azimuth_ref") {
        long = long.replace("from +x towards +y", "from board +x towards board +y (up)");
    }
    long
}

/// Board positions of the pixel grid of increments correlated as taken, through the
/// calibration's map W, and the state that the cumulative fields in board units need.
#[derive(Clone, Debug)]
struct SourceMap {
    model: Model,
    unit: String,
    /// W at each grid point (NaN where the map has no answer): the fixed Eulerian points and
    /// the Lagrangian points' start.
    at: Vec<[f64; 2]>,
    /// W at each Lagrangian point's current position.
    now: Vec<[f64; 2]>,
    /// Length of each point's path on the board.
    path: Vec<f64>,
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
        if p.x.len() != field.len() || p.y.len() != field.len() {
            return Err(Error::Mismatch(format!(
                "{} positions ({}, {}) for {} vectors",
                p.unit,
                p.x.len(),
                p.y.len(),
                field.len()
            )));
        }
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
    fn to_pixels(&self, field: &VectorField) -> VectorField {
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
    fn follow(&mut self, positions: &[(f64, f64)], before: &[(f64, f64)]) {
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
    fn positions(&self) -> Space {
        Space::Physical(PhysicalPositions {
            unit: self.unit.clone(),
            x: self.at.iter().map(|w| w[0]).collect(),
            y: self.at.iter().map(|w| w[1]).collect(),
        })
    }
}

/// How increments relate to the pixel grid the sums are made on.
#[derive(Clone, Debug, PartialEq)]
enum Units {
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
    source: Option<SourceMap>,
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
    fn check(&mut self, increment: &VectorField) -> Result<Units> {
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

/// Running cumulative state: feed increments, read frames of the series.
pub struct Cumulative {
    eulerian: Eulerian,
    lagrangian: Lagrangian,
    finite_strain: bool,
    scheme: Scheme,
    units: IncrementUnits,
}

impl Cumulative {
    pub fn new(grid: &Grid, options: &SeriesOptions) -> Self {
        Cumulative {
            eulerian: Eulerian::new(*grid),
            lagrangian: Lagrangian::on_grid(grid).with_interpolation(options.interpolation),
            finite_strain: options.finite_strain,
            scheme: options.derivatives,
            units: IncrementUnits::new(options.calibration.clone()),
        }
    }

    /// Adds `increment` to both cumulative fields and returns it with their fields added:
    /// in pixels for a pixel increment, in board units and axes for a physical one (from
    /// rectified frames, or from frames as taken given their calibration).
    pub fn push(&mut self, mut increment: VectorField) -> Result<VectorField> {
        let units = self.units.check(&increment)?;
        let cumulative = match &units {
            Units::Rectified(m) => self
                .cumulative_fields(&m.to_pixels(&increment))?
                .into_iter()
                .map(|e| m.to_board(e))
                .collect(),
            Units::Pixels => self.cumulative_fields(&increment)?,
            Units::Source => self.source_fields(&increment)?,
        };
        for e in cumulative {
            increment.set_extra(&e.name, &e.units, &e.long_name, e.values);
        }
        Ok(increment)
    }

    /// The cumulative fields after adding the pixel increment `increment`.
    fn cumulative_fields(&mut self, increment: &VectorField) -> Result<Vec<ExtraField>> {
        self.eulerian.add(increment)?;
        self.lagrangian.advance(increment)?;
        let mut out: Vec<ExtraField> = Vec::new();
        let mut eul = self.eulerian.total();
        // Strain of the total, not a rate over the summed time.
        eul.delta_t = None;
        crate::derivatives::compute_with(&mut eul, None, None, self.scheme)?;
        eulerian_fields(&eul, "px", &mut out);
        let mut lag = self.lagrangian.displacement_field()?;
        if self.finite_strain {
            add_finite_strain_with(&mut lag, self.scheme)?;
        }
        lagrangian_fields(lag, "px", &mut out);
        Ok(out)
    }

    /// The cumulative fields, in board units and axes, after adding `increment`, in mm
    /// through the calibration's map (see the module documentation).
    fn source_fields(&mut self, increment: &VectorField) -> Result<Vec<ExtraField>> {
        let map = self.units.source.as_mut().expect("set by units_of");
        let pixels = map.to_pixels(increment);
        let before = self.lagrangian.positions().to_vec();
        self.lagrangian.advance(&pixels)?;
        map.follow(self.lagrangian.positions(), &before);
        // The Eulerian sum of the mm increments at the fixed board points.
        self.eulerian.add(increment)?;
        let mut out: Vec<ExtraField> = Vec::new();
        let mut eul = self.eulerian.total();
        eul.delta_t = None;
        eul.space = map.positions();
        physical_derivatives_with(&mut eul, None, self.scheme)?;
        eulerian_fields(&eul, &map.unit, &mut out);
        // The Lagrangian displacement on the board, on the points' start positions.
        let mut lag = self.lagrangian.displacement_field()?;
        for (k, (w, w0)) in map.now.iter().zip(&map.at).enumerate() {
            lag.u[k] = (w[0] - w0[0]) as f32;
            lag.v[k] = (w[1] - w0[1]) as f32;
        }
        lag.space = map.positions();
        let path: Vec<f32> = map.path.iter().map(|&x| x as f32).collect();
        let long = "length of the material point's path on the board (sum of its steps)";
        lag.set_extra("path_length", &map.unit, long, path);
        if self.finite_strain {
            let grads = board_deformation_gradients(&lag, self.scheme)?;
            set_finite_strain(&mut lag, &grads);
        }
        lagrangian_fields(lag, &map.unit, &mut out);
        for e in out.iter_mut() {
            e.long_name = board_long_name(&e.name, &e.long_name);
        }
        Ok(out)
    }

    pub fn eulerian(&self) -> &Eulerian {
        &self.eulerian
    }

    pub fn lagrangian(&self) -> &Lagrangian {
        &self.lagrangian
    }
}

fn push_field(
    out: &mut Vec<ExtraField>,
    name: &str,
    units: &str,
    long_name: &str,
    values: Vec<f32>,
) {
    out.push(ExtraField {
        name: name.into(),
        units: units.into(),
        long_name: long_name.into(),
        values,
    })
}

/// The Eulerian fields of the series from the total `eul` with its derivative fields.
fn eulerian_fields(eul: &VectorField, length: &str, out: &mut Vec<ExtraField>) {
    push_field(
        out,
        "u_eul",
        length,
        "Eulerian cumulative displacement along x (sum on the fixed grid)",
        eul.u.clone(),
    );
    push_field(
        out,
        "v_eul",
        length,
        "Eulerian cumulative displacement along y (sum on the fixed grid)",
        eul.v.clone(),
    );
    for (from, to) in [
        ("eul_missing", "eul_missing"),
        ("exx", "eul_exx"),
        ("eyy", "eul_eyy"),
        ("exy", "eul_exy"),
        ("omega", "eul_omega"),
    ] {
        let e = eul.extra(from).expect("computed by the caller");
        let long = format!("{} (of the Eulerian cumulative displacement)", e.long_name);
        let long = long.replace(" per image pair", "");
        push_field(
            out,
            to,
            &e.units.replace("1/pair", "1"),
            &long,
            e.values.clone(),
        );
    }
}

/// The Lagrangian fields of the series from the cumulative displacement `lag` on the start
/// grid and its extras (path length, tracked pairs, finite strain).
fn lagrangian_fields(lag: VectorField, length: &str, out: &mut Vec<ExtraField>) {
    // Points not followed to the end have no current displacement to show.
    let stopped: Vec<bool> = lag.status.iter().map(|s| *s != Status::Valid).collect();
    let masked = |v: &[f32]| -> Vec<f32> {
        v.iter()
            .zip(&stopped)
            .map(|(&x, &s)| if s { f32::NAN } else { x })
            .collect()
    };
    push_field(
        out,
        "u_lag",
        length,
        "Lagrangian cumulative displacement along x of the material point that started here",
        masked(&lag.u),
    );
    push_field(
        out,
        "v_lag",
        length,
        "Lagrangian cumulative displacement along y of the material point that started here",
        masked(&lag.v),
    );
    out.extend(lag.extra);
}

/// Writes a NetCDF series (dims t, y, x) with one frame per increment: the increment's own
/// variables and extras, then [`EULERIAN_NAMES`], [`LAGRANGIAN_NAMES`] and, if asked,
/// [`super::strain::NAMES`], all cumulative up to and including that pair. `times` has one
/// entry per increment; an increment that is an error ends the series with that error and
/// nothing is written (see [`missing_increment`] to go on past a lost pair).
pub fn write_cumulative_series<I>(
    path: &Path,
    increments: I,
    times: &[f64],
    options: &SeriesOptions,
) -> Result<SeriesReport>
where
    I: IntoIterator<Item = Result<VectorField>>,
{
    let mut iter = increments.into_iter();
    let count_error = |got: &str| {
        Error::Mismatch(format!(
            "{}: {} times but {got} increments",
            path.display(),
            times.len()
        ))
    };
    let first = iter.next().ok_or_else(|| count_error("no"))??;
    let mut state = Cumulative::new(&first.grid, options);
    let mut template = Some(state.push(first)?);
    let header = template.clone().expect("just set");
    let last = times.len().saturating_sub(1);
    write_series_with(path, &header, times, &options.time_units, |i| {
        let frame = match template.take() {
            Some(t) => t,
            None => {
                let inc = iter
                    .next()
                    .ok_or_else(|| count_error(&format!("only {i}")))??;
                state.push(inc)?
            }
        };
        if i == last && iter.next().is_some() {
            return Err(count_error("more"));
        }
        Ok(frame)
    })?;
    let lag = state.lagrangian.displacement_field()?;
    Ok(SeriesReport {
        frames: times.len(),
        eulerian_incomplete: state.eulerian.missing().iter().filter(|&&m| m > 0).count(),
        lagrangian_stopped: lag.status.iter().filter(|s| **s != Status::Valid).count(),
    })
}
