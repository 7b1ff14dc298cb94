//! A series file (time dimension) of incremental fields with their Eulerian and Lagrangian
//! cumulative displacement and finite strain, built while the increments stream past: only
//! the current increment and the running sums are in memory, whatever the number of pairs.
//!
//! Increments in physical units are accepted when they come from rectified frames: their
//! positions map to the pixel grid by a uniform scale s and a y flip (X = X0 + s·x,
//! Y = Y0 − s·y). They are accumulated in pixels (u/s, −v/s) and the cumulative fields are
//! turned back to the board's axes: lengths ×s with v flipped, and under the reflection
//! y → −y the quantities odd in y change sign (see `units`).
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
use super::units::{board_long_name, IncrementUnits, Units};
use crate::calibration::physical::physical_derivatives_with;
use crate::calibration::Calibration;
use crate::correlate::multipass::{self, MultipassSettings};
use crate::correlate::points::measure_at_points;
use crate::correlate::{CorrelationSettings, Engine};
use crate::derivatives::Scheme;
use crate::error::{Error, Result};
use crate::field::{ExtraField, Status, VectorField};
use crate::grid::Grid;
use crate::image::Image;
use crate::output::{write_series_of_pairs, PairRecord};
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
    /// Each step's pair (frames, time of the first) for the file to record; none: `t_a` from
    /// each increment's Δt and no frame names.
    pub pairs: Vec<PairRecord>,
}

impl Default for SeriesOptions {
    fn default() -> Self {
        SeriesOptions {
            interpolation: Interpolation::default(),
            finite_strain: true,
            time_units: "pair".into(),
            derivatives: Scheme::default(),
            calibration: None,
            pairs: Vec::new(),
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
pub const EULERIAN_NAMES: [&str; 11] = [
    "u_eul",
    "v_eul",
    "eul_missing",
    "eul_exx",
    "eul_eyy",
    "eul_exy",
    "eul_omega",
    "eul_gmax",
    "eul_e1",
    "eul_e2",
    "eul_theta_p",
];

/// The derivative of the Eulerian total that series field `name` (after u_eul, v_eul) holds.
fn eulerian_source(name: &str) -> &str {
    name.strip_prefix("eul_")
        .filter(|d| *d != "missing")
        .unwrap_or(name)
}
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
                .cumulative_fields(&m.to_pixels(&increment), &[])?
                .into_iter()
                .map(|e| m.to_board(e))
                .collect(),
            Units::Pixels => self.cumulative_fields(&increment, &[])?,
            Units::Source => self.source_fields(&increment)?,
        };
        for e in cumulative {
            increment.set_extra(&e.name, &e.units, &e.long_name, e.values);
        }
        Ok(increment)
    }

    /// The pair's multi-pass field, pushed with the material points moved by the
    /// displacements measured at their current positions
    /// ([`crate::correlate::points::measure_at_points`]) instead of interpolated between the
    /// vectors: points followed next to a kink of the profile (a vortex's radius) stay on
    /// their paths (docs/sharp-features.md). Pixel frames only; the points must be known
    /// before the pair is correlated, so the pairs of a series go through one at a time.
    pub fn push_pair(
        &mut self,
        engine: &dyn Engine,
        (a, b): (&Image, &Image),
        settings: &MultipassSettings,
        correlation: &CorrelationSettings,
    ) -> Result<VectorField> {
        let (mut increment, _) = multipass::run(engine, a, b, settings, correlation)?;
        // A field correlated from frames is in pixels: a series of rectified or calibrated
        // increments refuses it here.
        self.units.check(&increment)?;
        let measured = measure_at_points(
            engine,
            (a, b),
            &increment,
            self.lagrangian.positions(),
            settings,
            correlation,
        )?;
        for e in self.cumulative_fields(&increment, &measured)? {
            increment.set_extra(&e.name, &e.units, &e.long_name, e.values);
        }
        Ok(increment)
    }

    /// The cumulative fields after adding the pixel increment `increment`, the points moved by
    /// `measured` where it has a displacement ([`Lagrangian::advance_measured`]).
    fn cumulative_fields(
        &mut self,
        increment: &VectorField,
        measured: &[Option<(f64, f64)>],
    ) -> Result<Vec<ExtraField>> {
        self.eulerian.add(increment)?;
        self.lagrangian.advance_measured(increment, measured)?;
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
        let long = "length of the path on the board";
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
        "Eulerian x displacement",
        eul.u.clone(),
    );
    push_field(
        out,
        "v_eul",
        length,
        "Eulerian y displacement",
        eul.v.clone(),
    );
    for (from, to) in EULERIAN_NAMES[2..]
        .iter()
        .map(|to| (eulerian_source(to), *to))
    {
        let e = eul.extra(from).expect("computed by the caller");
        let long = if from == "eul_missing" {
            "increments missing from the Eulerian sum".to_string()
        } else {
            format!("Eulerian {}", e.long_name)
        };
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
        "Lagrangian x displacement",
        masked(&lag.u),
    );
    push_field(
        out,
        "v_lag",
        length,
        "Lagrangian y displacement",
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
    let (units, pairs) = (&options.time_units, &options.pairs);
    write_series_of_pairs(path, &header, times, units, pairs, |i| {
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
