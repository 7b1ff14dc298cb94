//! `tecpiv pre FRAME --pre … -o OUT`: one frame after the pre-processing chain, so that a user
//! sees what the correlation sees.

use super::piv::EnhanceArgs;
use super::ExitCode;
use crate::enhance;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::image_io::{read_image_as, write_image_described, BitDepth};
use std::path::PathBuf;

/// Write a frame after pre-processing, its range stretched linearly to the output's depth
/// (the correlation does not see a linear map of the grey levels).
#[derive(clap::Args, Debug, Clone)]
pub struct PreArgs {
    /// Frame (TIFF, PNG, JPEG, BMP, PGM, DNG).
    pub frame: PathBuf,
    /// Output image (.png, .tif).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Bits per sample of the output: 8 or 16.
    #[arg(long, default_value = "16", value_parser = ["8", "16"])]
    pub bits: String,
    #[command(flatten)]
    pub enhance: EnhanceArgs,
}

pub fn run(args: &PreArgs) -> Result<ExitCode> {
    let settings = args.enhance.settings();
    settings.check()?;
    if settings.is_identity() {
        return Err(Error::Settings(
            "tecpiv pre: no pre-processing asked for (give --pre STEPS or a switch)".into(),
        ));
    }
    let depth = if args.bits == "8" {
        BitDepth::U8
    } else {
        BitDepth::U16
    };
    let frame = read_image_as(&args.frame, settings.grey)?;
    let out = to_depth(&enhance::apply(&frame, &settings)?, depth);
    let chain: Vec<String> = settings.chain().iter().map(|s| s.to_string()).collect();
    let description = format!(
        "tecpiv {} pre {} --pre {}",
        env!("CARGO_PKG_VERSION"),
        args.frame.display(),
        chain.join(",")
    );
    write_image_described(&args.output, &out, depth, Some(&description))?;
    eprintln!(
        "{}: {} after {}",
        args.output.display(),
        args.frame.display(),
        chain.join(",")
    );
    Ok(ExitCode::Success)
}

/// [min, max] of `img` mapped linearly onto [0, full scale] of `depth`.
fn to_depth(img: &Image, depth: BitDepth) -> Image {
    let (lo, hi) = img.min_max();
    let scale = if hi > lo {
        depth.max_value() / (hi - lo)
    } else {
        0.0
    };
    let mut out = img.clone();
    out.data.iter_mut().for_each(|v| *v = (*v - lo) * scale);
    out
}
