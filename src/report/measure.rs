//! The runs the sections share: a rendered pair, a single pass or the default multi-pass on
//! it, and its error against the exact field.

use crate::accuracy::{compare, one_window_border, ErrorStats};
use crate::correlate::multipass::{self, MultipassSettings, Predictors};
use crate::correlate::{self, CorrelationSettings, Engine};
use crate::error::Result;
use crate::field::VectorField;
use crate::grid::{Grid, GridSpec};
use crate::image::Image;
use crate::synth::{exact_field, try_render_pair, Flow, ParticleSettings};
use std::time::Instant;

/// `f()` and the seconds it took.
pub fn timed<R>(f: impl FnOnce() -> R) -> (R, f64) {
    let start = Instant::now();
    let r = f();
    (r, start.elapsed().as_secs_f64())
}

/// A pair of `w × h` with the paper's particles at `density`.
pub fn pair(w: usize, h: usize, density: f64, flow: &Flow, seed: u64) -> Result<(Image, Image)> {
    let settings = ParticleSettings {
        density,
        ..ParticleSettings::default()
    };
    try_render_pair(w, h, &settings, flow, seed)
}

/// The paper's Rankine vortex scaled to `n × n`: centre in the middle, radius n·1024/4000,
/// 5 px at the radius.
pub fn rankine(n: usize) -> Flow {
    Flow::rankine(
        (n as f64 / 2.0, n as f64 / 2.0),
        n as f64 * 1024.0 / 4000.0,
        5.0,
    )
}

/// One pass as `tecpiv piv` runs it by default (a second, offset pass where the first
/// estimate exceeds a tenth of the window).
pub fn single(
    engine: &dyn Engine,
    (a, b): (&Image, &Image),
    window: usize,
    step: usize,
) -> Result<VectorField> {
    let grid = Grid::new(&GridSpec::square(window, step), a.width, a.height)?;
    let settings = CorrelationSettings {
        window_offset_where_large: true,
        ..CorrelationSettings::default()
    };
    correlate::run(engine, a, b, &grid, &settings)
}

/// `tecpiv piv --passes W1,W2,… --overlap P` with its defaults.
pub fn multi(
    engine: &dyn Engine,
    (a, b): (&Image, &Image),
    windows: &[usize],
    overlap: f64,
) -> Result<VectorField> {
    let s = MultipassSettings::from_windows(windows, overlap, Predictors::Coarse)?;
    Ok(multipass::run(engine, a, b, &s, &CorrelationSettings::default())?.0)
}

/// Error against the flow's exact field, a window's border excluded.
pub fn error(field: &VectorField, flow: &Flow) -> ErrorStats {
    compare(
        field,
        &exact_field(flow, &field.grid),
        one_window_border(field),
    )
}
