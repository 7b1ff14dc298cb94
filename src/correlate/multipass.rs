//! Multi-pass correlation with window deformation (Scarano 2002; as in PIVlab and OpenPIV's
//! windef): each pass is predicted by the previous one — validated by the normalised median
//! test, filled, optionally smoothed, interpolated to every pixel — and correlates frames
//! resampled along that predictor, so that only a small residual is left to measure. The last
//! pass is repeated until the mean change falls below a tolerance.

use super::hart::{self, HartCorrection};
use super::predictor::{self as conditioning, PredictorInterpolation};
use super::{CorrelationSettings, Engine, Job, WindowWeight};
use crate::cumulative::{Interpolation as SampleInterpolation, Sample, Sampler};
use crate::error::{Error, Result};
use crate::field::{Status, VectorField};
use crate::grid::{Grid, GridSpec, Roi};
use crate::image::Image;
use crate::kernels_cpu::deform::{self, DeformParams};
use crate::replace::{replace, Replacement};
use crate::validate::{noise_level, scatter_level, validate, Filter, ValidationSettings};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Window size and step of one pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Pass {
    pub window: (usize, usize),
    pub step: (usize, usize),
}

/// Which frames are resampled along the predictor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Deformation {
    /// No resampling: frame B's windows are shifted by the rounded predictor (window offset).
    None,
    /// Frame B resampled at x + d (as PIVlab).
    #[serde(rename = "b")]
    SecondFrame,
    /// Frame A at x − d/2 and frame B at x + d/2: the estimate is centred on the window
    /// (second-order accurate in time).
    Symmetric,
}

/// The steps of the passes that only predict the next one.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Predictors {
    /// Passes before the last without overlap (step = window) unless given a step, and the
    /// last window run once without overlap before its own grid: each predictor costs a
    /// quarter of a pass at 50 % overlap, and the last pass starts from a predictor of its own
    /// window, so it seldom needs repeating.
    #[default]
    Coarse,
    /// Every pass at the overlap given (as PIVlab and OpenPIV's windef).
    Overlapped,
}

/// The passes to run for windows with optional explicit steps; `step_of` gives the step of a
/// window without one (from the overlap asked for), for every pass under
/// [`Predictors::Overlapped`] and for the last under [`Predictors::Coarse`].
pub fn schedule(
    items: &[(usize, Option<usize>)],
    predictors: Predictors,
    step_of: impl Fn(usize) -> Result<usize>,
) -> Result<Vec<Pass>> {
    let pass = |w: usize, s: usize| Pass {
        window: (w, w),
        step: (s, s),
    };
    let last = items.len().saturating_sub(1);
    let mut passes = Vec::with_capacity(items.len() + 1);
    for (i, &(w, step)) in items.iter().enumerate() {
        let s = match step {
            Some(s) => s,
            None if i < last && predictors == Predictors::Coarse => w,
            None => step_of(w)?,
        };
        let coarse_first = i == last
            && predictors == Predictors::Coarse
            && s < w
            && passes.last() != Some(&pass(w, w));
        if coarse_first {
            passes.push(pass(w, w));
        }
        passes.push(pass(w, s));
    }
    Ok(passes)
}

/// How deformed frames are sampled between pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Interpolation {
    Bilinear,
    /// Keys' cubic convolution (a = −½).
    Bicubic,
    /// Cubic B-spline on prefiltered coefficients (interpolating).
    Bspline,
    /// Quintic B-spline: 36 taps instead of 16, for a smaller sub-pixel bias (which a steady
    /// flow repeats in every pair of a cumulative series).
    Bspline5,
}

impl Interpolation {
    fn code(self) -> u32 {
        match self {
            Interpolation::Bilinear => deform::INTERP_BILINEAR,
            Interpolation::Bicubic => deform::INTERP_BICUBIC,
            Interpolation::Bspline => deform::INTERP_BSPLINE,
            Interpolation::Bspline5 => deform::INTERP_BSPLINE5,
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
    /// Gaussian low-pass of each predictor, σ as a fraction of the window of the pass that
    /// measured it (0: none): damps the ringing of the passes at sharp features
    /// ([`conditioning`]).
    #[serde(default = "default_lowpass")]
    pub predictor_lowpass: f64,
    /// How a predictor is carried onto a finer pass's vectors.
    #[serde(default)]
    pub predictor_interpolation: PredictorInterpolation,
    /// Vectors where the final predictor departs from a plane by more than this (RMS px over
    /// a window, [`conditioning::near_jumps`]) are measured again without deformation, with
    /// frame B's windows offset by the rounded predictor (0: never).
    #[serde(default = "default_jump_threshold")]
    pub jump_threshold: f64,
    /// Correlation-based correction ([`hart`]) of the last pass and its repeats where their
    /// predictor's noise exceeds [`Self::noise_gate`]: each window's plane multiplied by its
    /// overlapping neighbours' before the peak fit.
    #[serde(default)]
    pub hart: HartCorrection,
    /// Noise-adaptive Gaussian low-pass of the predictors measured with the final window, σ
    /// as a fraction of that window (0: none), blended in by the predictor's measured noise
    /// above [`Self::noise_gate`] ([`denoise`]) and kept off its jumps.
    #[serde(default = "default_denoise")]
    pub predictor_denoise: f64,
    /// Scatter (px, [`scatter_level`] of the first predictor measured with the final window)
    /// at or below which the noise methods do nothing, so that a clean field is measured
    /// exactly as without them, and where it does not rise from the coarser window's
    /// ([`gate_opens`]; 0: always on at the final window).
    #[serde(default = "default_noise_gate")]
    pub noise_gate: f64,
    /// Weighting of the refinement passes' windows (Astarita 2007), whose residual is a
    /// fraction of a pixel; the first pass, which measures the whole displacement, is not
    /// weighted (a weighted window biases a displacement towards zero).
    #[serde(default = "default_window_weight")]
    pub window_weight: WindowWeight,
    /// Step (px) of the grid the predictor is resampled onto for the deformation in the
    /// passes at the final window ([`deformation_grid`]; 0: the pass's own grid).
    #[serde(default = "default_deform_predictor_step")]
    pub deform_predictor_step: usize,
}

/// Top-hat windows by default: Gaussian weighting has a quarter to a half less error on
/// curved flows and sharper faults, but its weighted passes take the multi-pass past three
/// single passes (docs/sharp-features.md).
pub const DEFAULT_WINDOW_WEIGHT: WindowWeight = WindowWeight::None;

fn default_window_weight() -> WindowWeight {
    DEFAULT_WINDOW_WEIGHT
}

/// The pass's own grid by default. A 4-px grid removes the chord error at a vortex's radius
/// (2 px changes nothing more, 8 px leaves half), but it moves the shear strain of the
/// 300-pair cumulative series past its 1 % bound, and so does every resampling measured
/// (8 or 4 px, Keys' cubic, limited to each cell's range or monotone: docs/sharp-features.md).
pub const DEFAULT_DEFORM_PREDICTOR_STEP: usize = 0;

fn default_deform_predictor_step() -> usize {
    DEFAULT_DEFORM_PREDICTOR_STEP
}

/// Predictor denoising at one final window by default, behind the noise gate: the best
/// measured under grain-scale decorrelation (docs/noise.md).
pub const DEFAULT_PREDICTOR_DENOISE: f64 = 1.0;

/// The noise gate chosen by measurement (docs/noise.md): above the residual noise of clean
/// particles and texture at the final window (0.005–0.03 px at w = 16 to 32), below that of
/// texture whose grains move on their own (0.1 px and more).
pub const DEFAULT_NOISE_GATE: f64 = 0.05;

fn default_noise_gate() -> f64 {
    DEFAULT_NOISE_GATE
}

fn default_denoise() -> f64 {
    DEFAULT_PREDICTOR_DENOISE
}

/// Residual noise (px, [`noise_level`]) at which the denoised predictor counts half: a clean
/// field's predictors (noise of a few hundredths of a pixel) stay as measured, those of
/// decorrelated texture (a tenth of a pixel and more) are low-passed almost fully.
pub const DENOISE_NOISE_SCALE: f64 = 0.05;

/// In a noisy field, jumps are sought above this many times its residual noise: a field
/// whose vectors scatter by σ departs from a plane over 3 × 3 vectors by about 0.8 σ.
pub const JUMP_NOISE_FACTOR: f64 = 2.5;

/// The jump threshold chosen by measurement (docs/sharp-features.md).
pub const DEFAULT_JUMP_THRESHOLD: f64 = 0.2;

fn default_jump_threshold() -> f64 {
    DEFAULT_JUMP_THRESHOLD
}

/// No predictor low-pass by default: measured, it narrows a fault's overshoot only at the
/// cost of its rise and hides the jumps from [`conditioning::near_jumps`]
/// (docs/sharp-features.md).
pub const DEFAULT_PREDICTOR_LOWPASS: f64 = 0.0;

fn default_lowpass() -> f64 {
    DEFAULT_PREDICTOR_LOWPASS
}

impl Default for MultipassSettings {
    fn default() -> Self {
        MultipassSettings {
            passes: vec![],
            deformation: Deformation::SecondFrame,
            interpolation: Interpolation::Bspline,
            max_repeats: 2,
            tolerance: 0.025,
            predictor_validation: ValidationSettings {
                filters: vec![Filter::median_default()],
            },
            smooth_predictor: false,
            refine_max_shift: 0,
            roi: None,
            predictor_lowpass: DEFAULT_PREDICTOR_LOWPASS,
            predictor_interpolation: PredictorInterpolation::default(),
            jump_threshold: DEFAULT_JUMP_THRESHOLD,
            hart: HartCorrection::default(),
            predictor_denoise: DEFAULT_PREDICTOR_DENOISE,
            noise_gate: DEFAULT_NOISE_GATE,
            window_weight: DEFAULT_WINDOW_WEIGHT,
            deform_predictor_step: DEFAULT_DEFORM_PREDICTOR_STEP,
        }
    }
}

impl MultipassSettings {
    /// Passes with the given window sizes, the [`schedule`] of `predictors` with steps of
    /// `window · (1 − overlap)`.
    pub fn from_windows(
        windows: &[usize],
        overlap_percent: f64,
        predictors: Predictors,
    ) -> Result<Self> {
        let items: Vec<_> = windows.iter().map(|&w| (w, None)).collect();
        let passes = schedule(&items, predictors, |w| {
            GridSpec::step_from_overlap(w, overlap_percent)
        })?;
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
        if !(self.jump_threshold.is_finite() && self.jump_threshold >= 0.0) {
            return Err(Error::Settings(format!(
                "jump threshold {} must be ≥ 0 px",
                self.jump_threshold
            )));
        }
        if !(self.predictor_denoise.is_finite() && self.predictor_denoise >= 0.0) {
            return Err(Error::Settings(format!(
                "predictor denoising {} must be a fraction of the window ≥ 0",
                self.predictor_denoise
            )));
        }
        if !(self.noise_gate.is_finite() && self.noise_gate >= 0.0) {
            return Err(Error::Settings(format!(
                "noise gate {} must be ≥ 0 px",
                self.noise_gate
            )));
        }
        if !(self.predictor_lowpass.is_finite() && self.predictor_lowpass >= 0.0) {
            return Err(Error::Settings(format!(
                "predictor low-pass {} must be a fraction of the window ≥ 0",
                self.predictor_lowpass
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
    /// Mean change (px) this pass made to its predictor: the mean length of the residual
    /// displacement it measured on the valid vectors (none for the first pass).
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
    let first_grid = grid_of(first)?;
    // The prefilter beside the first pass, so that neither waits for the other's last thread.
    let (frames, field) = rayon::join(
        || Frames::new(engine, a, b, settings),
        || engine.correlate(a, b, &first_grid, correlation),
    );
    let (frames, mut field) = (frames?, field?);
    let mut reports = vec![report(first, &field, None)];
    let mut change = None;
    let refine = refinement_settings(settings, correlation);
    let last = settings.passes.len() - 1;
    let mut methods = NoiseMethods::Undecided(None);
    // The filled predictor of the latest field, where the pass that measured it had it already.
    let mut filled_field = None;
    for (i, pass) in settings.passes.iter().enumerate().skip(1) {
        let predictor = predictor_of(&field, filled_field.take(), settings, &mut methods)?;
        let c;
        (field, c, filled_field) = refine_pass(
            engine,
            &frames,
            &predictor,
            &grid_of(pass)?,
            settings,
            &refine,
            if i == last {
                methods
            } else {
                NoiseMethods::Off
            },
        )?;
        change = Some(c);
        reports.push(report(pass, &field, change));
        if i == last {
            break;
        }
    }
    // Repeat the last pass (a single-pass run too: its repeats are a window-offset/deformation
    // refinement of its own result) until the change it makes falls below the tolerance — the
    // first refinement at the last window counts, so a pass that already settled is not redone.
    let last_pass = &settings.passes[last];
    for _ in 0..settings.max_repeats {
        if change.is_some_and(|c| c < settings.tolerance) {
            break;
        }
        let predictor = predictor_of(&field, filled_field.take(), settings, &mut methods)?;
        let c;
        let grid = field.grid;
        (field, c, filled_field) = refine_pass(
            engine, &frames, &predictor, &grid, settings, &refine, methods,
        )?;
        change = Some(c);
        reports.push(report(last_pass, &field, change));
    }
    if settings.deformation == Deformation::Symmetric {
        to_frame_a(&mut field, settings, methods)?;
    }
    Ok((field, reports))
}

/// The correlation settings of the refinement passes: their own peak-search radius and
/// window weighting, no window offset, and the residual's sub-pixel fit where frames are
/// deformed.
pub(super) fn refinement_settings(
    settings: &MultipassSettings,
    correlation: &CorrelationSettings,
) -> CorrelationSettings {
    CorrelationSettings {
        max_shift: settings.refine_max_shift,
        window_offset: false,
        subpixel: if settings.deformation == Deformation::None {
            correlation.subpixel
        } else {
            correlation.subpixel.for_residual()
        },
        window_weight: settings.window_weight,
        ..*correlation
    }
}

/// The predictor a further repeat of the last pass would deform frame B along, made from that
/// pass's result `field`: validated and filled (the noise methods off), on the grid the
/// deformation kernel interpolates bilinearly (the field's own, or the finer
/// [`deformation_grid`]).
pub(super) fn final_deformation(
    field: &VectorField,
    settings: &MultipassSettings,
) -> Result<VectorField> {
    let p = predictor(field, settings, &mut NoiseMethods::Off)?;
    match deformation_grid(&p.grid, settings.deform_predictor_step)? {
        Some(grid) => on_grid(&p, &grid, settings, NoiseMethods::Off),
        None => Ok(p),
    }
}

/// Deformation along a predictor that has smoothed a step into a ramp leaves the particles of
/// each side of a window with a residual that varies across it, and the peak follows the
/// wrong side's part too: the passes overshoot on both flanks. An offset window sees each
/// side's particles move together, and the peak of the side that fills most of the window
/// wins, without overshoot. So vectors at jumps are measured again that way. Returns the filled
/// field ([`filled`]) where no vector was at a jump: the field is unchanged, and so is that.
fn remeasure_jumps(
    engine: &dyn Engine,
    a: &Image,
    b: &Image,
    field: &mut VectorField,
    settings: &MultipassSettings,
    correlation: &CorrelationSettings,
    methods: NoiseMethods,
) -> Result<Option<VectorField>> {
    let unchanged = filled(field, settings)?;
    let p = condition(unchanged.clone(), settings, &mut methods.decided())?;
    let jumps = jumps_of(&p, settings, methods);
    if !jumps.contains(&true) {
        return Ok(Some(unchanged));
    }
    let g = field.grid;
    for ((x0, y0), (x1, y1)) in jump_boxes(&jumps, g.nx, g.ny) {
        let strip = Grid {
            nx: x1 - x0 + 1,
            ny: y1 - y0 + 1,
            origin_x: g.origin_x + x0 * g.step_x,
            origin_y: g.origin_y + y0 * g.step_y,
            ..g
        };
        let at = |k: usize| (y0 + k / strip.nx) * g.nx + x0 + k % strip.nx;
        let offsets = super::offset::clamp_offsets(
            &strip,
            (0..strip.len()).map(|k| [p.u[at(k)].round() as i32, p.v[at(k)].round() as i32]),
        );
        let plain = engine.correlate_shifted(a, b, &strip, correlation, &offsets)?;
        for (j, k) in (0..strip.len())
            .map(|j| (j, at(j)))
            .filter(|&(_, k)| jumps[k])
        {
            field.u[k] = plain.u[j];
            field.v[k] = plain.v[j];
            field.status[k] = plain.status[j];
            field.snr[k] = plain.snr[j];
            field.peak_ratio[k] = plain.peak_ratio[j];
        }
    }
    Ok(None)
}

/// The boxes of grid cells, `((x0, y0), (x1, y1))` inclusive, that cover the flagged vectors
/// of `jumps` (`nx` × `ny`, row-major) for their re-measurement: in each band of rows, the
/// flagged columns grouped into runs whose gaps are at most [`JUMP_BOX_GAP`] columns, each run
/// boxed from its first to its last flagged row. A fault costs a few narrow strips and a ring
/// its arcs, not the grid its bounding box spans; a box correlates its few unflagged cells
/// rather than a call per vector.
fn jump_boxes(jumps: &[bool], nx: usize, ny: usize) -> Vec<((usize, usize), (usize, usize))> {
    const BAND_ROWS: usize = 8;
    let mut boxes = Vec::new();
    for band in (0..ny).step_by(BAND_ROWS) {
        let rows = band..(band + BAND_ROWS).min(ny);
        let flagged_rows = |ix: usize| rows.clone().filter(move |&iy| jumps[iy * nx + ix]);
        let mut run: Option<((usize, usize), (usize, usize))> = None;
        for ix in 0..nx {
            let Some(first) = flagged_rows(ix).next() else {
                continue;
            };
            let last = flagged_rows(ix).next_back().unwrap_or(first);
            run = match run {
                Some(((x0, y0), (x1, y1))) if ix - x1 <= JUMP_BOX_GAP + 1 => {
                    Some(((x0, y0.min(first)), (ix, y1.max(last))))
                }
                done => {
                    boxes.extend(done);
                    Some(((ix, first), (ix, last)))
                }
            };
        }
        boxes.extend(run);
    }
    boxes
}

/// Unflagged columns a box of [`jump_boxes`] may bridge rather than split in two.
const JUMP_BOX_GAP: usize = 2;

/// Symmetric deformation measures, at each vector position x, the displacement of the particle
/// that is at x halfway between the frames: d_m(x) = d(x − d_m(x)/2). The convention (DESIGN
/// §2) is the displacement of the particle at x in frame A, d(x) = d_m(x + d(x)/2); the two
/// differ by about (d·∇)d / 2 — 0.05 px at the edge of a 5-px Rankine core of radius 256.
/// Each vector is moved by that difference of the filled field, found by fixed-point
/// iteration, so that its own measurement (and status) is kept.
fn to_frame_a(
    field: &mut VectorField,
    settings: &MultipassSettings,
    methods: NoiseMethods,
) -> Result<()> {
    let smooth = predictor(field, settings, &mut methods.decided())?;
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

/// Both frames, as pixels and, for B-spline sampling, as coefficients of the frames that are
/// deformed (computed once, and only when some pass will deform).
pub(super) struct Frames<'a> {
    pub(super) a: &'a Image,
    pub(super) b: &'a Image,
    coeffs_a: Option<Vec<f32>>,
    coeffs_b: Option<Vec<f32>>,
    interpolation: Interpolation,
    /// Deformed frames' buffers given back after their pass, for the next pass to deform
    /// into: a fresh frame costs its page faults again on every pass.
    spare: std::sync::Mutex<Vec<Vec<f32>>>,
}

impl<'a> Frames<'a> {
    /// The B-spline coefficients by the engine's prefilter ([`Engine::prefilter`]).
    pub(super) fn new(
        engine: &dyn Engine,
        a: &'a Image,
        b: &'a Image,
        settings: &MultipassSettings,
    ) -> Result<Self> {
        let refines = settings.passes.len() > 1 || settings.max_repeats > 0;
        let degree = match settings.interpolation {
            Interpolation::Bspline => Some(3),
            Interpolation::Bspline5 => Some(5),
            _ => None,
        }
        .filter(|_| refines);
        let coefficients = |img: &Image, deformed: bool| {
            degree
                .filter(|_| deformed)
                .map(|d| engine.prefilter(img, d))
                .transpose()
        };
        let (coeffs_a, coeffs_b) = rayon::join(
            || coefficients(a, settings.deformation == Deformation::Symmetric),
            || coefficients(b, settings.deformation != Deformation::None),
        );
        Ok(Frames {
            a,
            b,
            coeffs_a: coeffs_a?,
            coeffs_b: coeffs_b?,
            interpolation: settings.interpolation,
            spare: Default::default(),
        })
    }

    /// A buffer to deform into: one a previous pass gave back, else a new, empty one.
    fn buffer(&self) -> Vec<f32> {
        self.spare
            .lock()
            .ok()
            .and_then(|mut s| s.pop())
            .unwrap_or_default()
    }

    /// Keeps a deformed frame's buffer for the next pass ([`Frames::buffer`]).
    fn give_back(&self, image: Image) {
        if let Ok(mut s) = self.spare.lock() {
            s.push(image.data);
        }
    }

    pub(super) fn samples(&self) -> (&[f32], &[f32]) {
        (
            self.coeffs_a.as_deref().unwrap_or(&self.a.data),
            self.coeffs_b.as_deref().unwrap_or(&self.b.data),
        )
    }
}

/// Whether the noise methods (correlation-based correction, predictor denoising) run. It is
/// decided once per run, from the scatter ([`scatter_level`]) of the first predictor measured
/// with the final window against that of the coarser window's predictor before it
/// ([`gate_opens`]), and then holds for the final pass and all its repeats: a corrected field
/// is smoother than its texture's noise, and deciding again on it would switch the methods off
/// every other repeat.
#[derive(Clone, Copy, Debug, PartialEq)]
enum NoiseMethods {
    /// Not decided yet; the scatter (px) of the latest coarser predictor, once there is one.
    Undecided(Option<f64>),
    Off,
    /// On, for a final-window predictor of this scatter (px) after a coarser one of that.
    On(f64, Option<f64>),
}

impl NoiseMethods {
    /// As decided, Off while undecided.
    fn decided(self) -> Self {
        match self {
            NoiseMethods::Undecided(_) => NoiseMethods::Off,
            m => m,
        }
    }
}

/// The noise gate's decision for a final-window predictor of scatter `scatter` after a coarser
/// one of scatter `coarser` (px): above the gate, and rising from the coarser window. Noise
/// grows as the window shrinks (a window averages its grains' own motion over its area: about
/// twice the scatter at half the window), while what a smooth flow leaves in the scatter (the
/// curvature the second differences do not cancel: a vortex's kink on a coarse grid) shrinks
/// as the grid refines. So a field whose scatter falls from the coarser window to the final
/// one is read as signal, whatever its level. A gate of 0 is always open.
fn gate_opens(scatter: f64, coarser: Option<f64>, gate: f64) -> bool {
    gate == 0.0 || (scatter > gate && coarser.is_none_or(|c| scatter > c))
}

/// The field made usable as a predictor: [`filled`], then [`condition`]ed.
fn predictor(
    field: &VectorField,
    settings: &MultipassSettings,
    methods: &mut NoiseMethods,
) -> Result<VectorField> {
    condition(filled(field, settings)?, settings, methods)
}

/// [`predictor`] of `field`, from its filled field where that is known already.
fn predictor_of(
    field: &VectorField,
    filled_field: Option<VectorField>,
    settings: &MultipassSettings,
    methods: &mut NoiseMethods,
) -> Result<VectorField> {
    match filled_field {
        Some(p) => condition(p, settings, methods),
        None => predictor(field, settings, methods),
    }
}

/// `field` with its outliers rejected and every hole filled (zero where nothing can be
/// filled), every vector valid.
fn filled(field: &VectorField, settings: &MultipassSettings) -> Result<VectorField> {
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
        p.status[k] = Status::Valid;
    }
    Ok(p)
}

/// A [`filled`] field optionally smoothed and, where the noise methods run, denoised. The
/// first predictor measured with the final window decides `methods`.
fn condition(
    mut p: VectorField,
    settings: &MultipassSettings,
    methods: &mut NoiseMethods,
) -> Result<VectorField> {
    let final_window = at_final_window(&p.grid, settings);
    let configured = settings.hart != HartCorrection::Off || settings.predictor_denoise > 0.0;
    if let NoiseMethods::Undecided(coarser) = *methods {
        let scatter = if configured { scatter_level(&p) } else { 0.0 };
        *methods = if !final_window {
            NoiseMethods::Undecided(Some(scatter))
        } else if configured && gate_opens(scatter, coarser, settings.noise_gate) {
            NoiseMethods::On(scatter, coarser)
        } else {
            NoiseMethods::Off
        };
    }
    let denoising = matches!(methods, NoiseMethods::On(..)) && final_window;
    // Measured before any smoothing, and only where it is used.
    let noise = (settings.predictor_denoise > 0.0 && denoising).then(|| noise_level(&p));
    if settings.smooth_predictor && p.len() > 1 {
        crate::smooth::smoothn(&mut p, None)?;
    }
    let window = p.grid.window_x.min(p.grid.window_y) as f64;
    if let Some(noise) = noise {
        denoise(
            &mut p,
            noise,
            settings.predictor_denoise * window,
            settings,
            *methods,
        );
    }
    if settings.predictor_lowpass > 0.0 {
        conditioning::lowpass(&mut p, settings.predictor_lowpass * window);
    }
    Ok(p)
}

/// Whether a field on `grid` was measured with the final window, the only one whose noise the
/// noise methods trust: on coarser grids a curved flow departs from its neighbours' median by
/// more than the noise gate (a clean Rankine vortex at 32-px steps by 0.1–0.2 px, at 64-px
/// steps by 0.4–0.9 px), which would read as noise and smooth a clean field.
fn at_final_window(grid: &Grid, settings: &MultipassSettings) -> bool {
    settings
        .passes
        .last()
        .is_some_and(|last| (grid.window_x, grid.window_y) == last.window)
}

/// The vectors of `p` at jumps ([`conditioning::near_jumps`]): above the settings' threshold,
/// or, where the noise methods run (`methods` on), above [`JUMP_NOISE_FACTOR`] × the field's
/// residual noise, so that the scatter of decorrelated texture is not taken for faults. Where
/// they do not run (the passes before the gate's decision, a gate that stays shut) the
/// threshold is the settings', so that a run the gate keeps shut is the run without them.
fn jumps_of(p: &VectorField, settings: &MultipassSettings, methods: NoiseMethods) -> Vec<bool> {
    let noise = if matches!(methods, NoiseMethods::On(..)) {
        noise_level(p)
    } else {
        0.0
    };
    let threshold = settings.jump_threshold.max(JUMP_NOISE_FACTOR * noise);
    conditioning::near_jumps(p, threshold)
}

/// Weight of the low-passed predictor for a field of residual noise `noise` (px) where the
/// noise methods run: n² / (n² + [`DENOISE_NOISE_SCALE`]²), a Wiener-like weight: the noisier
/// the field, the more the smoothed estimate is trusted.
pub fn denoise_weight(noise: f64) -> f64 {
    noise * noise / (noise * noise + DENOISE_NOISE_SCALE * DENOISE_NOISE_SCALE)
}

/// Noise-adaptive low-pass of a filled predictor of residual noise `noise`: the Gaussian
/// low-pass (σ `sigma_px`) blended in by [`denoise_weight`], and the measured values kept at
/// jumps. A deformation along a noisy predictor feeds its scatter back into the next pass,
/// which a top-hat window only partly removes (Schrijer & Scarano 2008), so noise grows from
/// pass to pass instead of averaging out.
fn denoise(
    p: &mut VectorField,
    noise: f64,
    sigma_px: f64,
    settings: &MultipassSettings,
    methods: NoiseMethods,
) {
    let weight = denoise_weight(noise) as f32;
    if weight.is_nan() || weight <= 1e-3 {
        return;
    }
    let keep = if settings.jump_threshold > 0.0 {
        jumps_of(p, settings, methods)
    } else {
        vec![false; p.len()]
    };
    let mut smooth = p.clone();
    conditioning::lowpass(&mut smooth, sigma_px);
    for k in (0..p.len()).filter(|&k| !keep[k]) {
        p.u[k] += weight * (smooth.u[k] - p.u[k]);
        p.v[k] += weight * (smooth.v[k] - p.v[k]);
    }
}

/// The predictor (every vector usable) at the vectors of `grid`: Keys' bicubic interpolation
/// between its vectors (bilinear in its outermost cells), beyond them the kernel's linear
/// extrapolation. The frames are
/// then deformed along this finer grid: the kernel's bilinear interpolation straight from a
/// coarser predictor grid would leave its chord error on a curved profile — nothing at its
/// nodes, most halfway — for the pass to measure, and a window responds to only part of such a
/// short-wavelength error, so it would stay in the result.
fn on_grid(
    predictor: &VectorField,
    grid: &Grid,
    settings: &MultipassSettings,
    methods: NoiseMethods,
) -> Result<VectorField> {
    let sampler = Sampler::new(predictor)?;
    let g = &predictor.grid;
    let kernel = deform_params(
        predictor,
        g.image_width,
        g.image_height,
        1.0,
        Interpolation::Bilinear,
    );
    let jumps = (settings.jump_threshold > 0.0).then(|| jumps_of(predictor, settings, methods));
    let separable = sampler.bicubic_on_grid(grid);
    let at = |k: usize| {
        let (x, y) = (grid.x(k % grid.nx), grid.y(k / grid.nx));
        let sample = match separable[k] {
            Some((u, v)) => Sample::Value(u, v),
            None => sampler.sample(x, y, SampleInterpolation::Bicubic),
        };
        match sample {
            Sample::Value(u, v) => {
                let corners = conditioning::cell(predictor, x, y);
                let at_jump = jumps
                    .as_ref()
                    .is_some_and(|j| corners.iter().any(|&c| j[c]));
                if at_jump || settings.predictor_interpolation == PredictorInterpolation::Limited {
                    conditioning::limit_to_cell(predictor, corners, (u as f32, v as f32))
                } else {
                    (u as f32, v as f32)
                }
            }
            _ => deform::predictor_at(&kernel, &predictor.u, &predictor.v, x as f32, y as f32),
        }
    };
    // In parallel: a deformation grid (every 4 px) has a sixteenth as many vectors as pixels.
    let values: Vec<(f32, f32)> = (0..grid.len()).into_par_iter().map(at).collect();
    let mut out = VectorField::zeros(*grid);
    (out.u, out.v) = values.into_iter().unzip();
    out.status.fill(Status::Valid);
    Ok(out)
}

/// The grid of `step` px over the whole frame onto which a predictor on `grid` is resampled
/// (Keys' cubic, [`on_grid`]) before the deformation kernel interpolates it bilinearly to every
/// pixel; none (the predictor's own grid) for a step of 0 or one no finer than the grid's. On
/// the pass's own grid the bilinear chord of a kinked profile (a vortex's radius) lies below it
/// between two vectors, and the passes settle where the vectors are too high by as much
/// (docs/sharp-features.md).
fn deformation_grid(grid: &Grid, step: usize) -> Result<Option<Grid>> {
    if step == 0 || step >= grid.step_x.min(grid.step_y) {
        return Ok(None);
    }
    let spec = GridSpec::square(step, step);
    Grid::new(&spec, grid.image_width, grid.image_height).map(Some)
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
    DeformParams::frame(
        width,
        height,
        (g.nx, g.ny),
        (g.x(0) as f32, g.y(0) as f32),
        (g.step_x as f32, g.step_y as f32),
        factor,
        interp.code(),
    )
}

/// The correlation of one pass, with the correlation-based correction where the noise methods
/// run, excluding the vectors at jumps of `predictor` (given on `grid`).
#[allow(clippy::too_many_arguments)]
fn correlate_pass(
    engine: &dyn Engine,
    (a, b): (&Image, &Image),
    grid: &Grid,
    correlation: &CorrelationSettings,
    offsets: &[[i32; 2]],
    settings: &MultipassSettings,
    predictor: &VectorField,
    methods: NoiseMethods,
) -> Result<VectorField> {
    let NoiseMethods::On(scatter, coarser) = methods else {
        return engine.correlate_shifted(a, b, grid, correlation, offsets);
    };
    if settings.hart == HartCorrection::Off {
        return engine.correlate_shifted(a, b, grid, correlation, offsets);
    }
    super::check_pair(a, b, grid)?;
    super::check_offsets(grid, offsets)?;
    let excluded = if settings.jump_threshold > 0.0 {
        jumps_of(predictor, settings, methods)
    } else {
        vec![]
    };
    let mut info = engine.info();
    info.adapter += &format!(
        "; correlation-based correction (scatter {scatter:.3} px above the noise gate {} px",
        settings.noise_gate
    );
    if let Some(c) = coarser {
        info.adapter += &format!(" and the coarser window's {c:.3} px");
    }
    info.adapter += ")";
    if info.engine != "cpu" {
        info.adapter += " on the CPU";
    }
    let job = Job {
        a,
        b,
        grid,
        settings: correlation,
        offsets,
    };
    Ok(hart::correlate(&job, settings.hart, &excluded, &info))
}

/// One refinement pass on `grid`: predictor + the residual measured between deformed frames,
/// the mean change it made to the predictor, with the noise methods where `methods` says, and
/// the field's [`filled`] field where the jump search made it already.
fn refine_pass(
    engine: &dyn Engine,
    frames: &Frames,
    predictor: &VectorField,
    grid: &Grid,
    settings: &MultipassSettings,
    correlation: &CorrelationSettings,
    methods: NoiseMethods,
) -> Result<(VectorField, f64, Option<VectorField>)> {
    let (w, h) = (frames.a.width, frames.a.height);
    // A repeat on the same grid uses the predictor as it is.
    let resampled;
    let predictor = if predictor.grid == *grid {
        predictor
    } else {
        resampled = on_grid(predictor, grid, settings, methods)?;
        &resampled
    };
    let dense;
    // Only at the final window, whose passes decide where the result settles.
    let dense_step = if at_final_window(grid, settings) {
        settings.deform_predictor_step
    } else {
        0
    };
    let deform_along = match deformation_grid(&predictor.grid, dense_step)? {
        Some(grid) => {
            dense = on_grid(predictor, &grid, settings, methods)?;
            &dense
        }
        None => predictor,
    };
    let base = deform_params(deform_along, w, h, 1.0, frames.interpolation);
    let at_vectors: Vec<(f32, f32)> = predictor
        .u
        .iter()
        .copied()
        .zip(predictor.v.iter().copied())
        .collect();
    let mut field = match settings.deformation {
        Deformation::None => {
            let offsets = super::offset::clamp_offsets(
                grid,
                at_vectors
                    .iter()
                    .map(|&(u, v)| [u.round() as i32, v.round() as i32]),
            );
            let field = correlate_pass(
                engine,
                (frames.a, frames.b),
                grid,
                correlation,
                &offsets,
                settings,
                predictor,
                methods,
            )?;
            let change = mean_change(&field, &at_vectors);
            return Ok((field, change, None));
        }
        Deformation::SecondFrame => {
            let (_, sb) = frames.samples();
            let deformed =
                engine.deform(&base, sb, &deform_along.u, &deform_along.v, frames.buffer())?;
            let b2 = Image::from_vec(w, h, deformed)?;
            let field = correlate_pass(
                engine,
                (frames.a, &b2),
                grid,
                correlation,
                &[],
                settings,
                predictor,
                methods,
            );
            frames.give_back(b2);
            field?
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
            let (out_a, out_b) = (frames.buffer(), frames.buffer());
            let (a2, b2) = rayon::join(
                || engine.deform(&pa, sa, &deform_along.u, &deform_along.v, out_a),
                || engine.deform(&pb, sb, &deform_along.u, &deform_along.v, out_b),
            );
            let (a2, b2) = (Image::from_vec(w, h, a2?)?, Image::from_vec(w, h, b2?)?);
            let field = correlate_pass(
                engine,
                (&a2, &b2),
                grid,
                correlation,
                &[],
                settings,
                predictor,
                methods,
            );
            frames.give_back(a2);
            frames.give_back(b2);
            field?
        }
    };
    for (k, &(pu, pv)) in at_vectors.iter().enumerate() {
        field.u[k] += pu;
        field.v[k] += pv;
    }
    // Every pass, so that no later predictor inherits a flank's overshoot.
    let mut filled_field = None;
    if settings.jump_threshold > 0.0 {
        filled_field = remeasure_jumps(
            engine,
            frames.a,
            frames.b,
            &mut field,
            settings,
            correlation,
            methods,
        )?;
    }
    let change = mean_change(&field, &at_vectors);
    Ok((field, change, filled_field))
}

/// Mean length of the change a pass made to its predictor (given at the vectors), over its
/// valid vectors (∞ when none is).
fn mean_change(field: &VectorField, predicted: &[(f32, f32)]) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (k, &(pu, pv)) in predicted.iter().enumerate() {
        if field.status[k] == Status::Valid {
            sum += ((field.u[k] - pu) as f64).hypot((field.v[k] - pv) as f64);
            n += 1;
        }
    }
    if n == 0 {
        f64::INFINITY
    } else {
        sum / n as f64
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn jump_boxes_cover_every_flagged_vector_with_few_unflagged_ones() {
        let (nx, ny) = (40usize, 20usize);
        // A ring of flagged vectors and a fault line: every flagged cell in exactly one box,
        // few unflagged cells boxed with them, no box taller than a band.
        let mut jumps = vec![false; nx * ny];
        for iy in 0..ny {
            for ix in 0..nx {
                let r = ((ix as f64 - 15.0).powi(2) + (iy as f64 - 10.0).powi(2)).sqrt();
                jumps[iy * nx + ix] = (r - 7.0).abs() < 0.75 || ix == 33;
            }
        }
        let boxes = super::jump_boxes(&jumps, nx, ny);
        let inside = |ix: usize, iy: usize| {
            boxes
                .iter()
                .filter(|((x0, y0), (x1, y1))| {
                    (*x0..=*x1).contains(&ix) && (*y0..=*y1).contains(&iy)
                })
                .count()
        };
        let mut covered = 0;
        for iy in 0..ny {
            for ix in 0..nx {
                if jumps[iy * nx + ix] {
                    assert_eq!(inside(ix, iy), 1, "({ix}, {iy})");
                }
                covered += inside(ix, iy);
            }
        }
        let flagged = jumps.iter().filter(|&&j| j).count();
        // A bounding box per band would take every column from the ring's left edge to the
        // fault; the boxes take the arcs and the line.
        assert!(
            covered < 3 * flagged,
            "{covered} cells for {flagged} flagged"
        );
        assert!(boxes
            .iter()
            .all(|((x0, y0), (x1, y1))| x0 <= x1 && y0 <= y1 && y1 - y0 < 8));
        assert!(super::jump_boxes(&vec![false; nx * ny], nx, ny).is_empty());
    }

    use super::*;

    #[test]
    fn the_gate_opens_only_above_its_level_and_on_a_rising_scatter() {
        // Jittered sand (0.114 px after 0.046 px) opens it; the GPU test's clean vortex
        // (0.129 px after 0.174 px) and a clean field below the gate do not.
        assert!(gate_opens(0.114, Some(0.046), 0.05));
        assert!(!gate_opens(0.129, Some(0.174), 0.05));
        assert!(!gate_opens(0.04, Some(0.01), 0.05));
        // A single-window run has no coarser predictor: the level alone decides.
        assert!(gate_opens(0.06, None, 0.05));
        assert!(!gate_opens(0.05, None, 0.05));
        // A gate of 0 is always open.
        assert!(gate_opens(0.0, Some(0.3), 0.0));
    }

    #[test]
    fn the_denoising_weight_is_wiener_like() {
        assert_eq!(denoise_weight(0.0), 0.0);
        // n = 0.1 px: 0.01 / (0.01 + 0.0025).
        assert!((denoise_weight(0.1) - 0.8).abs() < 1e-12);
        assert!((denoise_weight(0.03) - 0.0009 / 0.0034).abs() < 1e-12);
        assert!(denoise_weight(1.0) > 0.997);
    }

    fn steps(passes: &[Pass]) -> Vec<(usize, usize)> {
        passes.iter().map(|p| (p.window.0, p.step.0)).collect()
    }

    #[test]
    fn coarse_predictors_skip_overlap_and_run_the_last_window_first_without_it() {
        let half = |w: usize| Ok(w / 2);
        let plain = |ws: &[usize]| ws.iter().map(|&w| (w, None)).collect::<Vec<_>>();
        let coarse = schedule(&plain(&[128, 64, 32]), Predictors::Coarse, half).unwrap();
        assert_eq!(steps(&coarse), [(128, 128), (64, 64), (32, 32), (32, 16)]);
        let overlapped = schedule(&plain(&[128, 64, 32]), Predictors::Overlapped, half).unwrap();
        assert_eq!(steps(&overlapped), [(128, 64), (64, 32), (32, 16)]);
        // Explicit steps are kept; a last pass without overlap needs no predictor of its own.
        let given = [(64, Some(16)), (32, None)];
        let mixed = schedule(&given, Predictors::Coarse, half).unwrap();
        assert_eq!(steps(&mixed), [(64, 16), (32, 32), (32, 16)]);
        let no_overlap = schedule(&plain(&[64, 32]), Predictors::Coarse, Ok).unwrap();
        assert_eq!(steps(&no_overlap), [(64, 64), (32, 32)]);
        let single = schedule(&plain(&[32]), Predictors::Coarse, half).unwrap();
        assert_eq!(steps(&single), [(32, 32), (32, 16)]);
        let repeated = schedule(&[(32, Some(32)), (32, Some(8))], Predictors::Coarse, half);
        assert_eq!(steps(&repeated.unwrap()), [(32, 32), (32, 8)]);
    }
}
