//! A series file (time dimension) of incremental fields with their Eulerian and Lagrangian
//! cumulative displacement and finite strain, built while the increments stream past: only
//! the current increment and the running sums are in memory, whatever the number of pairs.

use super::eulerian::Eulerian;
use super::lagrangian::Lagrangian;
use super::sample::Interpolation;
use super::strain::add_finite_strain;
use crate::error::{Error, Result};
use crate::field::{Status, VectorField};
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
}

impl Default for SeriesOptions {
    fn default() -> Self {
        SeriesOptions {
            interpolation: Interpolation::default(),
            finite_strain: true,
            time_units: "pair".into(),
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

/// Running cumulative state: feed increments, read frames of the series.
pub struct Cumulative {
    eulerian: Eulerian,
    lagrangian: Lagrangian,
    finite_strain: bool,
}

impl Cumulative {
    pub fn new(grid: &Grid, options: &SeriesOptions) -> Self {
        Cumulative {
            eulerian: Eulerian::new(*grid),
            lagrangian: Lagrangian::on_grid(grid).with_interpolation(options.interpolation),
            finite_strain: options.finite_strain,
        }
    }

    /// Adds `increment` to both cumulative fields and returns it with their fields added.
    pub fn push(&mut self, mut increment: VectorField) -> Result<VectorField> {
        self.eulerian.add(&increment)?;
        self.lagrangian.advance(&increment)?;
        let mut eul = self.eulerian.total();
        // Strain of the total, not a rate over the summed time.
        eul.delta_t = None;
        crate::derivatives::compute(&mut eul, None, None)?;
        increment.set_extra(
            "u_eul",
            "px",
            "Eulerian cumulative displacement along x (sum on the fixed grid)",
            eul.u.clone(),
        );
        increment.set_extra(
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
            increment.set_extra(to, &e.units.replace("1/pair", "1"), &long, e.values.clone());
        }
        let mut lag = self.lagrangian.displacement_field()?;
        if self.finite_strain {
            add_finite_strain(&mut lag)?;
        }
        // Points not followed to the end have no current displacement to show.
        let stopped: Vec<bool> = lag.status.iter().map(|s| *s != Status::Valid).collect();
        let masked = |v: &[f32]| -> Vec<f32> {
            v.iter()
                .zip(&stopped)
                .map(|(&x, &s)| if s { f32::NAN } else { x })
                .collect()
        };
        increment.set_extra(
            "u_lag",
            "px",
            "Lagrangian cumulative displacement along x of the material point that started here",
            masked(&lag.u),
        );
        increment.set_extra(
            "v_lag",
            "px",
            "Lagrangian cumulative displacement along y of the material point that started here",
            masked(&lag.v),
        );
        for e in lag.extra {
            increment.set_extra(&e.name, &e.units, &e.long_name, e.values);
        }
        Ok(increment)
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
