//! The displacement measured at given points (material points followed through a series)
//! instead of interpolated between the vectors of a multi-pass field.
//!
//! Interpolation from grid vectors cannot follow a kink of the profile (a vortex's radius, the
//! edge of a shear zone) closer than about the slope's jump × step / 4, in every pair at the
//! same place, so points tracked there drift however good the vectors are. Here each point
//! gets a window of its own centred on it: frame B is deformed along the last pass's
//! predictor P plus c·φ_p, φ_p a tent centred on the point, and c is corrected by the residual
//! the window measures (divided by the tent's mean over the window) until it settles; the
//! point's displacement is P(p) + c. A window still averages the kink over its width, so the
//! points' windows are smaller than the passes' ([`PointSettings`]).

use super::multipass::{self, Deformation, Frames, MultipassSettings};
use super::{CorrelationSettings, Engine};
use crate::error::{Error, Result};
use crate::field::{Status, VectorField};
use crate::grid::{Grid, GridSpec};
use crate::image::Image;
use crate::kernels_cpu::deform;

/// Corrections of c at most per point.
pub const MAX_ITERATIONS: usize = 6;

/// A point stops being corrected once its correction is below this (px).
pub const TOLERANCE: f64 = 0.002;

/// Peak-search radius (px) of the points' correlations where the passes search the whole
/// plane: their residual is a fraction of a pixel, and a small window's spurious far peak
/// would throw a point off its path for good.
pub const PEAK_RADIUS: usize = 2;

/// How the points are measured. The defaults are the best of those measured on points next
/// to a Rankine vortex's radius (docs/sharp-features.md): the tent of the grid step itself
/// (the point as a plain node) and windows of the final size follow the kink no better than
/// interpolation does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointSettings {
    /// Half-width of the tent φ_p as a multiple of the last pass's step; 0: a uniform shift.
    pub tent: f64,
    /// The points' window as a fraction of the last pass's (at least 8 px).
    pub window: f64,
}

impl Default for PointSettings {
    fn default() -> Self {
        PointSettings {
            tent: 1.5,
            window: 0.5,
        }
    }
}

impl PointSettings {
    pub fn check(&self) -> Result<()> {
        if !(self.tent.is_finite() && self.tent >= 0.0) {
            return Err(Error::Settings(format!(
                "point tent {} must be a multiple of the step ≥ 0",
                self.tent
            )));
        }
        if !(self.window.is_finite() && self.window > 0.0 && self.window <= 1.0) {
            return Err(Error::Settings(format!(
                "point window {} must be a fraction of the last window in (0, 1]",
                self.window
            )));
        }
        Ok(())
    }
}

/// One point's window: where it lies in the frames, and the tent φ_p and predictor P at each
/// of its pixels (row by row).
struct Window {
    origin: (usize, usize),
    tent: Vec<f32>,
    /// Mean of the tent over the window: the part of c the window's residual responds to.
    tent_mean: f64,
    predictor: Vec<(f32, f32)>,
    /// P at the point itself.
    at_point: (f32, f32),
}

/// The displacement at each of `points` (x, y, pixels) of the pair `a`, `b`, measured in
/// windows centred on them after the last pass of `settings`, whose result is `field` (see
/// the module documentation), with the default [`PointSettings`]. None for a point whose
/// window does not fit in the frames or whose correlation fails. Frame B must be the one deformed ([`Deformation::SecondFrame`]).
pub fn measure_at_points(
    engine: &dyn Engine,
    (a, b): (&Image, &Image),
    field: &VectorField,
    points: &[(f64, f64)],
    settings: &MultipassSettings,
    correlation: &CorrelationSettings,
) -> Result<Vec<Option<(f64, f64)>>> {
    measure_at_points_with(
        engine,
        (a, b),
        field,
        points,
        settings,
        correlation,
        &PointSettings::default(),
    )
}

/// [`measure_at_points`] with the given [`PointSettings`].
pub fn measure_at_points_with(
    engine: &dyn Engine,
    (a, b): (&Image, &Image),
    field: &VectorField,
    points: &[(f64, f64)],
    settings: &MultipassSettings,
    correlation: &CorrelationSettings,
    ps: &PointSettings,
) -> Result<Vec<Option<(f64, f64)>>> {
    settings.check()?;
    ps.check()?;
    super::check_pair(a, b, &field.grid)?;
    if settings.deformation != Deformation::SecondFrame {
        return Err(Error::Settings(
            "displacements at points need frame B deformed (deformation \"b\")".into(),
        ));
    }
    if settings.passes.len() < 2 && settings.max_repeats == 0 {
        return Err(Error::Settings(
            "displacements at points need a multi-pass that deforms (two passes or repeats)".into(),
        ));
    }
    let last = settings.passes.last().expect("checked");
    if (field.grid.window_x, field.grid.window_y) != last.window {
        return Err(Error::Mismatch(format!(
            "the field's windows are {}×{}, not the last pass's {}×{}",
            field.grid.window_x, field.grid.window_y, last.window.0, last.window.1
        )));
    }
    let along = multipass::final_deformation(field, settings)?;
    let (w, h) = (a.width, a.height);
    let params = multipass::deform_params(&along, w, h, 1.0, settings.interpolation);
    let frames = Frames::new(engine, a, b, settings)?;
    let (_, samples_b) = frames.samples();
    let size = |full: usize| ((ps.window * full as f64).round() as usize).clamp(8.min(full), full);
    let (wx, wy) = (size(last.window.0), size(last.window.1));
    let half = if ps.tent > 0.0 {
        (ps.tent * last.step.0 as f64, ps.tent * last.step.1 as f64)
    } else {
        (f64::INFINITY, f64::INFINITY)
    };
    let windows: Vec<Option<Window>> = points
        .iter()
        .map(|&p| window_at(p, (wx, wy), half, (w, h), &params, &along))
        .collect();
    let live: Vec<usize> = (0..points.len())
        .filter(|&k| windows[k].is_some())
        .collect();
    let mut out = vec![None; points.len()];
    if live.is_empty() {
        return Ok(out);
    }
    // All points' windows side by side in one strip of frames, correlated in one call.
    let n = live.len();
    let grid = Grid::new(&GridSpec::new((wx, wy), (wx, wy)), n * wx, wy)?;
    let mut strip_a = vec![0.0f32; n * wx * wy];
    for (t, win) in live
        .iter()
        .map(|&k| windows[k].as_ref().expect("live"))
        .enumerate()
    {
        for j in 0..wy {
            let row = (win.origin.1 + j) * w + win.origin.0;
            strip_a[j * n * wx + t * wx..][..wx].copy_from_slice(&a.data[row..][..wx]);
        }
    }
    let strip_a = Image::from_vec(n * wx, wy, strip_a)?;
    let mut refine = multipass::refinement_settings(settings, correlation);
    if refine.max_shift == 0 {
        refine.max_shift = PEAK_RADIUS;
    }
    let mut c = vec![(0.0f64, 0.0f64); n];
    let mut settled = vec![false; n];
    let mut failed = vec![false; n];
    for _ in 0..MAX_ITERATIONS {
        let mut strip_b = vec![0.0f32; n * wx * wy];
        for (t, win) in live
            .iter()
            .map(|&k| windows[k].as_ref().expect("live"))
            .enumerate()
        {
            let (cu, cv) = (c[t].0 as f32, c[t].1 as f32);
            for j in 0..wy {
                let y = (win.origin.1 + j) as f32;
                for i in 0..wx {
                    let x = (win.origin.0 + i) as f32;
                    let q = j * wx + i;
                    let (pu, pv) = win.predictor[q];
                    let f = win.tent[q];
                    let (u, v) = (pu + cu * f, pv + cv * f);
                    strip_b[j * n * wx + t * wx + i] =
                        deform::sample(&params, samples_b, x + u, y + v);
                }
            }
        }
        let strip_b = Image::from_vec(n * wx, wy, strip_b)?;
        let residual = engine.correlate(&strip_a, &strip_b, &grid, &refine)?;
        for t in 0..n {
            if settled[t] || failed[t] {
                continue;
            }
            let (ru, rv) = (residual.u[t] as f64, residual.v[t] as f64);
            if residual.status[t] != Status::Valid || !(ru.is_finite() && rv.is_finite()) {
                failed[t] = true;
                continue;
            }
            let m = windows[live[t]].as_ref().expect("live").tent_mean;
            let (du, dv) = (ru / m, rv / m);
            c[t].0 += du;
            c[t].1 += dv;
            settled[t] = du.hypot(dv) < TOLERANCE;
        }
        if (0..n).all(|t| settled[t] || failed[t]) {
            break;
        }
    }
    for (t, &k) in live.iter().enumerate().filter(|&(t, _)| !failed[t]) {
        let win = windows[k].as_ref().expect("live");
        out[k] = Some((
            win.at_point.0 as f64 + c[t].0,
            win.at_point.1 as f64 + c[t].1,
        ));
    }
    Ok(out)
}

/// The window of size `(wx, wy)` centred on `p` (to the nearest pixel) in a `size` frame, with
/// the tent of half-widths `half` centred on `p` and the predictor `along` (kernel `params`)
/// at its pixels; none if it does not fit in the frame.
fn window_at(
    p: (f64, f64),
    (wx, wy): (usize, usize),
    half: (f64, f64),
    (w, h): (usize, usize),
    params: &deform::DeformParams,
    along: &VectorField,
) -> Option<Window> {
    let origin = |c: f64, size: usize, frame: usize| {
        let o = (c - (size as f64 - 1.0) / 2.0).round();
        (c.is_finite() && o >= 0.0 && o as usize + size <= frame).then_some(o as usize)
    };
    let origin = (origin(p.0, wx, w)?, origin(p.1, wy, h)?);
    let hat = |d: f64, half: f64| (1.0 - d.abs() / half).max(0.0);
    let mut tent = Vec::with_capacity(wx * wy);
    let mut predictor = Vec::with_capacity(wx * wy);
    for j in 0..wy {
        let y = (origin.1 + j) as f64;
        for i in 0..wx {
            let x = (origin.0 + i) as f64;
            tent.push((hat(x - p.0, half.0) * hat(y - p.1, half.1)) as f32);
            predictor.push(deform::predictor_at(
                params, &along.u, &along.v, x as f32, y as f32,
            ));
        }
    }
    let tent_mean = tent.iter().map(|&f| f as f64).sum::<f64>() / tent.len() as f64;
    let at_point = deform::predictor_at(params, &along.u, &along.v, p.0 as f32, p.1 as f32);
    Some(Window {
        origin,
        tent,
        tent_mean,
        predictor,
        at_point,
    })
}
