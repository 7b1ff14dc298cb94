//! `tecpiv calibrate BOARD.jpg --board 9x6 --square 30 -o cal.toml`: detect the board, fit the
//! image ↔ board maps, save the calibration and a residual figure.
//! `tecpiv rectify --calib cal.toml IN... -o DIR`: resample images onto the board plane.

use super::{parse, ExitCode};
use crate::calibration::figure::write_residual_figure;
use crate::calibration::models::residuals_px;
use crate::calibration::{
    self, Board, CalibrateOptions, Calibration, CameraOptions, Extent, ImageFormat, Interpolation,
    Method, ReferenceDistance,
};
use crate::error::{Error, Result};
use crate::image_io::BitDepth;
use std::path::PathBuf;

/// A method, or `best` (all of them, keeping the lowest error).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MethodChoice(pub Option<Method>);

fn parse_method(text: &str) -> std::result::Result<MethodChoice, String> {
    if text.eq_ignore_ascii_case("best") {
        return Ok(MethodChoice(None));
    }
    Method::ALL
        .into_iter()
        .find(|m| m.name().eq_ignore_ascii_case(text))
        .map(|m| MethodChoice(Some(m)))
        .ok_or_else(|| {
            let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
            format!("expected best, {}", names.join(", "))
        })
}

/// Calibrate from photographs of a checkerboard (or ChArUco board).
#[derive(clap::Args, Debug, Clone)]
pub struct CalibrateArgs {
    /// Board photographs. The first is the measurement plane; more views (board moved
    /// around) improve the camera model. With --distance: the one image the points are on.
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
    /// Chessboard inner corners COLSxROWS (e.g. 9x6); with --marker, ChArUco squares (e.g. 11x8).
    #[arg(long, required_unless_present = "distance")]
    pub board: Option<String>,
    /// Square size in mm.
    #[arg(long, required_unless_present = "distance")]
    pub square: Option<f64>,
    /// A uniform scale without a board: two pixels X1,Y1,X2,Y2 a known distance MM apart on
    /// the model (x right, y up from the bottom-left pixel; no perspective or lens correction).
    #[arg(
        long,
        value_name = "X1,Y1,X2,Y2,MM",
        value_parser = ReferenceDistance::parse,
        conflicts_with_all = ["board", "square", "marker", "method", "resolution"]
    )]
    pub distance: Option<ReferenceDistance>,
    /// ChArUco marker size in mm (makes the board a ChArUco board).
    #[arg(long)]
    pub marker: Option<f64>,
    /// ArUco dictionary of a ChArUco board.
    #[arg(long, default_value = "DICT_4X4_50")]
    pub dictionary: String,
    /// ChArUco board with a white top-left square (OpenCV's legacy pattern; MATLAB, PIVlab).
    #[arg(long, requires = "marker")]
    pub legacy: bool,
    /// homography, poly2, poly3, poly4, homography-poly2/3/4, camera, or best.
    #[arg(long, default_value = "best", value_parser = parse_method)]
    pub method: MethodChoice,
    /// Area of the board plane the rectified images cover.
    #[arg(long, value_enum, default_value = "auto")]
    pub extent: Extent,
    /// Output resolution in mm per pixel [default: the image scale at the board centre].
    #[arg(long)]
    pub resolution: Option<f64>,
    /// Radial distortion terms of the camera model (0–3).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u8).range(0..=3))]
    pub radial: u8,
    /// Leave out the tangential distortion terms p1, p2.
    #[arg(long)]
    pub no_tangential: bool,
    /// Calibration file to write (TOML).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Residual-vector figure (PNG) [default: beside the output, `<stem>_residuals.png`].
    #[arg(long)]
    pub figure: Option<PathBuf>,
}

impl CalibrateArgs {
    pub fn options(&self) -> Result<CalibrateOptions> {
        let (Some(layout), Some(square)) = (&self.board, self.square) else {
            return Err(Error::Settings(
                "a board calibration needs --board and --square (or --distance for a scale)".into(),
            ));
        };
        let board = match self.marker {
            Some(m) => {
                Board::charuco(layout, square, m, &self.dictionary)?.with_legacy_layout(self.legacy)
            }
            None => Board::chessboard(layout, square)?,
        };
        if let Some(r) = self.resolution {
            if !(r.is_finite() && r > 0.0) {
                return Err(Error::Settings(format!(
                    "--resolution {r} mm/px must be positive"
                )));
            }
        }
        Ok(CalibrateOptions {
            board,
            method: self.method.0,
            extent: self.extent,
            camera: CameraOptions {
                radial_terms: self.radial,
                tangential: !self.no_tangential,
                fix_principal_point: false,
            },
            mm_per_px: self.resolution,
        })
    }
}

/// `--distance`: the uniform scale of two points on the one image given.
fn run_distance(args: &CalibrateArgs, distance: ReferenceDistance) -> Result<ExitCode> {
    let [image] = args.images.as_slice() else {
        return Err(Error::Settings(format!(
            "--distance takes the one image the points were picked on, not {}",
            args.images.len()
        )));
    };
    let img = crate::image_io::read_image(image)?;
    let name = image.display().to_string();
    let cal = Calibration::from_distance(distance, img.width, img.height, &name)?;
    cal.save(&args.output)?;
    println!(
        "{name}: {:.3} px between ({}, {}) and ({}, {}) = {} mm: scale {:.5} px/mm, {:.6} mm/px",
        distance.pixels(),
        distance.from_px[0],
        distance.from_px[1],
        distance.to_px[0],
        distance.to_px[1],
        distance.mm,
        cal.px_per_mm,
        cal.output.mm_per_px
    );
    println!("wrote {}", args.output.display());
    Ok(ExitCode::Success)
}

pub fn run(args: &CalibrateArgs) -> Result<ExitCode> {
    if let Some(distance) = args.distance {
        return run_distance(args, distance);
    }
    let opts = args.options()?;
    let run = calibration::calibrate_files(&args.images, &opts)?;
    let cal = &run.calibration;
    cal.save(&args.output)?;
    let reference = &run.detections[0];
    let img = crate::image_io::read_image(&args.images[0])?;
    let figure = args.figure.clone().unwrap_or_else(|| {
        let stem = args
            .output
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "calibration".into());
        args.output.with_file_name(format!("{stem}_residuals.png"))
    });
    let mag = write_residual_figure(
        &figure,
        &img,
        reference,
        &residuals_px(&cal.model, reference),
        None,
    )?;
    for (path, det) in args.images.iter().zip(&run.detections) {
        println!(
            "{}: {} of {} corners",
            path.display(),
            det.corners.len(),
            det.expected
        );
    }
    println!("method            error x, y (1.96σ)        rms      max");
    for c in &cal.candidates {
        match (&c.errors, &c.failure) {
            (Some(e), _) => println!(
                "{:<17} {:.3}, {:.3} px  {:.4}, {:.4} mm  {:.3} px  {:.3} px{}",
                c.method.name(),
                e.x_px,
                e.y_px,
                e.x_mm,
                e.y_mm,
                e.rms_px,
                e.max_px,
                if c.method == cal.method {
                    "  <- kept"
                } else {
                    ""
                }
            ),
            (None, Some(why)) => println!("{:<17} failed: {why}", c.method.name()),
            (None, None) => {}
        }
    }
    if let Some(cam) = &cal.camera {
        let k = &cam.intrinsics;
        println!(
            "camera ({} views, rms {:.3} px): fx {:.2} ± {:.2}, fy {:.2} ± {:.2}, cx {:.2}, cy \
             {:.2}, k1 {:.4}, k2 {:.4}, k3 {:.4}, p1 {:.5}, p2 {:.5}",
            cam.views,
            cam.rms_px,
            k.fx,
            cam.std_error_px[0],
            k.fy,
            cam.std_error_px[1],
            k.cx,
            k.cy,
            k.k1,
            k.k2,
            k.k3,
            k.p1,
            k.p2
        );
    }
    println!(
        "scale {:.4} px/mm at the board centre; rectified {}×{} px at {:.5} mm/px ({:?} extent)",
        cal.px_per_mm, cal.output.width, cal.output.height, cal.output.mm_per_px, cal.extent
    );
    println!(
        "wrote {} and {} (residuals ×{mag})",
        args.output.display(),
        figure.display()
    );
    Ok(ExitCode::Success)
}

/// Rectify images with a saved calibration.
#[derive(clap::Args, Debug, Clone)]
pub struct RectifyArgs {
    /// Calibration file written by `tecpiv calibrate`.
    #[arg(long)]
    pub calib: PathBuf,
    /// Images to rectify (all the size the calibration was made for).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output directory; each image is written as `<stem>.tif` (or `.png`).
    #[arg(short, long)]
    pub output: PathBuf,
    /// File type of the rectified images.
    #[arg(long, value_enum, default_value = "tif")]
    pub format: ImageFormat,
    /// How the source image is sampled at each rectified pixel.
    #[arg(long, value_enum, default_value = "bilinear")]
    pub interpolation: Interpolation,
    /// Bit depth of the written images, 8 or 16 [default: 16 when a frame has values above 255].
    #[arg(long, value_parser = parse::depth)]
    pub depth: Option<BitDepth>,
}

pub fn run_rectify(args: &RectifyArgs) -> Result<ExitCode> {
    let cal = calibration::load(&args.calib)?;
    let report = calibration::rectify_files(
        &cal,
        &args.inputs,
        &args.output,
        args.interpolation,
        args.depth,
        args.format,
    )?;
    for (path, e) in &report.failed {
        eprintln!("tecpiv: error: {}: {e}", path.display());
    }
    println!(
        "rectified {} of {} images into {}",
        report.written.len(),
        args.inputs.len(),
        args.output.display()
    );
    Ok(ExitCode::partial_if(!report.failed.is_empty()))
}
