//! The series file of a batch, made afterwards from the per-pair files in time order, one at
//! a time: either the increments alone (dims t, y, x) or, through [`crate::cumulative`], with
//! their Eulerian and Lagrangian cumulative displacement and finite strain. A pair without a
//! usable file enters as "no correlation" everywhere, so the cumulative fields count it as
//! missing instead of taking it for zero motion; lost pairs that the batch stepped over with a
//! [`super::bridge`] pair are replaced by it, one time step for the run they span. Calibrated
//! pairs (mm) are accumulated in pixels and written back in mm: from rectified frames by their
//! scale, from frames as taken through the project's calibration (see [`crate::cumulative`]).

use super::bridge::{self, Bridge};
use super::masks::Follower;
use super::store::Store;
use crate::cumulative::{
    missing_increment, write_cumulative_series, IncrementUnits, SeriesOptions, SeriesReport,
};
use crate::error::{Error, Result};
use crate::field::VectorField;
use crate::output::{read_field, write_series_of_pairs, PairRecord};
use crate::project::{FollowRegion, Pair, Project};
use crate::roi::apply_mask;
use std::path::PathBuf;

/// What building the series found.
#[derive(Clone, Debug, PartialEq)]
pub struct CumulateReport {
    pub path: PathBuf,
    /// Time steps written (pairs of the series).
    pub frames: usize,
    /// Pairs without a usable per-pair file, and why.
    pub missing: Vec<(Pair, String)>,
    /// Pairs over bad frames used in place of the lost pairs they span.
    pub bridged: Vec<Pair>,
    /// Counts of the cumulative fields, when they were computed.
    pub cumulative: Option<SeriesReport>,
    /// The followed region of interest at the last frame, when the project has one.
    pub region: Option<FollowRegion>,
}

/// A stand-in for a lost pair with the variables of `like` (all missing), so that every time
/// step of the series has the same variables.
fn stand_in(like: &VectorField) -> VectorField {
    let mut f = missing_increment(&like.grid);
    for e in &like.extra {
        f.set_extra(&e.name, &e.units, &e.long_name, vec![f32::NAN; like.len()]);
    }
    f.delta_t = like.delta_t;
    f.space = like.space.clone();
    f
}

/// Writes `DIR/series.nc` from the per-pair files of every pair of `project`.
pub fn cumulate(project: &Project) -> Result<CumulateReport> {
    let store = Store::new(project);
    let pairs = project.pairs();
    let path = store.series_path();
    let mut missing: Vec<(Pair, String)> = Vec::new();
    let first = pairs.iter().find_map(|&p| {
        let f = store.pair_path(p);
        f.is_file().then(|| read_field(&f).ok()).flatten()
    });
    let Some(like) = first else {
        return Err(Error::Settings(format!(
            "{}: no per-pair result to make a series from in {}; run the batch first",
            project.path.display(),
            store.pairs_dir().display()
        )));
    };
    // The time steps: the pairs, with a bridge in place of the lost pairs it spans.
    let bridges: Vec<Bridge> = bridge::candidates(&pairs, |k| !store.is_finished(pairs[k]))
        .into_iter()
        .filter(|b| store.is_finished(b.pair))
        .collect();
    let mut bridged = Vec::new();
    let mut steps = Vec::new();
    let mut k = 0;
    while k < pairs.len() {
        match bridges.iter().find(|b| b.spans.start == k) {
            Some(b) => {
                bridged.push(b.pair);
                steps.push(b.pair);
                k = b.spans.end;
            }
            None => {
                steps.push(pairs[k]);
                k += 1;
            }
        }
    }
    let pairs = steps;
    let (scale, units) = match project.dt {
        Some(dt) => (dt, "s"),
        None => (1.0, "frame"),
    };
    let times: Vec<f64> = pairs.iter().map(|p| p.b as f64 * scale).collect();
    // Each step's frames and the time of its first, for figures to name the pair.
    let records: Vec<PairRecord> = pairs
        .iter()
        .map(|p| PairRecord {
            frames: [p.a, p.b].map(|i| project.frames[i].display().to_string()),
            t_a: p.a as f64 * scale,
        })
        .collect();
    // Fields from frames correlated as taken go back to pixels through the map.
    let calibration = match &project.settings.calibration {
        Some(using) if !using.rectify => Some(crate::calibration::load(&using.file)?),
        _ => None,
    };
    let mut follower = project.roi.as_ref().map(Follower::new).transpose()?;
    // The region moves on the pixel grid, with calibrated increments taken back to pixels.
    let mut pixel_units = IncrementUnits::new(calibration.clone());
    let increments = pairs.iter().map(|&p| {
        let f = store.pair_path(p);
        let read = if store.is_finished(p) {
            read_field(&f).map_err(|e| e.to_string())
        } else {
            Err(format!("{} is missing", f.display()))
        };
        let mut field = match read {
            Ok(field) => field,
            Err(reason) => {
                missing.push((p, reason));
                stand_in(&like)
            }
        };
        if let Some(f) = follower.as_mut() {
            let outside = f.step(&*pixel_units.to_pixels(&field)?)?;
            apply_mask(&mut field, &outside)?;
        }
        Ok(field)
    });
    let cumulative = if project.output.cumulative {
        let options = SeriesOptions {
            time_units: units.into(),
            derivatives: project
                .settings
                .post
                .derivatives
                .map(|d| d.scheme)
                .unwrap_or_default(),
            calibration,
            pairs: records,
            ..SeriesOptions::default()
        };
        Some(write_cumulative_series(
            &path, increments, &times, &options,
        )?)
    } else {
        let mut increments = increments;
        write_series_of_pairs(&path, &like, &times, units, &records, |_| {
            increments.next().expect("one increment per time")
        })?;
        drop(increments);
        None
    };
    let region = follower.as_ref().map(Follower::region).transpose()?;
    Ok(CumulateReport {
        path,
        frames: pairs.len(),
        missing,
        bridged,
        cumulative,
        region,
    })
}
