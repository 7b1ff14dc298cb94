//! Cross-correlation of image pairs: settings, the `Engine` trait every backend implements,
//! and the CPU engines (the naive reference and the rayon + rustfft engine).

use crate::enhance::EnhanceSettings;
use crate::error::Result;
use crate::field::VectorField;
use crate::grid::Grid;
use crate::image::Image;
use crate::kernels_cpu::deform::DeformParams;
use serde::{Deserialize, Serialize};

/// How the integer correlation peak is refined to sub-pixel precision.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SubPixel {
    /// Separable three-point Gaussian in x and y.
    Gauss3,
    /// 2-D Gaussian regression over the 3×3 neighbourhood (Nobach & Honkanen 2005).
    Gauss2d,
    /// Maximum of the correlation plane convolved with a Gaussian (σ = 1 px) over the 7 × 7
    /// neighbourhood: no locking to whole pixels whatever the peak's shape. The residual of a
    /// deformed pass is fitted by [`SubPixel::Gauss3`] ([`SubPixel::for_residual`]).
    Smooth,
}

impl SubPixel {
    /// The fit of a deformed pass's residual. Smooth's wider neighbourhood is about twice as
    /// sensitive to a plane's broad background (uneven light: 0.145 against 0.056 px on the
    /// real sand test of BENCHMARKS.md), while a residual of a few hundredths of a pixel leaves
    /// the three-point fit almost no locking: `Smooth` fits it by `Gauss3`.
    pub fn for_residual(self) -> SubPixel {
        match self {
            SubPixel::Smooth => SubPixel::Gauss3,
            other => other,
        }
    }
}

/// Weighting of the interrogation windows before they are correlated (Astarita 2007).
/// A weighted window biases a displacement towards zero in proportion to it, so the
/// multi-pass weights only its refinements, whose residual is a fraction of a pixel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WindowWeight {
    /// Top-hat: every pixel of the window counts the same.
    #[default]
    None,
    /// Gaussian of σ a quarter of the window.
    Gauss,
    /// Blackman window.
    Blackman,
}

impl WindowWeight {
    /// `none`, `gauss` or `blackman`.
    pub fn parse(text: &str) -> std::result::Result<Self, String> {
        match text.trim() {
            "none" => Ok(WindowWeight::None),
            "gauss" => Ok(WindowWeight::Gauss),
            "blackman" => Ok(WindowWeight::Blackman),
            _ => Err(format!("'{text}': expected none, gauss or blackman")),
        }
    }

    /// The extraction kernel's code ([`crate::kernels_cpu::extract_windows::WEIGHT_NONE`] …).
    pub fn code(self) -> u32 {
        use crate::kernels_cpu::extract_windows as k;
        match self {
            WindowWeight::None => k::WEIGHT_NONE,
            WindowWeight::Gauss => k::WEIGHT_GAUSS,
            WindowWeight::Blackman => k::WEIGHT_BLACKMAN,
        }
    }
}

/// Settings of the correlation stage.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CorrelationSettings {
    pub subpixel: SubPixel,
    /// Half-size of the square around the highest peak in which the second peak is not sought.
    pub peak_exclusion: usize,
    /// Correlate twice, shifting frame B's windows by the first estimate (rounded) in the
    /// second pass: removes the loss of pairs that limits a single pass at large displacements.
    #[serde(default)]
    pub window_offset: bool,
    /// Without `window_offset`: the second pass only where the first estimate exceeds a
    /// tenth of the window ([`offset::LARGE_FRACTION`]), where the particles that leave the
    /// window would decide the error; a pair whose displacements are all smaller keeps its
    /// single correlation.
    #[serde(default)]
    pub window_offset_where_large: bool,
    /// Largest |shift| (px per axis) searched for the peak; 0 searches the whole plane.
    /// Refinement passes, whose residual is small, use it to ignore spurious far peaks.
    #[serde(default)]
    pub max_shift: usize,
    /// Linear correlation: each window zero-padded to twice its size before the transform, so
    /// that no particle pairs wrap around the window (circular correlation does); the plane
    /// then holds shifts up to a whole window, at four times the cost.
    #[serde(default)]
    pub linear: bool,
    /// Weighting of both frames' windows ([`WindowWeight`]).
    #[serde(default)]
    pub window_weight: WindowWeight,
}

impl Default for CorrelationSettings {
    fn default() -> Self {
        CorrelationSettings {
            subpixel: SubPixel::Gauss3,
            peak_exclusion: 2,
            window_offset: false,
            window_offset_where_large: false,
            max_shift: 0,
            linear: false,
            window_weight: WindowWeight::None,
        }
    }
}

/// Which engine produced a field, and on what hardware.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EngineInfo {
    /// "cpu", "reference" or "gpu".
    pub engine: String,
    /// Adapter name and device type, or the CPU thread count.
    pub adapter: String,
}

/// What one correlation works on: both frames, the windows, the settings, and per window an
/// integer shift of frame B's window (or none).
#[derive(Clone, Copy)]
pub struct Job<'a> {
    pub a: &'a Image,
    pub b: &'a Image,
    pub grid: &'a Grid,
    pub settings: &'a CorrelationSettings,
    /// Empty, or one (x, y) shift per window.
    pub offsets: &'a [[i32; 2]],
}

/// A correlation backend: all windows of one pair in, one raw displacement field out.
pub trait Engine: Send + Sync {
    fn info(&self) -> EngineInfo;

    /// Correlates every window of `grid` between `a` and `b`. Fills u, v, status, snr and
    /// peak_ratio; blank windows get `Status::NoCorrelation`.
    fn correlate(
        &self,
        a: &Image,
        b: &Image,
        grid: &Grid,
        settings: &CorrelationSettings,
    ) -> Result<VectorField> {
        self.correlate_shifted(a, b, grid, settings, &[])
    }

    /// As [`Engine::correlate`], with frame B's window `k` shifted by `offsets[k]` pixels
    /// (x, y) and the shift added to the result; an empty slice means no shift. Every shifted
    /// window must lie inside the frame (see [`offset::integer_offsets`]).
    fn correlate_shifted(
        &self,
        a: &Image,
        b: &Image,
        grid: &Grid,
        settings: &CorrelationSettings,
        offsets: &[[i32; 2]],
    ) -> Result<VectorField> {
        check_pair(a, b, grid)?;
        check_offsets(grid, offsets)?;
        self.correlate_checked(&Job {
            a,
            b,
            grid,
            settings,
            offsets,
        })
    }

    /// The correlation of a job whose frames, grid and offsets agree (checked by
    /// [`Engine::correlate_shifted`], the one caller): what each engine implements.
    fn correlate_checked(&self, job: &Job<'_>) -> Result<VectorField>;

    /// `image` pre-processed by `settings` where the engine correlates. The default runs the
    /// CPU chain ([`crate::enhance::apply`]).
    fn enhance(&self, image: &Image, settings: &EnhanceSettings) -> Result<Image> {
        crate::enhance::apply(image, settings)
    }

    /// Both frames pre-processed by `settings` ([`Engine::enhance`]), then `f` on them. An
    /// engine that pre-processes on a device keeps the results there while `f` runs, so that
    /// correlating and deforming them sends neither frame to the device again.
    fn with_enhanced(
        &self,
        (a, b): (&Image, &Image),
        settings: &EnhanceSettings,
        f: &mut dyn FnMut(&Image, &Image) -> Result<VectorField>,
    ) -> Result<VectorField> {
        if settings.is_identity() {
            return f(a, b);
        }
        f(&self.enhance(a, settings)?, &self.enhance(b, settings)?)
    }

    /// `image` (or its B-spline coefficients) resampled along the predictor `grid_u`/`grid_v`
    /// as `p` says: the window deformation of multi-pass correlation, done where the engine
    /// correlates, into `out` (any length, resized; a multi-pass run hands back the frame of
    /// its previous pass so that its allocation is reused). The default runs the CPU twin
    /// ([`crate::kernels_cpu::deform::run`]).
    fn deform(
        &self,
        p: &DeformParams,
        image: &[f32],
        grid_u: &[f32],
        grid_v: &[f32],
        out: Vec<f32>,
    ) -> Result<Vec<f32>> {
        crate::kernels_cpu::deform::run_checked(p, image, grid_u, grid_v, out)
    }

    /// The cubic (`degree` 3) or quintic (5) B-spline coefficients of `image` that B-spline
    /// deformation samples, computed where the engine deforms. The default runs the CPU twin
    /// ([`crate::kernels_cpu::bspline_prefilter`]).
    fn prefilter(&self, image: &Image, degree: u32) -> Result<Vec<f32>> {
        let f = if degree == 5 {
            crate::kernels_cpu::bspline_prefilter::bspline5_coefficients
        } else {
            crate::kernels_cpu::bspline_prefilter::bspline_coefficients
        };
        Ok(f(&image.data, image.width, image.height))
    }

    /// Where [`Engine::enhance`], [`Engine::prefilter`], [`Engine::deform`] and the correlation run for frames of
    /// `width × height` (the provenance's `stages`). The default: all on the CPU.
    fn placement(&self, _width: usize, _height: usize) -> crate::stages::Placement {
        crate::stages::Placement::CPU
    }
}

/// One PIV pass as the settings ask: a single correlation, or with `window_offset` a first
/// pass followed by a second one whose B windows follow the first estimate (with
/// `window_offset_where_large`, only the windows whose estimate exceeds a tenth of the window).
pub fn run(
    engine: &dyn Engine,
    a: &Image,
    b: &Image,
    grid: &Grid,
    settings: &CorrelationSettings,
) -> Result<VectorField> {
    let first = engine.correlate(a, b, grid, settings)?;
    let offsets = if settings.window_offset {
        offset::integer_offsets(&first)
    } else if settings.window_offset_where_large {
        offset::offsets_where_large(&first)
    } else {
        return Ok(first);
    };
    if !settings.window_offset && offsets.iter().all(|o| *o == [0, 0]) {
        return Ok(first);
    }
    engine.correlate_shifted(a, b, grid, settings, &offsets)
}

pub mod cpu;
pub mod fft2d;
pub mod hart;
pub mod multipass;
pub mod offset;
pub mod params;
pub mod points;
pub mod predictor;
pub mod reference;
mod root;

/// Both frames must have the same size and consistent buffers.
pub fn check_pair_sizes(a: &Image, b: &Image) -> Result<()> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(crate::Error::Mismatch(format!(
            "frame A is {}×{} but frame B is {}×{}",
            a.width, a.height, b.width, b.height
        )));
    }
    if a.data.len() != a.width * a.height || b.data.len() != b.width * b.height {
        return Err(crate::Error::Mismatch(
            "image buffer does not match its size".into(),
        ));
    }
    Ok(())
}

/// Both frames must have the grid's size.
pub fn check_pair(a: &Image, b: &Image, grid: &Grid) -> Result<()> {
    check_pair_sizes(a, b)?;
    if (a.width, a.height) != (grid.image_width, grid.image_height) {
        return Err(crate::Error::Mismatch(format!(
            "frames are {}×{} but the grid was laid on {}×{}",
            a.width, a.height, grid.image_width, grid.image_height
        )));
    }
    Ok(())
}

/// Offsets must be empty or one per window, each keeping the window inside the frame.
pub fn check_offsets(grid: &Grid, offsets: &[[i32; 2]]) -> Result<()> {
    if offsets.is_empty() {
        return Ok(());
    }
    if offsets.len() != grid.len() {
        return Err(crate::Error::Mismatch(format!(
            "{} window offsets for {} windows",
            offsets.len(),
            grid.len()
        )));
    }
    for (k, o) in offsets.iter().enumerate() {
        let (c0, r0) = grid.window_origin(k);
        let (x, y) = (c0 as i64 + o[0] as i64, r0 as i64 + o[1] as i64);
        if x < 0
            || y < 0
            || x as usize + grid.window_x > grid.image_width
            || y as usize + grid.window_y > grid.image_height
        {
            return Err(crate::Error::Mismatch(format!(
                "offset {o:?} moves window {k} outside the frame"
            )));
        }
    }
    Ok(())
}
