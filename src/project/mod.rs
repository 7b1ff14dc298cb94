//! A project file (TOML) describes a whole time series: which frames, how they pair, how each
//! pair is correlated and post-processed, and where the results go. `tecpiv init` writes a
//! commented [`TEMPLATE`]; `tecpiv run` reads it with [`Project::load`].
//!
//! Every key has a default except the images and the window (or passes). Unknown keys and bad
//! values are errors naming the file, the line and the key (`piv.step`), so that a typo never
//! silently falls back to a default on a batch of hundreds of frames.

mod file;
mod images;
pub(crate) mod keys;
mod region;

pub use file::PairingMode;
pub use images::natural_cmp;
pub use region::{FollowRegion, StaticMask};

use crate::correlate::multipass::{self, MultipassSettings};
use crate::correlate::CorrelationSettings;
use crate::enhance::{EnhanceSettings, TemporalSource};
use crate::error::{Error, Result};
use crate::grid::{GridSpec, Roi};
use crate::output::Format;
use crate::pipeline::{CalibrationUse, PairSettings};
use crate::postprocess::PostSettings;
use crate::validate::ValidationSettings;
use file::{PivSection, ProjectFile, Size};
use std::path::{Path, PathBuf};

/// The commented project template written by `tecpiv init`; it runs as is on TIFF frames in
/// `frames/` beside it.
pub const TEMPLATE: &str = include_str!("template.toml");

/// How frames are paired, after `skip` has thinned the series to every (skip+1)-th frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pairing {
    /// (f0, f1), (f1, f2), …: each frame serves two pairs; the pairs form a chain.
    Consecutive { skip: usize },
    /// (r, f) for every used frame f after r: displacements relative to one frame.
    Reference { frame: usize, skip: usize },
}

/// One pair of the series by frame indices (positions in [`Project::frames`]), A before B.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Pair {
    pub a: usize,
    pub b: usize,
}

/// Where and how results are written.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputSettings {
    /// Output directory, resolved against the project file's directory.
    pub directory: PathBuf,
    /// Format of the per-pair files.
    pub format: Format,
    /// A series NetCDF of all pairs after the batch.
    pub series: bool,
    /// Cumulative displacement and finite strain in the series (implies `series`).
    pub cumulative: bool,
}

/// A checked project: frames resolved, settings ready for the pair pipeline.
#[derive(Clone, Debug, PartialEq)]
pub struct Project {
    /// The project file itself.
    pub path: PathBuf,
    pub frames: Vec<PathBuf>,
    pub pairing: Pairing,
    /// Time between consecutive frames (s).
    pub dt: Option<f64>,
    /// Settings of every pair (`dt` is set per pair by [`Project::pair_settings`]).
    pub settings: PairSettings,
    /// Static mask of every pair's field (`[mask]`), applied before post-processing.
    pub mask: Option<StaticMask>,
    /// Region of interest that follows the model (`[roi]`), applied in the series.
    pub roi: Option<FollowRegion>,
    pub output: OutputSettings,
}

impl Project {
    /// Reads and checks the project file at `path`.
    pub fn load(path: &Path) -> Result<Project> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Project::parse(&text, path)
    }

    /// Checks the project text `text` as if read from `path` (relative names resolve against
    /// its directory).
    pub fn parse(text: &str, path: &Path) -> Result<Project> {
        let raw: ProjectFile =
            toml::from_str(text).map_err(|e| Error::Settings(keys::describe(path, text, &e)))?;
        // Empty for a file in the working directory: names then stay as written.
        let base = path.parent().unwrap_or(Path::new(""));
        let bad = |key: &str, reason: String| {
            Error::Settings(format!("{}: key `{key}`: {reason}", path.display()))
        };

        let frames = match (&raw.images.glob, &raw.images.list) {
            (Some(pattern), None) => images::expand_glob(path, base, pattern)?,
            (None, Some(list)) => list.iter().map(|p| images::resolve(base, p)).collect(),
            (Some(_), Some(_)) => {
                return Err(bad(
                    "images",
                    "give either `glob` or `list`, not both".into(),
                ))
            }
            (None, None) => {
                return Err(bad(
                    "images",
                    "needs `glob` (e.g. \"frames/*.tif\") or `list`".into(),
                ))
            }
        };
        if frames.len() < 2 {
            return Err(bad(
                "images",
                format!("a series needs at least 2 frames, found {}", frames.len()),
            ));
        }

        let p = &raw.pairing;
        let pairing = match (p.mode, p.reference) {
            (PairingMode::Consecutive, None) => Pairing::Consecutive { skip: p.skip },
            (PairingMode::Consecutive, Some(_)) => {
                return Err(bad(
                    "pairing.reference",
                    "only used with mode = \"reference\"".into(),
                ))
            }
            (PairingMode::Reference, None) => {
                return Err(bad(
                    "pairing.reference",
                    "mode = \"reference\" needs the index of the reference frame".into(),
                ))
            }
            (PairingMode::Reference, Some(r)) if r >= frames.len() => {
                return Err(bad(
                    "pairing.reference",
                    format!(
                        "frame {r} does not exist: the series has frames 0 to {}",
                        frames.len() - 1
                    ),
                ))
            }
            (PairingMode::Reference, Some(frame)) => Pairing::Reference {
                frame,
                skip: p.skip,
            },
        };

        if let Some(dt) = raw.dt.filter(|dt| !(dt.is_finite() && *dt > 0.0)) {
            return Err(bad(
                "dt",
                format!("{dt} must be a positive number of seconds"),
            ));
        }

        let mut enhance = raw.enhance;
        temporal_settings(&mut enhance, base, frames.len(), &bad)?;
        let (grid, multipass) = piv_settings(&raw.piv, &bad)?;
        if let Some(d) = &raw.derivatives {
            for (key, value) in [
                ("derivatives.scale_px_per_mm", d.scale_px_per_mm),
                ("derivatives.dt", d.dt),
            ] {
                if let Some(x) = value.filter(|x| !(x.is_finite() && *x > 0.0)) {
                    return Err(bad(key, format!("{x} must be a positive number")));
                }
            }
        }
        let piv = &raw.piv;
        let settings = PairSettings {
            grid,
            multipass,
            correlation: CorrelationSettings {
                subpixel: piv.subpixel,
                peak_exclusion: piv.peak_exclusion,
                window_offset: piv.window_offset,
                max_shift: 0,
                ..CorrelationSettings::default()
            },
            enhance,
            post: PostSettings {
                validation: ValidationSettings {
                    filters: raw.filters.clone(),
                },
                replacement: raw.replacement,
                smoothing: raw.smoothing,
                derivatives: raw.derivatives,
            },
            dt: None,
            calibration: raw.calibration.clone().map(|c| CalibrationUse {
                file: images::resolve(base, &c.file),
                ..c
            }),
            uniform_px_per_mm: None,
        };
        settings
            .check()
            .map_err(|e| Error::Settings(format!("{}: {}", path.display(), strip(&e))))?;

        let mask = raw
            .mask
            .as_ref()
            .map(|m| region::mask(m, base, &bad))
            .transpose()?;
        let roi = raw
            .roi
            .as_ref()
            .map(|r| region::follow(r, &bad))
            .transpose()?;
        let o = &raw.output;
        let format: Format = o
            .format
            .parse()
            .map_err(|e: Error| bad("output.format", strip(&e)))?;
        // The followed region is applied where the series is built (pairs in time order).
        let series = o.series || o.cumulative || roi.is_some();
        if series && !matches!(format, Format::NetCdf | Format::Csv) {
            return Err(bad(
                "output.format",
                format!(
                    "the series is made from the per-pair files, which must be netcdf or csv \
                     to be read back (not {})",
                    o.format
                ),
            ));
        }
        if o.cumulative && matches!(pairing, Pairing::Reference { .. }) {
            return Err(bad(
                "output.cumulative",
                "pairs with a fixed reference frame are already cumulative; \
                 cumulative sums need mode = \"consecutive\""
                    .into(),
            ));
        }
        if roi.is_some() && matches!(pairing, Pairing::Reference { .. }) {
            return Err(bad(
                "roi.follow",
                "a region is advected pair after pair, which needs mode = \"consecutive\"".into(),
            ));
        }
        let project = Project {
            path: path.to_path_buf(),
            frames,
            pairing,
            dt: raw.dt,
            settings,
            mask,
            roi,
            output: OutputSettings {
                directory: images::resolve(base, &o.directory),
                format,
                series,
                cumulative: o.cumulative,
            },
        };
        if project.pairs().is_empty() {
            return Err(bad(
                "pairing",
                format!("no pair can be formed from {} frames", project.frames.len()),
            ));
        }
        Ok(project)
    }

    /// Every pair of the series, in time order.
    pub fn pairs(&self) -> Vec<Pair> {
        let n = self.frames.len();
        match self.pairing {
            Pairing::Consecutive { skip } => {
                let used: Vec<usize> = (0..n).step_by(skip + 1).collect();
                used.windows(2).map(|w| Pair { a: w[0], b: w[1] }).collect()
            }
            Pairing::Reference { frame, skip } => (frame + skip + 1..n)
                .step_by(skip + 1)
                .map(|b| Pair { a: frame, b })
                .collect(),
        }
    }

    /// Time between the frames of `pair` (s), when `dt` is known.
    pub fn pair_dt(&self, pair: Pair) -> Option<f64> {
        self.dt.map(|dt| dt * (pair.b - pair.a) as f64)
    }

    /// The settings of `pair`: the project's, with its time between frames.
    pub fn pair_settings(&self, pair: Pair) -> PairSettings {
        PairSettings {
            dt: self.pair_dt(pair),
            ..self.settings.clone()
        }
    }
}

/// The temporal background's file resolved against the project's directory, and its frame
/// span and memory checked against the series.
fn temporal_settings(
    enhance: &mut EnhanceSettings,
    base: &Path,
    frames: usize,
    bad: &dyn Fn(&str, String) -> Error,
) -> Result<()> {
    let computed = match &mut enhance.temporal_background {
        Some(TemporalSource::File(p)) => {
            *p = images::resolve(base, p);
            false
        }
        Some(TemporalSource::Computed(_)) => true,
        None => false,
    };
    for (key, given) in [
        ("enhance.temporal_frames", enhance.temporal_frames.is_some()),
        (
            "enhance.temporal_memory_mib",
            enhance.temporal_memory_mib.is_some(),
        ),
    ] {
        if given && !computed {
            return Err(bad(
                key,
                "only used with temporal_background = \"min\", \"mean\" or \"median\"".into(),
            ));
        }
    }
    if let Some(span) = enhance.temporal_frames {
        span.frames(frames)
            .map_err(|e| bad("enhance.temporal_frames", strip(&e)))?;
    }
    if enhance.temporal_memory_mib == Some(0) {
        return Err(bad(
            "enhance.temporal_memory_mib",
            "must be a positive number of MiB".into(),
        ));
    }
    Ok(())
}

/// The grid (and multi-pass settings) of the `[piv]` section.
fn piv_settings(
    piv: &PivSection,
    bad: &dyn Fn(&str, String) -> Error,
) -> Result<(GridSpec, Option<MultipassSettings>)> {
    let positive = |key: &str, Size(x, y): Size| {
        if x == 0 || y == 0 {
            Err(bad(key, "sizes must be positive numbers of pixels".into()))
        } else {
            Ok((x, y))
        }
    };
    if let Some(o) = piv
        .overlap
        .filter(|o| !(o.is_finite() && (0.0..100.0).contains(o)))
    {
        return Err(bad(
            "piv.overlap",
            format!("{o} must be a percentage, 0 ≤ overlap < 100"),
        ));
    }
    if piv.step.is_some() && piv.overlap.is_some() {
        return Err(bad(
            "piv.overlap",
            "give either `step` or `overlap`, not both".into(),
        ));
    }
    let roi = match piv.roi {
        Some([x0, y0, x1, y1]) if x0 >= x1 || y0 >= y1 => {
            return Err(bad(
                "piv.roi",
                format!("[{x0}, {y0}, {x1}, {y1}] must be [x0, y0, x1, y1] with x0 < x1, y0 < y1"),
            ))
        }
        Some([x0, y0, x1, y1]) => Some(Roi { x0, y0, x1, y1 }),
        None => None,
    };
    let step_of = |w: usize, key: &str| match piv.overlap {
        Some(o) => GridSpec::step_from_overlap(w, o).map_err(|e| bad(key, strip(&e))),
        None => Ok((w / 4).max(1)),
    };
    if piv.repeat_tolerance.is_nan() || piv.repeat_tolerance < 0.0 {
        return Err(bad(
            "piv.repeat_tolerance",
            format!("{} must be ≥ 0", piv.repeat_tolerance),
        ));
    }
    match &piv.passes {
        Some(_) if piv.window.is_some() || piv.step.is_some() => Err(bad(
            "piv.passes",
            "with passes, give each pass's window (and step) there, not `window`/`step`".into(),
        )),
        Some(items) if items.is_empty() => Err(bad("piv.passes", "needs at least one pass".into())),
        Some(items) => {
            if items.iter().any(|it| it.window == 0 || it.step == Some(0)) {
                return Err(bad(
                    "piv.passes",
                    "windows and steps must be positive numbers of pixels".into(),
                ));
            }
            let items: Vec<_> = items.iter().map(|it| (it.window, it.step)).collect();
            let passes = multipass::schedule(&items, piv.predictors, |w| {
                let s = step_of(w, "piv.passes")?;
                if s == 0 {
                    return Err(bad(
                        "piv.passes",
                        "windows and steps must be positive numbers of pixels".into(),
                    ));
                }
                Ok(s)
            })?;
            let last = *passes.last().expect("non-empty");
            let grid = GridSpec {
                window_x: last.window.0,
                window_y: last.window.1,
                step_x: last.step.0,
                step_y: last.step.1,
                roi,
            };
            let m = MultipassSettings {
                passes,
                deformation: piv.deform,
                interpolation: piv.interpolation,
                max_repeats: piv.max_repeats,
                tolerance: piv.repeat_tolerance,
                smooth_predictor: piv.smooth_predictor,
                refine_max_shift: piv.peak_radius,
                roi,
                jump_threshold: piv.jump_threshold,
                predictor_lowpass: piv.predictor_lowpass,
                hart: piv.hart,
                predictor_denoise: piv.predictor_denoise,
                noise_gate: piv.noise_gate,
                window_weight: piv
                    .window_weight
                    .unwrap_or(multipass::DEFAULT_WINDOW_WEIGHT),
                deform_predictor_step: piv.deform_predictor_step,
                ..MultipassSettings::default()
            };
            Ok((grid, Some(m)))
        }
        None if piv.window_weight.is_some() => Err(bad(
            "piv.window_weight",
            "weights the refinement passes of a multi-pass: give `passes`".into(),
        )),
        None if piv.deform_predictor_step != multipass::DEFAULT_DEFORM_PREDICTOR_STEP => Err(bad(
            "piv.deform_predictor_step",
            "resamples the predictor of a multi-pass: give `passes`".into(),
        )),
        None => {
            let window = piv.window.ok_or_else(|| {
                bad(
                    "piv.window",
                    "missing: give the window size (e.g. 64) or `passes`".into(),
                )
            })?;
            let (wx, wy) = positive("piv.window", window)?;
            let (sx, sy) = match piv.step {
                Some(s) => positive("piv.step", s)?,
                None => (step_of(wx, "piv.overlap")?, step_of(wy, "piv.overlap")?),
            };
            Ok((
                GridSpec {
                    window_x: wx,
                    window_y: wy,
                    step_x: sx,
                    step_y: sy,
                    roi,
                },
                None,
            ))
        }
    }
}

/// The message of a settings error without its "invalid setting: " prefix, for re-wrapping.
fn strip(e: &Error) -> String {
    match e {
        Error::Settings(m) => m.clone(),
        other => other.to_string(),
    }
}
