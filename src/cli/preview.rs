//! `tecpiv preview FRAME -o OUT.png [--project P.toml | piv options]`: frame A after the
//! pre-processing chain with the grid, ROI, static mask and followed region over it.

use super::piv::{EnhanceArgs, PassArgs, WindowArgs};
use super::ExitCode;
use crate::batch::masks::Masker;
use crate::error::{Error, Result};
use crate::grid::{Grid, GridSpec};
use crate::image::Image;
use crate::image_io::read_image_as;
use crate::pipeline::PairSettings;
use crate::project::{FollowRegion, Project};
use crate::render::preview::{preview, Layers};
use std::path::{Path, PathBuf};

/// Draw frame A as the correlation sees it, with the interrogation grid, the region of
/// interest, the static mask and the followed region, and count the vectors.
#[derive(clap::Args, Debug, Clone)]
pub struct PreviewArgs {
    /// Frame A (TIFF, PNG, JPEG, BMP, PGM, DNG).
    pub frame: PathBuf,
    /// Output figure (.png).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Project file whose [enhance], [piv], [mask], [roi] and [calibration] are drawn (instead
    /// of the options below).
    #[arg(long, value_name = "P.toml")]
    pub project: Option<PathBuf>,
    #[command(flatten)]
    pub window: WindowArgs,
    #[command(flatten)]
    pub passes: PassArgs,
    #[command(flatten)]
    pub enhance: EnhanceArgs,
}

/// The grid of the last pass of `settings` on a `width × height` frame.
pub fn final_grid(settings: &PairSettings, width: usize, height: usize) -> Result<Grid> {
    let spec = match &settings.multipass {
        Some(m) => {
            let last = m
                .passes
                .last()
                .ok_or_else(|| Error::Settings("multi-pass settings without a pass".into()))?;
            GridSpec {
                window_x: last.window.0,
                window_y: last.window.1,
                step_x: last.step.0,
                step_y: last.step.1,
                roi: m.roi,
            }
        }
        None => settings.grid,
    };
    Grid::new(&spec, width, height)
}

/// `path` as the correlation sees it with `settings`: rectified when the calibration says so,
/// then through the pre-processing chain (without the temporal background, which only a run
/// over the series makes).
pub fn seen_frame(path: &Path, settings: &PairSettings) -> Result<Image> {
    let mut frame = read_image_as(path, settings.enhance.grey)?;
    if let Some(using) = settings.calibration.as_ref().filter(|c| c.rectify) {
        frame = crate::calibration::load(&using.file)?.rectify(&frame, using.interpolation)?;
    }
    let mut enhance = settings.enhance.clone();
    if enhance.temporal_background.take().is_some() {
        eprintln!("preview: the temporal background is made by `tecpiv run`; not subtracted here");
        enhance.temporal_frames = None;
        enhance.temporal_memory_mib = None;
    }
    if enhance.is_identity() {
        Ok(frame)
    } else {
        crate::enhance::apply(&frame, &enhance)
    }
}

impl PreviewArgs {
    /// Options of `tecpiv piv` given together with --project.
    fn piv_options_given(&self) -> bool {
        let w = &self.window;
        let e = &self.enhance;
        w.step.is_some()
            || w.overlap.is_some()
            || w.roi.is_some()
            || self.passes.passes.is_some()
            || e.pre.is_some()
            || e.invert
            || e.normalize
            || e.background.is_some()
    }
}

pub fn run(args: &PreviewArgs) -> Result<ExitCode> {
    let (settings, project) = match &args.project {
        Some(p) => {
            if args.piv_options_given() {
                return Err(Error::Settings(format!(
                    "--project {} sets the grid and the pre-processing: leave out the piv \
                     options",
                    p.display()
                )));
            }
            let project = Project::load(p)?;
            (project.settings.clone(), Some(project))
        }
        None => {
            let multipass = args.passes.settings(args.window.overlap, args.window.roi)?;
            let settings = PairSettings {
                grid: args.window.spec()?,
                multipass,
                correlation: Default::default(),
                enhance: args.enhance.settings(),
                post: Default::default(),
                dt: None,
                calibration: None,
                uniform_px_per_mm: None,
            };
            settings.check()?;
            (settings, None)
        }
    };
    let seen = seen_frame(&args.frame, &settings)?;
    let grid = final_grid(&settings, seen.width, seen.height)
        .map_err(|e| Error::Settings(format!("{}: {e}", args.frame.display())))?;
    let mut masker = project
        .as_ref()
        .and_then(|p| p.mask.as_ref())
        .map(Masker::new)
        .transpose()?;
    let mask = match masker.as_mut() {
        Some(m) => Some(m.pixels(seen.width, seen.height)?.clone()),
        None => None,
    };
    let max_fraction = project
        .as_ref()
        .and_then(|p| p.mask.as_ref())
        .map_or(0.5, |m| m.max_fraction);
    let follow = project
        .as_ref()
        .and_then(|p| p.roi.as_ref())
        .map(|r| match r {
            FollowRegion::Rectangle([x0, y0, x1, y1]) => {
                vec![(*x0, *y0), (*x1, *y0), (*x1, *y1), (*x0, *y1)]
            }
            FollowRegion::Polygon(p) => p.vertices().to_vec(),
        });
    let roi = settings
        .multipass
        .as_ref()
        .map_or(settings.grid.roi, |m| m.roi);
    let layers = Layers {
        grid,
        roi,
        mask: mask.as_ref().map(|m| (m, max_fraction)),
        follow,
    };
    let p = preview(&seen, &layers)?;
    let description = format!(
        "tecpiv {} preview {}: {}",
        crate::VERSION,
        args.frame.display(),
        p.summary(&grid)
    );
    p.canvas.write_png(&args.output, &description)?;
    println!("{}: {}", args.output.display(), p.summary(&grid));
    Ok(ExitCode::Success)
}
