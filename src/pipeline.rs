//! One image pair from frames in memory to a finished field: enhancement, grid, (multi-pass)
//! correlation, post-processing, provenance. `tecpiv piv` runs it once; a batch runs it per pair.

use crate::correlate::multipass::{self, MultipassSettings};
use crate::correlate::{self, CorrelationSettings, Engine};
use crate::enhance::{self, EnhanceSettings};
use crate::error::{Error, Result};
use crate::field::VectorField;
use crate::grid::{Grid, GridSpec};
use crate::image::Image;
use crate::postprocess::{PostReport, PostSettings};
use serde::{Deserialize, Serialize};

/// Everything that decides a pair's result, as plain data: written into each output's
/// provenance as TOML, so that a result says how it was made.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairSettings {
    /// Grid of a single pass (ignored by the correlation when `multipass` is set).
    pub grid: GridSpec,
    pub multipass: Option<MultipassSettings>,
    #[serde(default)]
    pub correlation: CorrelationSettings,
    #[serde(default)]
    pub enhance: EnhanceSettings,
    #[serde(default)]
    pub post: PostSettings,
    /// Time between the two frames of a pair (s), stored with the field.
    pub dt: Option<f64>,
}

impl PairSettings {
    /// Rejects settings that cannot work before any image is read.
    pub fn check(&self) -> Result<()> {
        self.enhance.check()?;
        self.post.check()?;
        if let Some(m) = &self.multipass {
            m.check()?;
        }
        if let Some(dt) = self.dt.filter(|dt| !(dt.is_finite() && *dt > 0.0)) {
            return Err(Error::Settings(format!(
                "time between frames {dt} must be a positive number of seconds"
            )));
        }
        Ok(())
    }

    /// Rejects windows larger than the frame `name` of size `width`×`height`.
    pub fn check_frame_size(&self, width: usize, height: usize, name: &str) -> Result<()> {
        let largest = match &self.multipass {
            Some(m) => m
                .passes
                .iter()
                .fold((0, 0), |(x, y), p| (x.max(p.window.0), y.max(p.window.1))),
            None => (self.grid.window_x, self.grid.window_y),
        };
        if largest.0 > width || largest.1 > height {
            return Err(Error::Settings(format!(
                "window {}×{} is larger than the {width}×{height} image {name}",
                largest.0, largest.1
            )));
        }
        Ok(())
    }
}

/// Enhances both frames, correlates and post-processes one pair; the field carries the
/// settings in its provenance (input files are the caller's to name).
pub fn process_pair(
    engine: &dyn Engine,
    (a, b): (&Image, &Image),
    settings: &PairSettings,
) -> Result<(VectorField, PostReport)> {
    let (ea, eb);
    let (a, b) = if settings.enhance.is_identity() {
        (a, b)
    } else {
        ea = enhance::apply(a, &settings.enhance)?;
        eb = enhance::apply(b, &settings.enhance)?;
        (&ea, &eb)
    };
    let mut field = match &settings.multipass {
        Some(m) => multipass::run(engine, a, b, m, &settings.correlation)?.0,
        None => correlate::run(
            engine,
            a,
            b,
            &Grid::new(&settings.grid, a.width, a.height)?,
            &settings.correlation,
        )?,
    };
    let report = settings.post.apply(&mut field)?;
    field.delta_t = settings.dt;
    field.provenance.settings = toml::to_string(settings).unwrap_or_default();
    Ok((field, report))
}
