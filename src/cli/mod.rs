//! Command line: clap definitions and their conversion into library calls.
//!
//! Exit codes: 0 success, 1 some of the work failed (e.g. frames of a batch), 2 usage or fatal
//! error.

pub mod backend;
pub mod calibrate;
mod demo;
pub mod import;
pub mod init;
pub mod piv;
pub mod post;
mod quality;
mod quiet;
pub mod render;
pub mod run;
pub mod synth;

use clap::{Parser, Subcommand};

/// Particle Image Velocimetry for analogue tectonic experiments.
#[derive(Parser, Debug)]
#[command(name = "tecpiv", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Correlate an image pair and write its displacement field (CSV, NetCDF, peer formats).
    Piv(Box<piv::PivArgs>),
    /// Synthesise a Rankine-vortex pair on built-in defaults, correlate it and print the error
    /// against the exact field.
    Demo(demo::DemoArgs),
    /// Render synthetic particle images (a pair or a series) with their exact displacement.
    Synth(Box<synth::SynthArgs>),
    /// Convert camera DNG files to linear 16-bit greyscale TIFF with a meta-data sidecar.
    Import(import::ImportArgs),
    /// Detect a checkerboard, fit the image-to-world transformation and save it.
    Calibrate(Box<calibrate::CalibrateArgs>),
    /// Rectify images with a saved calibration.
    Rectify(Box<calibrate::RectifyArgs>),
    /// Draw a field over the model view: colour map of a quantity, vectors, colour bar.
    Render(Box<render::RenderArgs>),
    /// Sample quantities along a line: PNG plot and CSV.
    Profile(Box<render::ProfileArgs>),
    /// Animate a series of fields (APNG).
    Animate(Box<render::AnimateArgs>),
    /// Run the batch of a project file: every pair (or a shard), resumable, then the series.
    Run(Box<run::RunArgs>),
    /// Write a commented project file template.
    Init(init::InitArgs),
    /// Build the series file (with cumulative fields) from the per-pair files of a project.
    Cumulate(run::CumulateArgs),
}

/// Exit code for success.
pub const EXIT_OK: i32 = 0;
/// Exit code when part of the work failed and the rest completed.
pub const EXIT_PARTIAL: i32 = 1;
/// Exit code for a usage error or a failure that stopped the run.
pub const EXIT_FATAL: i32 = 2;

/// Runs the command line and returns the process exit code.
pub fn main_with_args<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { EXIT_FATAL } else { EXIT_OK };
            let _ = e.print();
            return code;
        }
    };
    match &cli.command {
        Command::Piv(args) => piv::run(args),
        Command::Demo(args) => demo::run(args),
        Command::Synth(args) => synth::run(args),
        Command::Import(args) => import::run(args),
        Command::Calibrate(args) => calibrate::run(args),
        Command::Rectify(args) => calibrate::run_rectify(args),
        Command::Render(args) => render::run_render(args),
        Command::Profile(args) => render::run_profile(args),
        Command::Animate(args) => render::run_animate(args),
        Command::Run(args) => run::run(args),
        Command::Init(args) => init::run(args),
        Command::Cumulate(args) => run::run_cumulate(args),
    }
}

/// Prints a fatal error and returns [`EXIT_FATAL`].
pub(crate) fn fatal(e: &dyn std::fmt::Display) -> i32 {
    eprintln!("tecpiv: error: {e}");
    EXIT_FATAL
}
