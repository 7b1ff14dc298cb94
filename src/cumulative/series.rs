//! A series file (time dimension) of incremental fields with their Eulerian and Lagrangian
//! cumulative displacement and finite strain, built while the increments stream past: only
//! the current increment and the running sums are in memory, whatever the number of pairs.
//!
//! Increments in physical units are accepted when they come from rectified frames: their
//! positions map to the pixel grid by a uniform scale s and a y flip (X = X0 + s·x,
//! Y = Y0 − s·y). They are accumulated in pixels (u/s, −v/s) and the cumulative fields are
//! turned back to the board's axes: lengths ×s with v flipped, and under the reflection
//! y → −y the quantities odd in y change sign (`ODD_IN_Y`).

use super::eulerian::Eulerian;
use super::lagrangian::Lagrangian;
use super::sample::Interpolation;
use super::strain::add_finite_strain_with;
use crate::derivatives::Scheme;
use crate::error::{Error, Result};
use crate::field::{ExtraField, Space, Status, VectorField};
use crate::grid::Grid;
use crate::output::write_series_with;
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
}

impl Default for SeriesOptions {
    fn default() -> Self {
        SeriesOptions {
            interpolation: Interpolation::default(),
            finite_strain: true,
            time_units: "pair".into(),
            derivatives: Scheme::default(),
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
                 grid (frames not rectified): cumulative sums need rectified frames",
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
        let along_y = |long: &str| long.replace("along y", "along board y (up)");
        match e.name.as_str() {
            "u_eul" | "u_lag" | "path_length" => {
                e.values.iter_mut().for_each(|x| *x *= s);
                e.units = self.unit.clone();
            }
            "v_eul" | "v_lag" => {
                e.values.iter_mut().for_each(|x| *x *= -s);
                e.units = self.unit.clone();
                e.long_name = along_y(&e.long_name);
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
                e.long_name = e
                    .long_name
                    .replace("(clockwise on the image)", "(counterclockwise)")
                    .replace(
                        "in image axes (y down): positive is clockwise as seen on the image",
                        "in board axes (y up): positive is counterclockwise",
                    );
            }
            _ => {}
        }
        if matches!(
            e.name.as_str(),
            "rotation" | "s1_azimuth" | "s1_azimuth_ref"
        ) {
            e.long_name = e
                .long_name
                .replace("from +x towards +y", "from board +x towards board +y (up)");
        }
        e
    }
}

/// Running cumulative state: feed increments, read frames of the series.
pub struct Cumulative {
    eulerian: Eulerian,
    lagrangian: Lagrangian,
    finite_strain: bool,
    scheme: Scheme,
    /// Board map of physical increments, fixed by the first one.
    map: Option<Option<LinearMap>>,
}

impl Cumulative {
    pub fn new(grid: &Grid, options: &SeriesOptions) -> Self {
        Cumulative {
            eulerian: Eulerian::new(*grid),
            lagrangian: Lagrangian::on_grid(grid).with_interpolation(options.interpolation),
            finite_strain: options.finite_strain,
            scheme: options.derivatives,
            map: None,
        }
    }

    /// Adds `increment` to both cumulative fields and returns it with their fields added:
    /// in pixels for a pixel increment, in board units and axes for a rectified physical one.
    pub fn push(&mut self, mut increment: VectorField) -> Result<VectorField> {
        let map = LinearMap::of(&increment)?;
        match &self.map {
            None => self.map = Some(map.clone()),
            Some(first) if *first != map => {
                let unit = |m: &Option<LinearMap>| {
                    m.as_ref().map_or("pixels".to_string(), |m| {
                        format!("{} at {} {0}/px", m.unit, m.s)
                    })
                };
                return Err(Error::Mismatch(format!(
                    "an increment is in {} but the first one was in {}",
                    unit(&map),
                    unit(first)
                )));
            }
            Some(_) => {}
        }
        let cumulative = match &map {
            Some(m) => self
                .cumulative_fields(&m.to_pixels(&increment))?
                .into_iter()
                .map(|e| m.to_board(e))
                .collect(),
            None => self.cumulative_fields(&increment)?,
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
        let mut add = |name: &str, units: &str, long_name: &str, values: Vec<f32>| {
            out.push(ExtraField {
                name: name.into(),
                units: units.into(),
                long_name: long_name.into(),
                values,
            })
        };
        let mut eul = self.eulerian.total();
        // Strain of the total, not a rate over the summed time.
        eul.delta_t = None;
        crate::derivatives::compute_with(&mut eul, None, None, self.scheme)?;
        add(
            "u_eul",
            "px",
            "Eulerian cumulative displacement along x (sum on the fixed grid)",
            eul.u.clone(),
        );
        add(
            "v_eul",
            "px",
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
            let e = eul.extra(from).expect("computed above");
            let long = format!("{} (of the Eulerian cumulative displacement)", e.long_name);
            let long = long.replace(" per image pair", "");
            add(to, &e.units.replace("1/pair", "1"), &long, e.values.clone());
        }
        let mut lag = self.lagrangian.displacement_field()?;
        if self.finite_strain {
            add_finite_strain_with(&mut lag, self.scheme)?;
        }
        // Points not followed to the end have no current displacement to show.
        let stopped: Vec<bool> = lag.status.iter().map(|s| *s != Status::Valid).collect();
        let masked = |v: &[f32]| -> Vec<f32> {
            v.iter()
                .zip(&stopped)
                .map(|(&x, &s)| if s { f32::NAN } else { x })
                .collect()
        };
        add(
            "u_lag",
            "px",
            "Lagrangian cumulative displacement along x of the material point that started here",
            masked(&lag.u),
        );
        add(
            "v_lag",
            "px",
            "Lagrangian cumulative displacement along y of the material point that started here",
            masked(&lag.v),
        );
        out.extend(lag.extra);
        Ok(out)
    }

    pub fn eulerian(&self) -> &Eulerian {
        &self.eulerian
    }

    pub fn lagrangian(&self) -> &Lagrangian {
        &self.lagrangian
    }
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
