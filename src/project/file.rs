//! The project file as written by people: short section and key names, defaults for
//! everything but the images and the window. [`super::Project`] checks and resolves it.

use crate::correlate::multipass::{Deformation, Interpolation, Predictors};
use crate::correlate::SubPixel;
use crate::enhance::EnhanceSettings;
use crate::pipeline::CalibrationUse;
use crate::postprocess::{DerivativeSettings, SmoothSettings};
use crate::replace::Replacement;
use crate::validate::Filter;
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::Deserialize;
use std::fmt;
use std::path::PathBuf;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProjectFile {
    pub images: ImagesSection,
    #[serde(default)]
    pub pairing: PairingSection,
    /// Calibration (file from `tecpiv calibrate`, relative to the project file).
    pub calibration: Option<CalibrationUse>,
    /// Time between consecutive frames (s).
    pub dt: Option<f64>,
    #[serde(default)]
    pub enhance: EnhanceSettings,
    pub piv: PivSection,
    #[serde(default)]
    pub filters: Vec<Filter>,
    pub replacement: Option<Replacement>,
    pub smoothing: Option<SmoothSettings>,
    pub derivatives: Option<DerivativeSettings>,
    /// Static mask of every pair's field.
    pub mask: Option<MaskSection>,
    /// A region of interest that follows the model through the series.
    pub roi: Option<RoiSection>,
    #[serde(default)]
    pub output: OutputSection,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaskSection {
    /// Mask image (non-zero pixels masked), relative to the project file.
    pub image: Option<PathBuf>,
    /// `x0,y0;x1,y1;…` in pixels: the pixels inside are masked.
    pub polygon: Option<String>,
    /// Mask the pixels outside the polygon instead (the polygon is the model's outline).
    #[serde(default)]
    pub outside: bool,
    /// A vector is masked when more than this fraction of its window is.
    #[serde(default = "default_max_fraction")]
    pub max_fraction: f64,
}

fn default_max_fraction() -> f64 {
    0.5
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FollowKind {
    /// Edges moved by the mean displacement normal to them (TecPIV).
    Rectangle,
    /// Vertices tracked as material points.
    Polygon,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoiSection {
    pub follow: FollowKind,
    /// `[x0, y0, x1, y1]` in pixels, with `follow = "rectangle"`.
    pub rectangle: Option<[f64; 4]>,
    /// `x0,y0;x1,y1;…` in pixels, with `follow = "polygon"`.
    pub polygon: Option<String>,
    /// Longest polygon edge (px) before vertices are inserted, so the outline can bend.
    pub max_edge: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImagesSection {
    pub glob: Option<String>,
    pub list: Option<Vec<PathBuf>>,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PairingMode {
    /// Each frame with the next one used: a chain, as cumulative displacement needs.
    #[default]
    Consecutive,
    /// A fixed reference frame with every later frame used.
    Reference,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairingSection {
    #[serde(default)]
    pub mode: PairingMode,
    /// Frames left out between two frames used.
    #[serde(default)]
    pub skip: usize,
    /// Index (from 0, in the order of the images) of the reference frame.
    pub reference: Option<usize>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PivSection {
    pub window: Option<Size>,
    pub step: Option<Size>,
    pub overlap: Option<f64>,
    pub roi: Option<[usize; 4]>,
    pub passes: Option<Vec<PassItem>>,
    #[serde(default = "default_subpixel")]
    pub subpixel: SubPixel,
    #[serde(default = "default_peak_exclusion")]
    pub peak_exclusion: usize,
    #[serde(default)]
    pub window_offset: bool,
    #[serde(default)]
    pub predictors: Predictors,
    #[serde(default = "default_deform")]
    pub deform: Deformation,
    #[serde(default = "default_interpolation")]
    pub interpolation: Interpolation,
    #[serde(default = "default_max_repeats")]
    pub max_repeats: usize,
    #[serde(default = "default_repeat_tolerance")]
    pub repeat_tolerance: f64,
    #[serde(default)]
    pub smooth_predictor: bool,
    #[serde(default)]
    pub peak_radius: usize,
    #[serde(default = "default_jump_threshold")]
    pub jump_threshold: f64,
    #[serde(default)]
    pub predictor_lowpass: f64,
    #[serde(default)]
    pub hart: crate::correlate::hart::HartCorrection,
    #[serde(default = "default_predictor_denoise")]
    pub predictor_denoise: f64,
    #[serde(default = "default_noise_gate")]
    pub noise_gate: f64,
    /// Weighting of the refinement passes' windows (default: the library's).
    pub window_weight: Option<crate::correlate::WindowWeight>,
    /// Step (px) of the deformation's predictor grid at the final window (0: the pass's own).
    #[serde(default = "default_deform_predictor_step")]
    pub deform_predictor_step: usize,
}

fn default_deform_predictor_step() -> usize {
    crate::correlate::multipass::DEFAULT_DEFORM_PREDICTOR_STEP
}

fn default_predictor_denoise() -> f64 {
    crate::correlate::multipass::DEFAULT_PREDICTOR_DENOISE
}

fn default_noise_gate() -> f64 {
    crate::correlate::multipass::DEFAULT_NOISE_GATE
}

fn default_jump_threshold() -> f64 {
    crate::correlate::multipass::DEFAULT_JUMP_THRESHOLD
}

fn default_subpixel() -> SubPixel {
    SubPixel::Gauss3
}
fn default_peak_exclusion() -> usize {
    2
}
fn default_deform() -> Deformation {
    Deformation::SecondFrame
}
fn default_interpolation() -> Interpolation {
    Interpolation::Bspline
}
fn default_max_repeats() -> usize {
    2
}
fn default_repeat_tolerance() -> f64 {
    0.025
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    #[serde(default = "default_directory")]
    pub directory: PathBuf,
    #[serde(default = "default_format")]
    pub format: String,
    /// Write a series NetCDF (dims t, y, x) of all pairs after the batch.
    #[serde(default)]
    pub series: bool,
    /// Add Eulerian/Lagrangian cumulative displacement and finite strain to the series.
    #[serde(default)]
    pub cumulative: bool,
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection {
            directory: default_directory(),
            format: default_format(),
            series: false,
            cumulative: false,
        }
    }
}

fn default_directory() -> PathBuf {
    PathBuf::from("results")
}
fn default_format() -> String {
    "netcdf".into()
}

/// A size in pixels: `64` or `[64, 32]` (x, y).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Size(pub usize, pub usize);

impl<'de> Deserialize<'de> for Size {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Size;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a size in pixels: an integer such as 64, or [x, y] such as [64, 32]")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Size, E> {
                let n = usize::try_from(v).map_err(|_| E::custom(format!("{v} is negative")))?;
                Ok(Size(n, n))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Size, E> {
                Ok(Size(v as usize, v as usize))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Size, A::Error> {
                let x: usize = seq
                    .next_element()?
                    .ok_or_else(|| de::Error::invalid_length(0, &self))?;
                let y: usize = seq
                    .next_element()?
                    .ok_or_else(|| de::Error::invalid_length(1, &self))?;
                if seq.next_element::<usize>()?.is_some() {
                    return Err(de::Error::invalid_length(3, &self));
                }
                Ok(Size(x, y))
            }
        }
        d.deserialize_any(V)
    }
}

/// One pass: `64` (step from `overlap`) or `[64, 16]` (window, step).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PassItem {
    pub window: usize,
    pub step: Option<usize>,
}

impl<'de> Deserialize<'de> for PassItem {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = PassItem;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a pass: a window size such as 64, or [window, step] such as [64, 16]")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<PassItem, E> {
                let window =
                    usize::try_from(v).map_err(|_| E::custom(format!("{v} is negative")))?;
                Ok(PassItem { window, step: None })
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<PassItem, E> {
                Ok(PassItem {
                    window: v as usize,
                    step: None,
                })
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<PassItem, A::Error> {
                let Size(window, step) = V2.visit_seq(seq)?;
                Ok(PassItem {
                    window,
                    step: Some(step),
                })
            }
        }
        struct V2;
        impl V2 {
            fn visit_seq<'de, A: SeqAccess<'de>>(self, seq: A) -> Result<Size, A::Error> {
                Size::deserialize(de::value::SeqAccessDeserializer::new(seq))
            }
        }
        d.deserialize_any(V)
    }
}
