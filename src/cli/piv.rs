//! `tecpiv piv A B -o OUT`: one pair, from files to a written field.

use super::backend::{runtime, BackendArgs};
use super::post::{PostArgs, Scale};
use super::{parse, ExitCode};
use crate::correlate::hart::HartCorrection;
use crate::correlate::multipass::{
    self, Deformation, Interpolation, MultipassSettings, Predictors,
};
use crate::correlate::predictor::PredictorInterpolation;
use crate::correlate::{CorrelationSettings, SubPixel, WindowWeight};
use crate::engine::Runtime;
use crate::enhance::{Background, EnhanceSettings, Step};
use crate::error::Result;
use crate::field::VectorField;
use crate::grid::{GridSpec, Roi};
use crate::image::Image;
use crate::image_io::Grey;
use crate::output::{self, Format};
use crate::pipeline::{CalibrationUse, PairSettings, Pipeline};
use crate::postprocess::PostReport;
use std::path::PathBuf;
use std::time::Instant;

/// Correlation of one image pair.
#[derive(clap::Args, Debug, Clone)]
pub struct PivArgs {
    /// Frame A (TIFF, PNG, JPEG, BMP, PGM).
    pub frame_a: PathBuf,
    /// Frame B, taken after A.
    pub frame_b: PathBuf,
    /// Output file; the format follows the extension (.csv, .nc, …) unless --format is given.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Output format, overriding the extension.
    #[arg(long, value_enum)]
    pub format: Option<Format>,
    #[command(flatten)]
    pub window: WindowArgs,
    #[command(flatten)]
    pub correlation: CorrelationArgs,
    #[command(flatten)]
    pub enhance: EnhanceArgs,
    #[command(flatten)]
    pub passes: PassArgs,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// Worker threads for every stage: decoding, enhancement, correlation, deformation and
    /// post-processing [default: one per core].
    #[arg(long)]
    pub threads: Option<usize>,
    #[command(flatten)]
    pub post: PostArgs,
    #[command(flatten)]
    pub calibration: CalibArgs,
}

/// Physical units from a calibration made by `tecpiv calibrate`.
#[derive(clap::Args, Debug, Clone, Default)]
#[command(next_help_heading = "Calibration")]
pub struct CalibArgs {
    /// Calibration file (TOML from `tecpiv calibrate`): positions and displacements in mm,
    /// board axes (y up), derivatives in board axes.
    #[arg(long, value_name = "FILE")]
    pub calib: Option<PathBuf>,
    /// Rectify both frames with the calibration before correlation (vectors on a regular mm
    /// grid); otherwise the frames are correlated as taken and the vectors mapped.
    #[arg(long, requires = "calib")]
    pub rectify: bool,
    /// Interpolation of the rectified frames.
    #[arg(long, value_enum, default_value = "bicubic")]
    pub rectify_interp: crate::calibration::Interpolation,
}

impl CalibArgs {
    pub fn settings(&self) -> Option<CalibrationUse> {
        self.calib.as_ref().map(|file| CalibrationUse {
            file: file.clone(),
            rectify: self.rectify,
            interpolation: self.rectify_interp,
        })
    }
}

/// Multi-pass correlation with window deformation (replaces --window/--step when given).
#[derive(clap::Args, Debug, Clone)]
#[command(next_help_heading = "Multi-pass")]
pub struct PassArgs {
    /// Window sizes of the passes, e.g. `128,64,32`, each with a step from --overlap
    /// [default overlap 50 %]; or `W:S` items with explicit steps, e.g. `128:32,64:16,32:8`.
    #[arg(long, value_name = "LIST", value_parser = parse_passes)]
    pub passes: Option<Passes>,
    /// Steps of the predicting passes: `coarse` (the passes before the last without
    /// overlap, and the last window once without overlap before its own grid) or
    /// `overlapped` (every pass at --overlap, as PIVlab and OpenPIV).
    #[arg(long, value_enum, default_value = "coarse")]
    pub predictors: Predictors,
    /// Frames resampled along the predictor: `b` (B by +d, as PIVlab), `symmetric` (A by
    /// −d/2, B by +d/2), or `none` (integer window offset only).
    #[arg(long, value_enum, default_value = "b")]
    pub deform: Deformation,
    /// Interpolation of the deformed frames (`bspline5`: quintic B-spline, a smaller
    /// sub-pixel bias for long cumulative series, at about 1.4× the deformation cost).
    #[arg(long, value_enum, default_value = "bspline")]
    pub interp: Interpolation,
    /// Repeat the last pass at most this many times, until the mean change is below --repeat-tol.
    #[arg(long, default_value_t = 2)]
    pub max_repeats: usize,
    /// Mean change (px) below which the last pass stops repeating.
    #[arg(long, default_value_t = 0.025)]
    pub repeat_tol: f64,
    /// Smooth each predictor by penalised least squares (automatic parameter).
    #[arg(long)]
    pub smooth_predictor: bool,
    /// Peak-search radius (px) in the refinement passes [default: the whole plane].
    #[arg(long, default_value_t = 0)]
    pub peak_radius: usize,
    /// Gaussian low-pass of each predictor, σ as a fraction of its window (0: none): keeps
    /// faults and narrow zones from ringing (docs/sharp-features.md).
    #[arg(long, value_name = "FRACTION", default_value_t = multipass::DEFAULT_PREDICTOR_LOWPASS)]
    pub predictor_lowpass: f64,
    /// Interpolation of a predictor onto a finer pass: `cubic` (Keys) or `limited` (cubic
    /// within the range of the four nearest vectors).
    #[arg(long, value_name = "MODE", default_value = "cubic", value_parser = PredictorInterpolation::parse)]
    pub predictor_interp: PredictorInterpolation,
    /// Vectors where the final predictor departs from a plane by more than this many pixels
    /// (RMS over a window: faults, steps) are measured again with offset, undeformed windows
    /// (0: never).
    #[arg(long, value_name = "PX", default_value_t = multipass::DEFAULT_JUMP_THRESHOLD)]
    pub jump_threshold: f64,
    /// Correlation-based correction of the last pass (Hart 2000): each window's correlation
    /// plane multiplied by its overlapping neighbours' before the peak fit, which suppresses
    /// the noise peaks of grains that moved on their own; only on a field that --noise-gate
    /// reads as noisy (docs/noise.md).
    #[arg(long, value_name = "MODE", value_enum, default_value_t = HartCorrection::default())]
    pub hart: HartCorrection,
    /// Noise-adaptive low-pass of the final window's predictors, σ as a fraction of that
    /// window (0: none): blended in by the field's measured noise, behind --noise-gate, kept
    /// off jumps (docs/noise.md).
    #[arg(long, value_name = "FRACTION", default_value_t = multipass::DEFAULT_PREDICTOR_DENOISE)]
    pub predictor_denoise: f64,
    /// Scatter (px, curvature removed) of the final window's first predictor at or below
    /// which --hart and --predictor-denoise do nothing, so that clean fields are measured as
    /// without them; above it they run only where that scatter rises from the coarser
    /// window's (noise grows as windows shrink, a curved flow's residue does not) (0: always
    /// on).
    #[arg(long, value_name = "PX", default_value_t = multipass::DEFAULT_NOISE_GATE)]
    pub noise_gate: f64,
    /// Weighting of the refinement passes' windows (Astarita 2007): `none` (top-hat),
    /// `gauss` (σ a quarter of the window) or `blackman`; the first pass is never weighted
    /// (docs/sharp-features.md) [default: none].
    #[arg(long, value_name = "MODE", value_parser = WindowWeight::parse)]
    pub window_weight: Option<WindowWeight>,
    /// Step (px) of a grid onto which the predictor is resampled (Keys' cubic) before the
    /// final window's passes deform along it, so that they do not follow the chord between
    /// vectors across a kink (a vortex's radius): 4 keeps its speed within 0.3 % (0: the
    /// pass's own grid; docs/sharp-features.md).
    #[arg(long, value_name = "PX", default_value_t = multipass::DEFAULT_DEFORM_PREDICTOR_STEP)]
    pub deform_predictor_step: usize,
}

/// Passes as given on the command line: (window, explicit step).
#[derive(Clone, Debug, PartialEq)]
pub struct Passes(pub Vec<(usize, Option<usize>)>);

fn parse_passes(text: &str) -> std::result::Result<Passes, String> {
    let err = || format!("'{text}': expected window sizes like 128,64,32 or 128:32,64:16");
    text.split(',')
        .map(|item| {
            let num = |t: &str| {
                t.trim()
                    .parse::<usize>()
                    .ok()
                    .filter(|&v| v > 0)
                    .ok_or_else(err)
            };
            match item.split_once(':') {
                Some((w, s)) => Ok((num(w)?, Some(num(s)?))),
                None => Ok((num(item)?, None)),
            }
        })
        .collect::<std::result::Result<Vec<_>, _>>()
        .map(Passes)
}

impl PassArgs {
    /// The multi-pass settings, when --passes was given.
    pub fn settings(
        &self,
        overlap: Option<f64>,
        roi: Option<Roi>,
    ) -> Result<Option<MultipassSettings>> {
        let Some(passes) = &self.passes else {
            let multipass_only = if self.window_weight.is_some() {
                Some("--window-weight weights the refinement passes")
            } else if self.deform_predictor_step != multipass::DEFAULT_DEFORM_PREDICTOR_STEP {
                Some("--deform-predictor-step resamples the predictor")
            } else {
                None
            };
            if let Some(what) = multipass_only {
                return Err(crate::error::Error::Settings(format!(
                    "{what} of a multi-pass: give --passes"
                )));
            }
            return Ok(None);
        };
        let overlap = overlap.unwrap_or(50.0);
        let passes = multipass::schedule(&passes.0, self.predictors, |w| {
            GridSpec::step_from_overlap(w, overlap)
        })?;
        let settings = MultipassSettings {
            passes,
            deformation: self.deform,
            interpolation: self.interp,
            max_repeats: self.max_repeats,
            tolerance: self.repeat_tol,
            smooth_predictor: self.smooth_predictor,
            refine_max_shift: self.peak_radius,
            roi,
            predictor_lowpass: self.predictor_lowpass,
            predictor_interpolation: self.predictor_interp,
            jump_threshold: self.jump_threshold,
            hart: self.hart,
            predictor_denoise: self.predictor_denoise,
            noise_gate: self.noise_gate,
            window_weight: self
                .window_weight
                .unwrap_or(multipass::DEFAULT_WINDOW_WEIGHT),
            deform_predictor_step: self.deform_predictor_step,
            ..MultipassSettings::default()
        };
        settings.check()?;
        Ok(Some(settings))
    }
}

/// Interrogation grid.
#[derive(clap::Args, Debug, Clone)]
#[command(next_help_heading = "Interrogation grid")]
pub struct WindowArgs {
    /// Window size in pixels: `128`, or `WxH` such as `64x32`.
    #[arg(long, default_value = "128", value_parser = parse::size)]
    pub window: (usize, usize),
    /// Distance between windows in pixels: `32` or `XxY` [default: a quarter of the window].
    #[arg(long, value_parser = parse::size, conflicts_with = "overlap")]
    pub step: Option<(usize, usize)>,
    /// Overlap of neighbouring windows in percent (0 ≤ overlap < 100), instead of --step.
    #[arg(long)]
    pub overlap: Option<f64>,
    /// Region of interest in pixels, half-open: x0,y0,x1,y1 [default: the whole image].
    #[arg(long, value_parser = Roi::parse)]
    pub roi: Option<Roi>,
}

/// Correlation and peak fitting.
#[derive(clap::Args, Debug, Clone)]
#[command(next_help_heading = "Correlation")]
pub struct CorrelationArgs {
    /// Sub-pixel peak fit.
    #[arg(long, value_enum, default_value = "gauss3")]
    pub subpixel: SubPixel,
    /// Half-size (px) of the square around the highest peak where the second peak of the
    /// peak ratio is not sought.
    #[arg(long, default_value_t = 2)]
    pub peak_exclusion: usize,
    /// Correlate a second time with frame B's windows shifted by the first estimate, every
    /// window [default: only the windows whose estimate exceeds a tenth of the window, which
    /// lose too many particle pairs without it].
    #[arg(long, conflicts_with = "no_window_offset")]
    pub window_offset: bool,
    /// One plain correlation, without the window offset that the single pass otherwise
    /// applies where the displacement exceeds a tenth of the window.
    #[arg(long)]
    pub no_window_offset: bool,
    /// Linear (zero-padded) correlation instead of circular: no particle pairs wrap around the
    /// window, shifts up to a whole window are seen; about four times the cost.
    #[arg(long)]
    pub linear: bool,
}

/// Enhancement of both frames before correlation (off by default, never stored).
#[derive(clap::Args, Debug, Clone, Default)]
#[command(next_help_heading = "Enhancement")]
pub struct EnhanceArgs {
    /// Colour to grey when the frames are read: luma (default: Rec. 709; a colour JPEG's own
    /// luma plane, Rec. 601), rec709 (Rec. 709 for JPEGs too), mean, r, g or b (`grey` in a
    /// project's [enhance]; `render` has its own --grey for the drawn range).
    #[arg(long, value_name = "MODE", default_value = "luma")]
    pub grey_from: Grey,
    /// Invert grey levels (dark particles on a bright model).
    #[arg(long)]
    pub invert: bool,
    /// Subtract a Gaussian background: WINDOW,SIGMA in pixels (TecPIV used 100,10).
    #[arg(long, value_name = "WINDOW,SIGMA", value_parser = parse_background)]
    pub background: Option<Background>,
    /// Stretch each frame's grey levels to [0, 1].
    #[arg(long)]
    pub normalize: bool,
    /// Pre-processing chain, after the switches above: STEP[,STEP…].
    #[arg(
        long,
        value_name = "STEPS",
        value_delimiter = ',',
        value_parser = Step::parse,
        long_help = crate::enhance::steps_help()
    )]
    pub pre: Option<Vec<Step>>,
}

impl WindowArgs {
    pub fn spec(&self) -> Result<GridSpec> {
        let (wx, wy) = self.window;
        let (sx, sy) = match (self.step, self.overlap) {
            (Some(s), _) => s,
            (None, Some(o)) => (
                GridSpec::step_from_overlap(wx, o)?,
                GridSpec::step_from_overlap(wy, o)?,
            ),
            (None, None) => ((wx / 4).max(1), (wy / 4).max(1)),
        };
        Ok(GridSpec {
            window_x: wx,
            window_y: wy,
            step_x: sx,
            step_y: sy,
            roi: self.roi,
        })
    }
}

impl CorrelationArgs {
    pub fn settings(&self) -> CorrelationSettings {
        CorrelationSettings {
            subpixel: self.subpixel,
            peak_exclusion: self.peak_exclusion,
            window_offset: self.window_offset,
            window_offset_where_large: !self.no_window_offset,
            max_shift: 0,
            linear: self.linear,
            ..CorrelationSettings::default()
        }
    }
}

impl EnhanceArgs {
    pub fn settings(&self) -> EnhanceSettings {
        EnhanceSettings {
            grey: self.grey_from,
            invert: self.invert,
            background: self.background,
            normalize: self.normalize,
            steps: self.pre.clone().unwrap_or_default(),
            ..EnhanceSettings::default()
        }
    }
}

fn parse_background(text: &str) -> std::result::Result<Background, String> {
    let err = || format!("'{text}': expected WINDOW,SIGMA such as 100,10");
    let (w, s) = text.split_once(',').ok_or_else(err)?;
    Ok(Background {
        window: w.trim().parse().map_err(|_| err())?,
        sigma: s.trim().parse().map_err(|_| err())?,
    })
}

impl PivArgs {
    /// The pair settings the flags describe, checked.
    pub fn pair_settings(&self) -> Result<PairSettings> {
        let multipass = self.passes.settings(self.window.overlap, self.window.roi)?;
        let mut correlation = self.correlation.settings();
        // The passes deform the frames instead; the provenance says what was done.
        correlation.window_offset_where_large &= multipass.is_none();
        let mut post = self.post.settings()?;
        // The scale converts the whole field; derivatives then follow in mm.
        if let Some(d) = &mut post.derivatives {
            d.scale_px_per_mm = None;
        }
        let mut calibration = self.calibration.settings();
        if let Some(Scale::File(file)) = &self.post.scale {
            if let Some(using) = &calibration {
                return Err(crate::error::Error::Settings(format!(
                    "--scale {} and --calib {} both set the units: give one",
                    file.display(),
                    using.file.display()
                )));
            }
            calibration = Some(CalibrationUse {
                file: file.clone(),
                rectify: false,
                interpolation: crate::calibration::Interpolation::Bicubic,
            });
        }
        let settings = PairSettings {
            grid: self.window.spec()?,
            multipass,
            correlation,
            enhance: self.enhance.settings(),
            post,
            dt: self.post.dt,
            uniform_px_per_mm: self.post.scale.as_ref().and_then(Scale::px_per_mm),
            calibration,
        };
        settings.check()?;
        Ok(settings)
    }
}

/// Correlates one pair read into memory, on the engine and threads of `rt`; `names` (paths, or
/// what stands for frames that are not files) go into errors and the field's provenance. The
/// command and the Python package both run a pair through this.
pub fn process_pair(
    pipeline: &Pipeline,
    rt: &Runtime,
    (a, b): (&Image, &Image),
    names: [String; 2],
) -> Result<(VectorField, PostReport)> {
    pipeline.check_frame(a.width, a.height, &names[0])?;
    let (mut field, report) = rt.install(|engine| pipeline.process(engine, (a, b)))?;
    field.provenance.input_files = names.to_vec();
    Ok((field, report))
}

pub fn run(args: &PivArgs) -> Result<ExitCode> {
    let format = match args.format {
        Some(f) => f,
        None => Format::from_path(&args.output)?,
    };
    let mut inputs = vec![args.frame_a.as_path(), args.frame_b.as_path()];
    inputs.extend(args.calibration.calib.as_deref());
    if let Some(Scale::File(file)) = &args.post.scale {
        inputs.push(file);
    }
    output::check_field_target(&args.output, format, &inputs)?;
    let pipeline = Pipeline::new(args.pair_settings()?)?;
    let rt = runtime(&args.backend, args.threads)?;
    let (a, b) = rt.threads().install(|| {
        crate::image_io::read_pair_as(&args.frame_a, &args.frame_b, args.enhance.grey_from)
    })?;
    eprintln!("engine: {} ({})", rt.engine().info().engine, rt.reason());
    let start = Instant::now();
    let names = [&args.frame_a, &args.frame_b].map(|p| p.display().to_string());
    let (field, report) = process_pair(&pipeline, &rt, (&a, &b), names)?;
    if report != Default::default() {
        eprintln!("post-processing: {report}");
    }
    let seconds = start.elapsed().as_secs_f64();
    output::write_field_as(&args.output, &field, format)?;
    eprintln!(
        "{}: {} × {} vectors ({} valid) in {seconds:.3} s on {} ({})",
        args.output.display(),
        field.grid.nx,
        field.grid.ny,
        field.valid_count(),
        field.provenance.engine,
        field.provenance.adapter
    );
    if let Some(warning) = super::quality::warning(&field) {
        eprintln!("{warning}");
    }
    Ok(ExitCode::Success)
}
