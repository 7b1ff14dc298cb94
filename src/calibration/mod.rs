//! Calibration from photographs of a checkerboard, rectification, and physical units
//! (TecPIV §3.2.1, and a camera model beyond it).
//!
//! 1. [`detection`] finds the board's corners with sub-pixel accuracy (chessboard or ChArUco)
//!    and gives each its board position in mm (x right, y up).
//! 2. [`models`] fits maps between image and board: a homography, polynomials of degree 2–4,
//!    a homography followed by a polynomial, or the [`camera`] model (Zhang's method with
//!    radial and tangential distortion, from one or more views). Errors are 1.96·σ per axis in
//!    px and mm; `best` keeps the method with the lowest.
//! 3. The output grid has the image scale measured at the board centre (px/mm); [`rectify`]
//!    resamples images onto it; [`physical`] turns vector positions and displacements into mm.
//! 4. A [`Calibration`] holds everything and is saved as TOML ([`Calibration::save`],
//!    [`load`]).

pub mod board;
pub mod board_area;
pub mod camera;
pub mod detection;
pub mod distance;
pub mod figure;
pub mod homography;
pub mod inverse;
mod lm;
pub mod models;
mod persist;
pub mod physical;
pub mod polynomial;
pub mod rectify;
pub mod refine;

pub use board::Board;
pub use camera::{CameraFit, CameraOptions, Intrinsics, Pose};
pub use detection::{detect_board, Corner, Detection};
pub use distance::ReferenceDistance;
pub use models::{FitErrors, Method, Model};
pub use persist::load;
pub use physical::PixelSpace;
pub use rectify::{Interpolation, OutputGrid, Rectifier};

use crate::error::{Error, Result};
use crate::image::Image;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Which part of the board plane the rectified images cover.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Extent {
    /// The whole image for maps valid everywhere (homography, camera), the board otherwise.
    #[default]
    Auto,
    /// The board's corners plus a margin of one square.
    Board,
    /// Everything the image sees (limited to four times the source's pixel count).
    Image,
}

/// What to calibrate and how.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrateOptions {
    pub board: Board,
    /// `None` tries every method and keeps the one with the lowest error.
    pub method: Option<Method>,
    pub extent: Extent,
    /// Terms of the camera model.
    pub camera: CameraOptions,
    /// Output resolution, mm per px; default the inverse of the scale at the board centre.
    pub mm_per_px: Option<f64>,
}

impl CalibrateOptions {
    pub fn new(board: Board) -> Self {
        CalibrateOptions {
            board,
            method: None,
            extent: Extent::Auto,
            camera: CameraOptions::default(),
            mm_per_px: None,
        }
    }
}

/// How one method did (kept in the file, so that `best`'s choice can be checked).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    pub method: Method,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub errors: Option<FitErrors>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
}

/// The camera model fitted from all views, when it was.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraSummary {
    pub intrinsics: Intrinsics,
    pub views: usize,
    pub rms_px: f64,
    pub view_rms_px: Vec<f64>,
    /// One-sigma standard errors of fx, fy, cx, cy, px.
    pub std_error_px: [f64; 4],
}

/// A saved calibration: everything needed to rectify images and convert vectors, and what it
/// was made from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    pub tool_version: String,
    pub method: Method,
    /// Images the board was detected in; the first defines the board plane.
    pub source_images: Vec<String>,
    pub image_width: usize,
    pub image_height: usize,
    pub corners_found: usize,
    pub corners_expected: usize,
    /// Image scale at the board centre (mean of x and y), px/mm.
    pub px_per_mm: f64,
    pub extent: Extent,
    /// Convex hull (image px) of the corners detected in the first image: where the maps were
    /// fitted. Absent for a reference distance and in files written before it was stored.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub board_area_px: Option<Vec<[f64; 2]>>,
    /// The board photographed; none for a scale from a reference distance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub board: Option<Board>,
    /// The two points and their distance of a scale without a board.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<ReferenceDistance>,
    pub errors: FitErrors,
    pub output: OutputGrid,
    pub model: Model,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<CameraSummary>,
    #[serde(default)]
    pub candidates: Vec<Candidate>,
}

/// A calibration and the intermediate results it came from (for reports and figures).
#[derive(Clone, Debug)]
pub struct CalibrationRun {
    pub calibration: Calibration,
    /// Detections, one per image, in the order given.
    pub detections: Vec<Detection>,
    pub camera: Option<CameraFit>,
}

/// Reads the board photographs and calibrates; see [`calibrate_images`].
pub fn calibrate_files(paths: &[PathBuf], opts: &CalibrateOptions) -> Result<CalibrationRun> {
    let images: Vec<(PathBuf, Image)> = paths
        .par_iter()
        .map(|p| crate::image_io::read_image(p).map(|img| (p.clone(), img)))
        .collect::<Result<_>>()?;
    calibrate_images(&images, opts)
}

/// Detects the board in every image and fits the maps. The first image defines the board
/// plane (the one the experiment is in); further views only help the camera model.
pub fn calibrate_images(
    images: &[(PathBuf, Image)],
    opts: &CalibrateOptions,
) -> Result<CalibrationRun> {
    let Some((ref_path, ref_img)) = images.first() else {
        return Err(Error::Settings(
            "calibration needs at least one board image".into(),
        ));
    };
    for (p, img) in &images[1..] {
        if (img.width, img.height) != (ref_img.width, ref_img.height) {
            return Err(Error::Mismatch(format!(
                "board images differ in size: {} px, {} px",
                ref_img.named_size(ref_path),
                img.named_size(p)
            )));
        }
    }
    let detections: Vec<Detection> = images
        .par_iter()
        .map(|(p, img)| detect_board(img, p, &opts.board))
        .collect::<Result<_>>()?;
    let reference = &detections[0];
    let methods: Vec<Method> = match opts.method {
        Some(m) => vec![m],
        None => Method::ALL.to_vec(),
    };
    let camera = if methods.contains(&Method::Camera) {
        let worlds: Vec<Vec<[f64; 2]>> = detections.iter().map(Detection::world).collect();
        let pixels: Vec<Vec<[f64; 2]>> = detections.iter().map(Detection::pixels).collect();
        let views: Vec<camera::View> = worlds
            .iter()
            .zip(&pixels)
            .map(|(w, p)| camera::View {
                world: w,
                pixels: p,
            })
            .collect();
        camera::calibrate(&views, ref_img.width, ref_img.height, opts.camera)
    } else {
        None
    };
    let camera_free = camera.as_ref().map_or(0, |c| c.free_parameters);
    let mut candidates = Vec::new();
    let mut fitted: Vec<(Model, FitErrors)> = Vec::new();
    for &m in &methods {
        match Model::fit(m, reference, camera.as_ref(), ref_path) {
            Ok(model) => {
                let e = models::fit_errors(&model, reference, camera_free, detections.len());
                candidates.push(Candidate {
                    method: m,
                    errors: Some(e),
                    failure: None,
                });
                fitted.push((model, e));
            }
            Err(e) if opts.method.is_none() => candidates.push(Candidate {
                method: m,
                errors: None,
                failure: Some(e.to_string()),
            }),
            Err(e) => return Err(e),
        }
    }
    let (model, errors) = fitted
        .into_iter()
        .filter(|(_, e)| e.score().is_finite())
        .min_by(|a, b| a.1.score().total_cmp(&b.1.score()))
        .ok_or_else(|| {
            Error::bad_image(ref_path, "no method could be fitted to the board's corners")
        })?;
    let method = model.method();
    let centre = reference.world_centre();
    let px_per_mm = models::px_per_mm(&model, centre);
    if !(px_per_mm.is_finite() && px_per_mm > 0.0) {
        return Err(Error::bad_image(
            ref_path,
            format!(
                "{}: the image scale at the board centre is not finite",
                method.name()
            ),
        ));
    }
    let mm_per_px = opts.mm_per_px.unwrap_or(1.0 / px_per_mm);
    let (output, extent) = output_grid(&model, reference, &opts.board, opts.extent, mm_per_px)?;
    let calibration = Calibration {
        tool_version: crate::VERSION.to_string(),
        method,
        source_images: images
            .iter()
            .map(|(p, _)| p.display().to_string())
            .collect(),
        image_width: ref_img.width,
        image_height: ref_img.height,
        corners_found: reference.corners.len(),
        corners_expected: reference.expected,
        px_per_mm,
        extent,
        board_area_px: Some(board_area::convex_hull(&reference.pixels())),
        board: Some(opts.board.clone()),
        reference: None,
        errors,
        output,
        model,
        camera: camera.as_ref().map(|c| CameraSummary {
            intrinsics: c.intrinsics,
            views: c.poses.len(),
            rms_px: c.rms_px,
            view_rms_px: c.view_rms_px.clone(),
            std_error_px: c.std_error,
        }),
        candidates,
    };
    Ok(CalibrationRun {
        calibration,
        detections,
        camera,
    })
}

/// The output grid for an extent; `Auto` and an image extent that would be unreasonably large
/// (a horizon in view) resolve to the board.
fn output_grid(
    model: &Model,
    det: &Detection,
    board: &Board,
    extent: Extent,
    mm_per_px: f64,
) -> Result<(OutputGrid, Extent)> {
    let want_image = match extent {
        Extent::Auto => model.method().extrapolates(),
        Extent::Image => true,
        Extent::Board => false,
    };
    if want_image {
        if let Some((lo, hi)) = image_footprint(model, det.width, det.height) {
            let grid = OutputGrid::covering(lo, hi, mm_per_px)?;
            if grid.width * grid.height <= 4 * det.width * det.height {
                return Ok((grid, Extent::Image));
            }
        }
    }
    let (mut lo, mut hi) = det.world_bounds();
    let margin = board.square_mm();
    lo = [lo[0] - margin, lo[1] - margin];
    hi = [hi[0] + margin, hi[1] + margin];
    Ok((OutputGrid::covering(lo, hi, mm_per_px)?, Extent::Board))
}

/// Bounding box (mm) of the board points seen along the image border; `None` if too few of
/// the border pixels map onto the plane.
fn image_footprint(model: &Model, w: usize, h: usize) -> Option<([f64; 2], [f64; 2])> {
    let (wm, hm) = ((w - 1) as f64, (h - 1) as f64);
    let n = 256;
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    let mut seen = 0;
    for k in 0..n {
        let t = k as f64 / n as f64;
        for p in [
            [t * wm, 0.0],
            [wm, t * hm],
            [wm - t * wm, hm],
            [0.0, hm - t * hm],
        ] {
            if let Some(q) = model.to_world(p) {
                // A border point that does not map back to itself lies beyond the lens model.
                let back = model.to_image(q);
                if (back[0] - p[0]).hypot(back[1] - p[1]) > 0.5 {
                    continue;
                }
                seen += 1;
                for a in 0..2 {
                    lo[a] = lo[a].min(q[a]);
                    hi[a] = hi[a].max(q[a]);
                }
            }
        }
    }
    (seen >= 2 * n).then_some((lo, hi))
}

impl Calibration {
    /// The resampler for this calibration's output grid.
    pub fn rectifier(&self) -> Rectifier {
        let map = self.model.image_mapper();
        Rectifier::new(map, self.output, self.image_width, self.image_height)
    }

    /// Rectifies one image.
    pub fn rectify(&self, img: &Image, interp: Interpolation) -> Result<Image> {
        self.rectifier().apply(img, interp, 0.0)
    }
}

/// What [`rectify_files`] did.
#[derive(Debug, Default)]
pub struct SeriesReport {
    pub written: Vec<PathBuf>,
    /// Frames that failed, with the reason; the others were still written.
    pub failed: Vec<(PathBuf, Error)>,
}

/// File type of rectified images.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ImageFormat {
    /// TIFF (Deflate, lossless), with the calibration summary in its ImageDescription.
    #[default]
    Tif,
    Png,
}

/// Rectifies a series of images into `out_dir` (same file stem, `.tif` or `.png`), in parallel
/// over frames and rows. Bit depth: 16-bit when a frame has values above 255, else 8-bit,
/// unless `depth` says. A bad frame is reported and the rest goes on.
pub fn rectify_files(
    cal: &Calibration,
    inputs: &[PathBuf],
    out_dir: &Path,
    interp: Interpolation,
    depth: Option<crate::image_io::BitDepth>,
    format: ImageFormat,
) -> Result<SeriesReport> {
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let rectifier = cal.rectifier();
    let description = format!(
        "tecpiv {} rectified: method {}, {:.6} mm/px, x0 {:.4} mm, y0 {:.4} mm (y up)",
        crate::VERSION,
        cal.method.name(),
        cal.output.mm_per_px,
        cal.output.x0_mm,
        cal.output.y0_mm
    );
    let outcomes: Vec<(PathBuf, Result<PathBuf>)> = inputs
        .par_iter()
        .map(|input| {
            let r = (|| {
                let img = crate::image_io::read_image(input)?;
                let out = rectifier.apply(&img, interp, 0.0).map_err(|e| match e {
                    Error::Mismatch(m) => Error::bad_image(input, m),
                    other => other,
                })?;
                let stem = input
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "frame".into());
                let ext = match format {
                    ImageFormat::Tif => "tif",
                    ImageFormat::Png => "png",
                };
                let path = out_dir.join(format!("{stem}.{ext}"));
                let d = depth.unwrap_or(if img.min_max().1 > 255.0 {
                    crate::image_io::BitDepth::U16
                } else {
                    crate::image_io::BitDepth::U8
                });
                crate::image_io::write_image_described(&path, &out, d, Some(&description))?;
                Ok(path)
            })();
            (input.clone(), r)
        })
        .collect();
    let mut report = SeriesReport::default();
    for (input, r) in outcomes {
        match r {
            Ok(p) => report.written.push(p),
            Err(e) => report.failed.push((input, e)),
        }
    }
    Ok(report)
}
