//! One image pair from frames in memory to a finished field: enhancement, grid, (multi-pass)
//! correlation, post-processing, provenance. `tecpiv piv` runs it once; a batch makes one
//! [`Pipeline`] (which loads the calibration once) and runs [`Pipeline::process`] per pair.

use crate::calibration::{self, physical, Calibration, PixelSpace};
use crate::correlate::multipass::{self, MultipassSettings};
use crate::correlate::{self, CorrelationSettings, Engine};
use crate::enhance::EnhanceSettings;
use crate::error::{Error, Result};
use crate::field::VectorField;
use crate::grid::{Grid, GridSpec};
use crate::image::Image;
use crate::limits;
use crate::postprocess::{PostReport, PostSettings};
use crate::stages;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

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
    /// Calibration to physical units (mm, y up), when one is used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<CalibrationUse>,
    /// Pixels per mm of a uniform scale without a calibration file (`piv --scale`): the field
    /// comes out in mm on the image's axes turned y up, as with a `calibrate --distance` file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uniform_px_per_mm: Option<f64>,
}

/// A calibration file and how a pair uses it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationUse {
    /// TOML written by `tecpiv calibrate`.
    pub file: PathBuf,
    /// Rectify both frames before correlation; otherwise correlate the frames as taken and
    /// map the vectors through the calibration.
    #[serde(default)]
    pub rectify: bool,
    /// Interpolation of the rectified frames.
    #[serde(default = "bicubic")]
    pub interpolation: calibration::Interpolation,
}

fn bicubic() -> calibration::Interpolation {
    calibration::Interpolation::Bicubic
}

impl PairSettings {
    /// Rejects settings that cannot work before any image is read.
    pub fn check(&self) -> Result<()> {
        self.enhance.check()?;
        self.post.check()?;
        if let Some(bg) = self.enhance.background {
            limits::check_background(bg.window, bg.sigma)?;
        }
        match &self.multipass {
            Some(m) => {
                m.check()?;
                for p in &m.passes {
                    limits::check_window("pass window", p.window.0, p.window.1)?;
                }
            }
            None => limits::check_window("window", self.grid.window_x, self.grid.window_y)?,
        }
        if let Some(s) = self
            .uniform_px_per_mm
            .filter(|s| !(s.is_finite() && *s > 0.0))
        {
            return Err(Error::Settings(format!(
                "--scale {s}: pixels per mm must be a positive number"
            )));
        }
        if let (Some(s), Some(using)) = (self.uniform_px_per_mm, &self.calibration) {
            return Err(Error::Settings(format!(
                "--scale {s} px/mm and the calibration {} both set the units: give one",
                using.file.display()
            )));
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

/// One pair's processing, set up once for many pairs: settings checked, calibration loaded.
#[derive(Clone, Debug)]
pub struct Pipeline {
    settings: PairSettings,
    /// With a calibration: the settings of the pixel half, derivatives left to the physical
    /// half (they are taken in board axes there).
    pixel_settings: PairSettings,
    calibration: Option<Calibration>,
}

impl Pipeline {
    /// Checks the settings and loads the calibration they name (errors name the file).
    pub fn new(settings: PairSettings) -> Result<Pipeline> {
        settings.check()?;
        let calibration = match &settings.calibration {
            Some(using) => {
                let scale = settings
                    .post
                    .derivatives
                    .as_ref()
                    .and_then(|d| d.scale_px_per_mm);
                if let Some(scale) = scale {
                    return Err(Error::Settings(format!(
                        "a pixel scale ({scale} px/mm) and the calibration {} both set the \
                         units: give one",
                        using.file.display()
                    )));
                }
                Some(calibration::load(&using.file)?)
            }
            None => None,
        };
        let mut pixel_settings = settings.clone();
        if calibration.is_some() || settings.uniform_px_per_mm.is_some() {
            pixel_settings.post.derivatives = None;
        }
        Ok(Pipeline {
            settings,
            pixel_settings,
            calibration,
        })
    }

    pub fn settings(&self) -> &PairSettings {
        &self.settings
    }

    pub fn calibration(&self) -> Option<&Calibration> {
        self.calibration.as_ref()
    }

    /// Rejects a frame `name` of `width`×`height` px that the calibration was not made for,
    /// or that the windows do not fit once rectified.
    pub fn check_frame(&self, width: usize, height: usize, name: &str) -> Result<()> {
        let (Some(cal), Some(using)) = (&self.calibration, &self.settings.calibration) else {
            return self.settings.check_frame_size(width, height, name);
        };
        if (width, height) != (cal.image_width, cal.image_height) {
            return Err(Error::Mismatch(format!(
                "{name} is {width}×{height} px but the calibration {} was made from {}×{} px \
                 images",
                using.file.display(),
                cal.image_width,
                cal.image_height
            )));
        }
        if using.rectify {
            let what = format!("{name} rectified with {}", using.file.display());
            self.settings
                .check_frame_size(cal.output.width, cal.output.height, &what)
        } else {
            self.settings.check_frame_size(width, height, name)
        }
    }

    /// Enhances (and rectifies) both frames, correlates and post-processes one pair; a
    /// calibrated field comes out in mm (y up) with derivatives in board axes. The field
    /// carries the settings in its provenance (input files are the caller's to name).
    pub fn process(
        &self,
        engine: &dyn Engine,
        (a, b): (&Image, &Image),
    ) -> Result<(VectorField, PostReport)> {
        let (mut field, mut report) = self.process_pixels(engine, (a, b))?;
        self.to_physical(&mut field, &mut report)?;
        Ok((field, report))
    }

    /// The pixel half of [`Pipeline::process`]: rectification when asked, enhancement,
    /// correlation, validation, replacement and smoothing; with a calibration, derivatives are
    /// left to [`Pipeline::to_physical`]. For work that needs pixel displacements first
    /// (accumulating a series), then converting.
    pub fn process_pixels(
        &self,
        engine: &dyn Engine,
        (a, b): (&Image, &Image),
    ) -> Result<(VectorField, PostReport)> {
        let settings = &self.settings;
        let (Some(cal), Some(using)) = (&self.calibration, &settings.calibration) else {
            let (mut field, report) = process_pixels(engine, (a, b), &self.pixel_settings)?;
            field.provenance.settings = toml::to_string(settings).unwrap_or_default();
            return Ok((field, report));
        };
        let (ra, rb);
        let (a, b) = if using.rectify {
            ra = rectified(cal, a, using)?;
            rb = rectified(cal, b, using)?;
            (&ra, &rb)
        } else {
            (a, b)
        };
        let (mut field, report) = process_pixels(engine, (a, b), &self.pixel_settings)?;
        field.provenance.settings = toml::to_string(settings).unwrap_or_default();
        field.stages =
            stages::describe(settings, engine.placement(a.width, a.height), using.rectify);
        Ok((field, report))
    }

    /// Converts a pixel field from [`Pipeline::process_pixels`] to mm on the board and adds
    /// the derivatives in board axes; nothing to do without a calibration.
    pub fn to_physical(&self, field: &mut VectorField, report: &mut PostReport) -> Result<()> {
        match (&self.calibration, &self.settings.calibration) {
            (Some(cal), Some(using)) => {
                let space = if using.rectify {
                    PixelSpace::Rectified
                } else {
                    PixelSpace::Source
                };
                cal.to_physical_in(field, space)?;
                if let Some(n) = cal.vectors_outside_board(field).filter(|&n| n > 0) {
                    let file = using.file.display();
                    eprintln!(
                        "warning: {n} of {} vectors lie outside the board area of the \
                         calibration {file}, where its map is extrapolated",
                        field.len()
                    );
                    let note = format!(
                        "\n[board_area]\ncalibration = {:?}\nvectors_outside = {n}\n",
                        file.to_string()
                    );
                    field.provenance.settings.push_str(&note);
                }
            }
            _ => match self.settings.uniform_px_per_mm {
                Some(s) => {
                    let (w, h) = (field.grid.image_width, field.grid.image_height);
                    Calibration::from_scale(s, w, h)?.to_physical_in(field, PixelSpace::Source)?;
                }
                None => return Ok(()),
            },
        }
        if let Some(d) = &self.settings.post.derivatives {
            physical::physical_derivatives_with(field, d.dt, d.scheme)?;
            report.derivatives = crate::derivatives::NAMES.to_vec();
        }
        Ok(())
    }
}

/// `image` rectified for `using`, an error naming the calibration file if it does not fit.
fn rectified(cal: &Calibration, image: &Image, using: &CalibrationUse) -> Result<Image> {
    cal.rectify(image, using.interpolation)
        .map_err(|e| match e {
            Error::Mismatch(m) => Error::Mismatch(format!("{}: {m}", using.file.display())),
            other => other,
        })
}

/// The pixel pipeline: enhancement (where the engine correlates), correlation, post-processing, Δt and provenance.
fn process_pixels(
    engine: &dyn Engine,
    (a, b): (&Image, &Image),
    settings: &PairSettings,
) -> Result<(VectorField, PostReport)> {
    let mut field = engine.with_enhanced((a, b), &settings.enhance, &mut |a, b| match &settings
        .multipass
    {
        Some(m) => Ok(multipass::run(engine, a, b, m, &settings.correlation)?.0),
        None => correlate::run(
            engine,
            a,
            b,
            &Grid::new(&settings.grid, a.width, a.height)?,
            &settings.correlation,
        ),
    })?;
    let report = settings.post.apply(&mut field)?;
    field.delta_t = settings.dt;
    field.provenance.settings = toml::to_string(settings).unwrap_or_default();
    field.stages = stages::describe(settings, engine.placement(a.width, a.height), false);
    Ok((field, report))
}
