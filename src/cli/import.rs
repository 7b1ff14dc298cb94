//! `tecpiv import`: camera DNG files to linear 16-bit grey TIFF with JSON sidecars.

use super::ExitCode;
use crate::error::{Error, Result};
use crate::image_io::raw::grey::GreyMode;
use crate::image_io::raw::import::{import_batch, ImportOptions, Outcome};
use crate::image_io::raw::meta::delta_t;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

/// Grey conversion of the colour filter array.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ModeArg {
    /// Each 2×2 CFA cell becomes one pixel (mean of its four samples): half resolution.
    Superpixel,
    /// Bilinear demosaic, then Rec. 709 luminance of camera RGB: full resolution.
    Demosaic,
}

impl From<ModeArg> for GreyMode {
    fn from(m: ModeArg) -> Self {
        match m {
            ModeArg::Superpixel => GreyMode::Superpixel,
            ModeArg::Demosaic => GreyMode::Demosaic,
        }
    }
}

/// Import camera raw files (DNG) as linear 16-bit greyscale TIFF, keeping their meta-data.
///
/// Black level subtracted, scaled so that the white level is 65535, no gamma, no stretch.
/// Each IN.dng becomes DIR/IN.tif and DIR/IN.json (camera, exposure, ISO, capture time,
/// original name, SHA-256; the same JSON is in the TIFF's ImageDescription). Capture times
/// give Δt between consecutive frames.
#[derive(clap::Args, Debug, Clone)]
pub struct ImportArgs {
    /// DNG files to import.
    #[arg(required = true, value_name = "IN.dng")]
    pub inputs: Vec<PathBuf>,
    /// Output folder (created if missing).
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// How the colour filter array becomes grey.
    #[arg(long, value_enum, default_value = "superpixel")]
    pub mode: ModeArg,
    /// Replace existing outputs (by default they are kept and the file is skipped).
    #[arg(long)]
    pub overwrite: bool,
    /// Files decoded at the same time (default: one per core). Each 50-Mpixel frame needs
    /// about 0.5 GB while it is converted.
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
}

/// Runs the import: [`ExitCode::Partial`] when some files failed (and the rest were imported
/// or skipped).
pub fn run(args: &ImportArgs) -> Result<ExitCode> {
    std::fs::create_dir_all(&args.output).map_err(|e| Error::io(&args.output, e))?;
    let opts = ImportOptions {
        mode: args.mode.into(),
        overwrite: args.overwrite,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .map_err(|e| Error::Settings(format!("--jobs: cannot start worker threads: {e}")))?;
    let bar = ProgressBar::new(args.inputs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "importing {bar:30} {pos}/{len} [{elapsed_precise}, eta {eta}]",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    // Per-file lines go above the bar on a terminal and straight to stderr otherwise.
    let say = |line: String| {
        if bar.is_hidden() {
            eprintln!("{line}");
        } else {
            bar.println(line);
        }
    };
    let results = pool.install(|| {
        import_batch(&args.inputs, &args.output, &opts, |input, result| {
            match result {
                Ok(Outcome::Written { image, .. }) => {
                    say(format!("{} -> {}", input.display(), image.display()))
                }
                Ok(Outcome::Skipped { image }) => say(format!(
                    "{}: skipped, {} exists (use --overwrite to replace it)",
                    input.display(),
                    image.display()
                )),
                Err(e) => say(format!("tecpiv import: error: {e}")),
            }
            bar.inc(1);
        })
    });
    bar.finish_and_clear();

    let (mut written, mut skipped, mut failed) = (0, 0, 0);
    let mut times = Vec::new();
    for r in &results {
        match r {
            Ok(Outcome::Written { meta, .. }) => {
                written += 1;
                times.push(meta.capture_time_s);
            }
            Ok(Outcome::Skipped { .. }) => skipped += 1,
            Err(_) => failed += 1,
        }
    }
    eprintln!(
        "tecpiv import: {written} written, {skipped} skipped, {failed} failed, into {}",
        args.output.display()
    );
    report_delta_t(&times);
    Ok(ExitCode::partial_if(failed > 0))
}

/// Prints the range of Δt between consecutive imported frames when capture times are known.
fn report_delta_t(times: &[Option<f64>]) {
    let mut dts: Vec<f64> = delta_t(times).into_iter().flatten().collect();
    if dts.is_empty() {
        return;
    }
    dts.sort_by(f64::total_cmp);
    eprintln!(
        "tecpiv import: Δt between consecutive frames (input order): min {:.3} s, median {:.3} s, max {:.3} s",
        dts[0],
        dts[dts.len() / 2],
        dts[dts.len() - 1]
    );
}
