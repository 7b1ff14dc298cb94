//! `tecpiv render`, `tecpiv profile` and `tecpiv animate`: figures of written fields.

use super::{parse, ExitCode};
use crate::derivatives;
use crate::error::{Error, Result};
use crate::field::VectorField;
use crate::image_io::read_image;
use crate::output::{pick_frame, read_frame, read_frames};
use crate::render::{
    self, parse_flow, AnimationSettings, MapKind, Placement, ProfileSettings, RenderSettings,
    VectorsOf,
};
use std::path::{Path, PathBuf};

/// How a field figure looks (shared by `render` and `animate`).
#[derive(clap::Args, Debug, Clone)]
#[command(next_help_heading = "Figure")]
pub struct FigureArgs {
    /// Quantity in colour: u, v, mag, snr, peak_ratio or a derivative (exy, omega, div,
    /// gmax, exx, eyy, e1, e2, …); derivatives missing from the file are computed from it.
    #[arg(long, default_value = "mag")]
    pub show: String,
    /// Figure width in pixels (the height follows the image's aspect ratio).
    #[arg(long, default_value_t = render::figure::DEFAULT_WIDTH)]
    pub size: usize,
    /// Colour limits LO,HI [default: the 1st and 99th percentiles, symmetric about zero
    /// for quantities of both signs].
    #[arg(long, value_parser = parse::number_pair, allow_hyphen_values = true, value_name = "LO,HI")]
    pub limits: Option<(f64, f64)>,
    /// Colour map: diverging (RdBu, white at zero), sequential (viridis), or auto.
    #[arg(long, value_enum, default_value = "auto")]
    pub map: MapKind,
    /// Opacity of the colour over the image, 0 to 1 [default: 0.6 with an image, 1 without].
    #[arg(long)]
    pub alpha: Option<f64>,
    /// About this many arrows across the figure; 0 draws none [default: one per ~1.8 font
    /// sizes].
    #[arg(long, value_name = "N")]
    pub vectors: Option<usize>,
    /// Arrow length in figure pixels per pixel of displacement [default: automatic].
    #[arg(long, value_name = "FIG_PX_PER_PX")]
    pub vector_scale: Option<f64>,
    /// Image values drawn black and white, LO,HI [default: 0.5th and 99.5th percentiles].
    #[arg(long, value_parser = parse::number_pair, allow_hyphen_values = true, value_name = "LO,HI")]
    pub grey: Option<(f64, f64)>,
    /// Pixels per millimetre: axes in mm [default: the scale stored with the field, if any].
    #[arg(long, value_name = "PX_PER_MM")]
    pub px_per_mm: Option<f64>,
    /// Displacement the arrows show: the pair's, or a series' cumulative one.
    #[arg(long, value_enum, default_value = "increment")]
    pub vectors_of: VectorsOf,
    /// Where Lagrangian quantities of a series (u_lag, s1, gamma_max, …) are drawn.
    #[arg(long, value_enum, default_value = "start")]
    pub lagrangian_at: Placement,
}

impl FigureArgs {
    fn settings(&self, source: &Path) -> RenderSettings {
        RenderSettings {
            show: self.show.clone(),
            width: self.size,
            limits: self.limits,
            map: self.map,
            alpha: self.alpha,
            vectors: self.vectors,
            vector_scale: self.vector_scale,
            grey_range: self.grey.map(|(a, b)| (a as f32, b as f32)),
            px_per_mm: self.px_per_mm,
            source: source.file_name().map(|n| n.to_string_lossy().into_owned()),
            caption: None,
            vectors_of: self.vectors_of,
            placement: self.lagrangian_at,
            title_rows: (1, 1),
        }
    }
}

/// Draw one field: the image in grey, a quantity in colour, arrows, colour bar and axes.
#[derive(clap::Args, Debug, Clone)]
pub struct RenderArgs {
    /// Field file written by tecpiv (.nc or .csv).
    pub field: PathBuf,
    /// Output PNG.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Image drawn in grey beneath (frame A of the pair, any format tecpiv reads).
    #[arg(long)]
    pub image: Option<PathBuf>,
    /// Frame of a series file (0-based).
    #[arg(long)]
    pub frame: Option<usize>,
    #[command(flatten)]
    pub figure: FigureArgs,
    /// Pre-processing of --image (as `tecpiv piv`), to show what the correlation saw.
    #[command(flatten)]
    pub enhance: super::piv::EnhanceArgs,
}

/// Sample quantities along a segment: a CSV and a PNG line plot.
#[derive(clap::Args, Debug, Clone)]
pub struct ProfileArgs {
    /// Field file written by tecpiv (.nc or .csv).
    pub field: PathBuf,
    /// Start of the segment X,Y in image pixels.
    #[arg(long, value_parser = parse::number_pair, allow_hyphen_values = true, value_name = "X,Y")]
    pub from: (f64, f64),
    /// End of the segment X,Y in image pixels.
    #[arg(long, value_parser = parse::number_pair, allow_hyphen_values = true, value_name = "X,Y")]
    pub to: (f64, f64),
    /// Quantities, comma-separated (one panel each), e.g. `v,exy`.
    #[arg(long, value_delimiter = ',', default_value = "v")]
    pub show: Vec<String>,
    /// Number of samples, both ends included.
    #[arg(long, default_value_t = 200)]
    pub samples: usize,
    /// Exact field of a synthetic case: a synth.toml from `tecpiv synth`, or e.g.
    /// `shear:centre=2000,width=2000,v_left=0,v_right=5[,axis=x]`,
    /// `fault:cx=2000,cy=2000,angle=0,width=0,v_left=0,v_right=3`,
    /// `rankine:cx=2000,cy=2000,radius=1024,max=5`, `uniform:u=1,v=0`,
    /// `rotation:cx=0,cy=0,angle=0.1` (degrees).
    #[arg(long, value_name = "SPEC")]
    pub exact: Option<String>,
    /// Output PNG.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Output CSV [default: the PNG's name with .csv].
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Plot width in pixels.
    #[arg(long, default_value_t = 1200)]
    pub size: usize,
    /// Frame of a series file (0-based).
    #[arg(long)]
    pub frame: Option<usize>,
    /// Pixels per millimetre, for derivatives computed here (magnitude in mm).
    #[arg(long, value_name = "PX_PER_MM")]
    pub px_per_mm: Option<f64>,
}

/// Animate a series of fields as an animated PNG with shared colour limits and arrow scale.
#[derive(clap::Args, Debug, Clone)]
pub struct AnimateArgs {
    /// Field files (.nc or .csv); a series .nc contributes all its frames.
    #[arg(required = true)]
    pub fields: Vec<PathBuf>,
    /// Output animated PNG.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Images beneath: one for all frames, or one per frame (repeat the option).
    #[arg(long)]
    pub image: Vec<PathBuf>,
    /// Display time of each frame in milliseconds.
    #[arg(long, default_value_t = 250)]
    pub delay_ms: u16,
    /// Number of plays; 0 plays endlessly.
    #[arg(long, default_value_t = 0)]
    pub loops: u32,
    #[command(flatten)]
    pub figure: FigureArgs,
}

/// Computes the derivative fields when a wanted one is missing (from the stored field).
pub(crate) fn ensure_derivatives(
    field: &mut VectorField,
    wanted: &[String],
    px_per_mm: Option<f64>,
) -> Result<()> {
    let missing = wanted
        .iter()
        .any(|w| derivatives::NAMES.contains(&w.as_str()) && field.extra(w).is_none());
    if missing {
        eprintln!("tecpiv: computing derivatives from the stored displacement");
        let scale = px_per_mm.or_else(|| render::scale_from_provenance(field));
        derivatives::compute(field, scale, None)?;
    }
    Ok(())
}

/// A figure's output: writable, none of `inputs`, and named `.png` (or `.apng` where
/// `animated`), since figures are written as PNG whatever the name says.
fn check_png_target(path: &Path, inputs: &[&Path], animated: bool) -> Result<()> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    if !(ext == "png" || (animated && ext == "apng")) {
        return Err(Error::Output {
            path: path.to_path_buf(),
            reason: format!(
                "figures are written as PNG{}: name the output .png",
                if animated { " (APNG)" } else { "" }
            ),
        });
    }
    crate::output::check_target(path, inputs)
}

/// Draws and writes the figure `args` asks for; `tecpiv render` and `tecpiv view` both draw
/// through this, so that the page shows the command's figure.
pub fn render_figure(args: &RenderArgs) -> Result<render::Figure> {
    let mut inputs = vec![args.field.as_path()];
    inputs.extend(args.image.as_deref());
    check_png_target(&args.output, &inputs, false)?;
    let mut settings = args.figure.settings(&args.field);
    let mut series = read_frames(&args.field)?;
    let captions = render::name_pairs(&mut series);
    let (k, mut field) = pick_frame(&args.field, series.fields, args.frame)?;
    settings.caption = captions.get(k).cloned();
    ensure_derivatives(
        &mut field,
        std::slice::from_ref(&settings.show),
        settings.px_per_mm,
    )?;
    let enhance = args.enhance.settings();
    let image = match args
        .image
        .as_deref()
        .map(|p| crate::image_io::read_image_as(p, enhance.grey))
        .transpose()?
    {
        Some(img) if !enhance.is_identity() => Some(crate::enhance::apply(&img, &enhance)?),
        other => other,
    };
    render::render_to_png(&field, image.as_ref(), &settings, &args.output)
}

pub fn run_render(args: &RenderArgs) -> Result<ExitCode> {
    let fig = render_figure(args)?;
    eprintln!(
        "tecpiv render: {} ({}×{} px), {} {}…{}, α {}",
        args.output.display(),
        fig.canvas.width(),
        fig.canvas.height(),
        fig.quantity.name,
        render::axes::significant(fig.map.lo, 3),
        render::axes::significant(fig.map.hi, 3),
        fig.alpha
    );
    Ok(ExitCode::Success)
}

pub fn run_profile(args: &ProfileArgs) -> Result<ExitCode> {
    let exact = args.exact.as_deref().map(parse_flow).transpose()?;
    let mut field = read_frame(&args.field, args.frame)?;
    ensure_derivatives(&mut field, &args.show, args.px_per_mm)?;
    let csv = args
        .csv
        .clone()
        .unwrap_or_else(|| args.output.with_extension("csv"));
    if csv == args.output {
        return Err(Error::Settings(format!(
            "the CSV and the plot would both be {}",
            csv.display()
        )));
    }
    check_png_target(&args.output, &[&args.field], false)?;
    crate::output::check_target(&csv, &[&args.field])?;
    let settings = ProfileSettings {
        from: args.from,
        to: args.to,
        show: args.show.clone(),
        samples: args.samples,
        exact,
        width: args.size,
    };
    let p = render::write_profile(&field, &settings, &csv, &args.output)?;
    for c in p
        .columns
        .iter()
        .filter(|c| settings.exact.is_some() && c.exact.is_none())
    {
        eprintln!(
            "tecpiv profile: no exact values for '{}' (units '{}')",
            c.name, c.units
        );
    }
    eprintln!(
        "tecpiv profile: {} samples → {} and {}",
        p.s.len(),
        csv.display(),
        args.output.display()
    );
    Ok(ExitCode::Success)
}

pub fn run_animate(args: &AnimateArgs) -> Result<ExitCode> {
    let inputs: Vec<&Path> = args
        .fields
        .iter()
        .chain(&args.image)
        .map(PathBuf::as_path)
        .collect();
    check_png_target(&args.output, &inputs, true)?;
    let (mut fields, mut captions) = (Vec::new(), Vec::new());
    for path in &args.fields {
        let mut series = read_frames(path)?;
        let mut own = render::name_pairs(&mut series);
        own.resize(series.fields.len(), String::new());
        captions.extend(own);
        fields.extend(series.fields);
    }
    let n = fields.len();
    if args.image.len() > 1 && args.image.len() != n {
        return Err(Error::Mismatch(format!(
            "{} images for {n} frames: give one image, or one per frame",
            args.image.len()
        )));
    }
    let px_per_mm = args.figure.px_per_mm;
    for f in &mut fields {
        ensure_derivatives(f, std::slice::from_ref(&args.figure.show), px_per_mm)?;
    }
    let source = args
        .fields
        .first()
        .map(PathBuf::as_path)
        .unwrap_or(Path::new(""));
    let settings = AnimationSettings {
        render: args.figure.settings(source),
        delay_ms: args.delay_ms,
        loops: args.loops,
    };
    // One shared image is read once; per-frame images are read as each frame is drawn.
    let shared = match args.image.as_slice() {
        [one] => Some(read_image(one)?),
        _ => None,
    };
    let images = &args.image;
    render::animate_captioned(
        &fields,
        &captions,
        |k| match (&shared, images.get(k)) {
            (Some(img), _) => Ok(Some(img.clone())),
            (None, Some(path)) => read_image(path).map(Some),
            (None, None) => Ok(None),
        },
        &settings,
        &args.output,
    )?;
    eprintln!("tecpiv animate: {n} frames → {}", args.output.display());
    Ok(ExitCode::Success)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(subcommand)]
        command: Sub,
    }

    #[derive(clap::Subcommand)]
    enum Sub {
        Render(RenderArgs),
        Profile(ProfileArgs),
        Animate(AnimateArgs),
    }

    #[test]
    fn arguments_parse() {
        use clap::CommandFactory;
        crate::cli::tests::assert_consistent(Cli::command());
        let cli = Cli::try_parse_from([
            "t",
            "render",
            "f.nc",
            "-o",
            "a.png",
            "--show",
            "exy",
            "--limits=-0.01,0.01",
            "--vectors",
            "40",
        ])
        .unwrap();
        match cli.command {
            Sub::Render(a) => {
                assert_eq!(a.figure.limits, Some((-0.01, 0.01)));
                assert_eq!(a.figure.vectors, Some(40));
            }
            _ => unreachable!(),
        }
        let cli = Cli::try_parse_from([
            "t", "profile", "f.nc", "--from", "0,10", "--to", "100,10", "--show", "v,exy", "-o",
            "p.png",
        ])
        .unwrap();
        match cli.command {
            Sub::Profile(a) => assert_eq!(a.show, vec!["v".to_string(), "exy".into()]),
            _ => unreachable!(),
        }
        assert!(Cli::try_parse_from([
            "t", "profile", "f.nc", "--from", "0", "--to", "1,1", "-o", "p.png"
        ])
        .is_err());
    }
}
