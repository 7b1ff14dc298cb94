//! Multi-pass correlation with window deformation (Scarano 2002; as in PIVlab and OpenPIV's
//! windef): each pass is predicted by the previous one — validated by the normalised median
//! test, filled, optionally smoothed, interpolated to every pixel — and correlates frames
//! resampled along that predictor, so that only a small residual is left to measure. The last
//! pass is repeated until the mean change falls below a tolerance.

use super::{CorrelationSettings, Engine};
use crate::error::{Error, Result};
use crate::field::{Status, VectorField};
use crate::grid::{Grid, GridSpec, Roi};
use crate::image::Image;
use crate::kernels_cpu::deform::{self, DeformParams};
use crate::replace::{replace, Replacement};
use crate::validate::{validate, Filter, ValidationSettings};
use serde::{Deserialize, Serialize};

/// Window size and step of one pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Pass {
    pub window: (usize, usize),
    pub step: (usize, usize),
}

/// Which frames are resampled along the predictor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Deformation {
    /// No resampling: frame B's windows are shifted by the rounded predictor (window offset).
    None,
    /// Frame B resampled at x + d (as PIVlab).
    #[value(name = "b")]
    #[serde(rename = "b")]
    SecondFrame,
    /// Frame A at x − d/2 and frame B at x + d/2: the estimate is centred on the window
    /// (second-order accurate in time).
    Symmetric,
}

/// How deformed frames are sampled between pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Interpolation {
    Bilinear,
    /// Keys' cubic convolution (a = −½).
    Bicubic,
    /// Cubic B-spline on prefiltered coefficients (interpolating).
    Bspline,
}

impl Interpolation {
    fn code(self) -> u32 {
        match self {
            Interpolation::Bilinear => deform::INTERP_BILINEAR,
            Interpolation::Bicubic => deform::INTERP_BICUBIC,
            Interpolation::Bspline => deform::INTERP_BSPLINE,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MultipassSettings {
    pub passes: Vec<Pass>,
    pub deformation: Deformation,
    pub interpolation: Interpolation,
    /// Extra repetitions of the last pass at most.
    pub max_repeats: usize,
    /// Stop repeating when the mean change of the valid vectors is below this (px).
    pub tolerance: f64,
    /// Validation of each predictor (default: the normalised median test).
    pub predictor_validation: ValidationSettings,
    /// Smooth each predictor by penalised least squares (automatic parameter).
    pub smooth_predictor: bool,
    /// Peak-search radius (px) in the refinement passes; 0 searches the whole plane.
    pub refine_max_shift: usize,
    pub roi: Option<Roi>,
}

impl Default for MultipassSettings {
    fn default() -> Self {
        MultipassSettings {
            passes: vec![],
            deformation: Deformation::Symmetric,
            interpolation: Interpolation::Bspline,
            max_repeats: 2,
            tolerance: 0.025,
            predictor_validation: ValidationSettings {
                filters: vec![Filter::median_default()],
            },
            smooth_predictor: false,
            refine_max_shift: 0,
            roi: None,
        }
    }
}

impl MultipassSettings {
    /// Passes with the given window sizes, each with a step of `window · (1 − overlap)`.
    pub fn from_windows(windows: &[usize], overlap_percent: f64) -> Result<Self> {
        let passes = windows
            .iter()
            .map(|&w| {
                let s = GridSpec::step_from_overlap(w, overlap_percent)?;
                Ok(Pass {
                    window: (w, w),
                    step: (s, s),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(MultipassSettings {
            passes,
            ..MultipassSettings::default()
        })
    }

    pub fn check(&self) -> Result<()> {
        if self.passes.is_empty() {
            return Err(Error::Settings("multi-pass needs at least one pass".into()));
        }
        if self.tolerance.is_nan() || self.tolerance < 0.0 {
            return Err(Error::Settings(format!(
                "repeat tolerance {} must be ≥ 0",
                self.tolerance
            )));
        }
        self.predictor_validation.check()
    }
}

/// What each pass did.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PassReport {
    pub window: (usize, usize),
    pub step: (usize, usize),
    pub vectors: usize,
    pub valid: usize,
    /// Mean change (px) of the valid vectors against the previous repetition of this pass.
    pub mean_change: Option<f64>,
}

/// Runs every pass; returns the final field (raw: its statuses are those of the last
/// correlation) and a report per pass and repetition.
pub fn run(
    engine: &dyn Engine,
    a: &Image,
    b: &Image,
    settings: &MultipassSettings,
    correlation: &CorrelationSettings,
) -> Result<(VectorField, Vec<PassReport>)> {
    settings.check()?;
    super::check_pair_sizes(a, b)?;
    let frames = Frames::new(a, b, settings.interpolation);
    let grid_of = |p: &Pass| {
        Grid::new(
            &GridSpec {
                window_x: p.window.0,
                window_y: p.window.1,
                step_x: p.step.0,
                step_y: p.step.1,
                roi: settings.roi,
            },
            a.width,
            a.height,
        )
    };
    let first = &settings.passes[0];
    let mut field = engine.correlate(a, b, &grid_of(first)?, correlation)?;
    let mut reports = vec![report(first, &field, None)];
    let refine = CorrelationSettings {
        max_shift: settings.refine_max_shift,
        window_offset: false,
        ..*correlation
    };
    let last = settings.passes.len() - 1;
    for (i, pass) in settings.passes.iter().enumerate().skip(1) {
        let predictor = predictor(&field, settings)?;
        field = refine_pass(
            engine,
            &frames,
            &predictor,
            &grid_of(pass)?,
            settings,
            &refine,
        )?;
        reports.push(report(pass, &field, None));
        if i == last {
            break;
        }
    }
    // Repeat the last pass (a single-pass run too: its repeats are a window-offset/deformation
    // refinement of its own result) until it settles.
    let last_pass = &settings.passes[last];
    for _ in 0..settings.max_repeats {
        if settings.passes.len() == 1 && settings.max_repeats == 0 {
            break;
        }
        let predictor = predictor(&field, settings)?;
        let next = refine_pass(engine, &frames, &predictor, &field.grid, settings, &refine)?;
        let change = mean_change(&field, &next);
        field = next;
        reports.push(report(last_pass, &field, Some(change)));
        if change < settings.tolerance {
            break;
        }
    }
    if settings.deformation == Deformation::Symmetric {
        to_frame_a(&mut field, settings)?;
    }
    Ok((field, reports))
}

/// Symmetric deformation measures, at each vector position x, the displacement of the particle
/// that is at x halfway between the frames: d_m(x) = d(x − d_m(x)/2). The convention (DESIGN
/// §2) is the displacement of the particle at x in frame A, d(x) = d_m(x + d(x)/2); the two
/// differ by about (d·∇)d / 2 — 0.05 px at the edge of a 5-px Rankine core of radius 256.
/// Each vector is moved by that difference of the filled field, found by fixed-point
/// iteration, so that its own measurement (and status) is kept.
fn to_frame_a(field: &mut VectorField, settings: &MultipassSettings) -> Result<()> {
    let smooth = predictor(field, settings)?;
    let g = field.grid;
    let p = deform_params(
        &smooth,
        g.image_width,
        g.image_height,
        1.0,
        settings.interpolation,
    );
    for k in 0..field.len() {
        if !(field.u[k].is_finite() && field.v[k].is_finite()) {
            continue;
        }
        let (x, y) = (g.x(k % g.nx) as f32, g.y(k / g.nx) as f32);
        let (mut du, mut dv) = (smooth.u[k], smooth.v[k]);
        for _ in 0..4 {
            (du, dv) = deform::predictor_at(&p, &smooth.u, &smooth.v, x + du / 2.0, y + dv / 2.0);
        }
        field.u[k] += du - smooth.u[k];
        field.v[k] += dv - smooth.v[k];
    }
    Ok(())
}

fn report(pass: &Pass, field: &VectorField, mean_change: Option<f64>) -> PassReport {
    PassReport {
        window: pass.window,
        step: pass.step,
        vectors: field.len(),
        valid: field.valid_count(),
        mean_change,
    }
}

/// Both frames, as pixels and, for B-spline sampling, as coefficients (computed once).
struct Frames<'a> {
    a: &'a Image,
    b: &'a Image,
    coeffs: Option<(Vec<f32>, Vec<f32>)>,
    interpolation: Interpolation,
}

impl<'a> Frames<'a> {
    fn new(a: &'a Image, b: &'a Image, interpolation: Interpolation) -> Self {
        let coeffs = (interpolation == Interpolation::Bspline).then(|| {
            rayon::join(
                || deform::bspline_coefficients(&a.data, a.width, a.height),
                || deform::bspline_coefficients(&b.data, b.width, b.height),
            )
        });
        Frames {
            a,
            b,
            coeffs,
            interpolation,
        }
    }

    fn samples(&self) -> (&[f32], &[f32]) {
        match &self.coeffs {
            Some((ca, cb)) => (ca, cb),
            None => (&self.a.data, &self.b.data),
        }
    }
}

/// The field made usable as a predictor: outliers rejected and every hole filled (zero where
/// nothing can be filled), optionally smoothed.
fn predictor(field: &VectorField, settings: &MultipassSettings) -> Result<VectorField> {
    let mut p = field.clone();
    validate(&mut p, &settings.predictor_validation)?;
    if p.valid_count() > 0 && p.valid_count() < p.len() {
        replace(&mut p, &Replacement::Laplacian)?;
    }
    for k in 0..p.len() {
        let usable = (p.status[k] == Status::Valid || p.interpolated[k])
            && p.u[k].is_finite()
            && p.v[k].is_finite();
        if !usable {
            p.u[k] = 0.0;
            p.v[k] = 0.0;
        }
    }
    if settings.smooth_predictor && p.len() > 1 {
        for k in 0..p.len() {
            p.status[k] = Status::Valid;
        }
        crate::smooth::smoothn(&mut p, None)?;
    }
    Ok(p)
}

/// The deformation kernel's parameters for resampling a `width`×`height` frame along
/// `predictor` by `factor` × its displacement.
pub fn deform_params(
    predictor: &VectorField,
    width: usize,
    height: usize,
    factor: f32,
    interp: Interpolation,
) -> DeformParams {
    let g = &predictor.grid;
    DeformParams {
        width: width as u32,
        height: height as u32,
        grid_nx: g.nx as u32,
        grid_ny: g.ny as u32,
        grid_x0: g.x(0) as f32,
        grid_y0: g.y(0) as f32,
        grid_dx: g.step_x as f32,
        grid_dy: g.step_y as f32,
        factor,
        interpolation: interp.code(),
        _pad: [0; 2],
    }
}

/// One refinement pass on `grid`: predictor + the residual measured between deformed frames.
fn refine_pass(
    engine: &dyn Engine,
    frames: &Frames,
    predictor: &VectorField,
    grid: &Grid,
    settings: &MultipassSettings,
    correlation: &CorrelationSettings,
) -> Result<VectorField> {
    let (w, h) = (frames.a.width, frames.a.height);
    let base = deform_params(predictor, w, h, 1.0, frames.interpolation);
    // The predictor at the new vector positions.
    let at_vectors: Vec<(f32, f32)> = (0..grid.len())
        .map(|k| {
            let (ix, iy) = (k % grid.nx, k / grid.nx);
            deform::predictor_at(
                &base,
                &predictor.u,
                &predictor.v,
                grid.x(ix) as f32,
                grid.y(iy) as f32,
            )
        })
        .collect();
    let mut field = match settings.deformation {
        Deformation::None => {
            let offsets = super::offset::clamp_offsets(
                grid,
                at_vectors
                    .iter()
                    .map(|&(u, v)| [u.round() as i32, v.round() as i32]),
            );
            return engine.correlate_shifted(frames.a, frames.b, grid, correlation, &offsets);
        }
        Deformation::SecondFrame => {
            let (_, sb) = frames.samples();
            let b2 = Image::from_vec(w, h, engine.deform(&base, sb, &predictor.u, &predictor.v)?)?;
            engine.correlate(frames.a, &b2, grid, correlation)?
        }
        Deformation::Symmetric => {
            let (sa, sb) = frames.samples();
            let pa = DeformParams {
                factor: -0.5,
                ..base
            };
            let pb = DeformParams {
                factor: 0.5,
                ..base
            };
            let (a2, b2) = rayon::join(
                || engine.deform(&pa, sa, &predictor.u, &predictor.v),
                || engine.deform(&pb, sb, &predictor.u, &predictor.v),
            );
            let (a2, b2) = (Image::from_vec(w, h, a2?)?, Image::from_vec(w, h, b2?)?);
            engine.correlate(&a2, &b2, grid, correlation)?
        }
    };
    for (k, &(pu, pv)) in at_vectors.iter().enumerate() {
        field.u[k] += pu;
        field.v[k] += pv;
    }
    Ok(field)
}

/// Mean length of the change of vectors valid in both fields (∞ when none is).
fn mean_change(before: &VectorField, after: &VectorField) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for k in 0..after.len() {
        if before.status[k] == Status::Valid && after.status[k] == Status::Valid {
            let (du, dv) = (
                (after.u[k] - before.u[k]) as f64,
                (after.v[k] - before.v[k]) as f64,
            );
            sum += (du * du + dv * dv).sqrt();
            n += 1;
        }
    }
    if n == 0 {
        f64::INFINITY
    } else {
        sum / n as f64
    }
}
