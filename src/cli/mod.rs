//! Command line: clap definitions and their conversion into library calls.
//!
//! Exit codes: 0 success, 1 some of the work failed (e.g. frames of a batch), 2 usage or fatal
//! error.

pub mod advise;
pub mod backend;
pub mod bench_case;
pub mod calibrate;
mod demo;
pub mod import;
pub mod init;
mod parse;
pub mod piv;
pub mod plan;
pub mod post;
pub mod pre;
pub mod preview;
mod quality;
pub mod render;
pub mod report;
pub mod run;
pub mod synth;
mod values;
pub mod view;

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
    /// Write a frame after the pre-processing chain: what the correlation sees.
    Pre(Box<pre::PreArgs>),
    /// Time one pair's correlation on one engine (a JSON line), or list the GPU adapters.
    BenchCase(Box<bench_case::BenchCaseArgs>),
    /// Measure candidate settings on the frame itself, moved by known fields, and recommend
    /// the most accurate.
    Advise(Box<advise::AdviseArgs>),
    /// Draw frame A after pre-processing with the interrogation grid, ROI, static mask and
    /// followed region, and count the vectors: the check before a long run.
    Preview(Box<preview::PreviewArgs>),
    /// Print the traffic model of a GPU run: per stage the dispatches, device-memory bytes,
    /// host transfers and flops, and the time bound by a memory bandwidth.
    Plan(Box<plan::PlanArgs>),
    /// Serve a page on 127.0.0.1 to set up a project's series (frames, masks, region, grid,
    /// advice, a trial pair, run) and to look at its results.
    View(Box<view::ViewArgs>),
    /// Regenerate the validation report: the TecPIV paper's synthetic tests and cases beyond
    /// them, against their analytic fields (DIR/index.md with figures and tables).
    Validate(Box<report::ValidateArgs>),
}

/// Exit code for success.
pub const EXIT_OK: i32 = 0;
/// Exit code when part of the work failed and the rest completed.
pub const EXIT_PARTIAL: i32 = 1;
/// Exit code for a usage error or a failure that stopped the run.
pub const EXIT_FATAL: i32 = 2;

/// How a command that ran to its end finished; a failure that stopped it is the `Err` of its
/// `run`, printed and turned into [`EXIT_FATAL`] by [`exit_code`] alone.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum ExitCode {
    /// Everything asked for was done.
    Success,
    /// Part of the work failed and the rest completed.
    Partial,
}

impl ExitCode {
    /// [`ExitCode::Partial`] when some of the work failed.
    pub fn partial_if(failed: bool) -> Self {
        if failed {
            ExitCode::Partial
        } else {
            ExitCode::Success
        }
    }
}

/// The process exit code of a command's result; a fatal error is printed here.
pub fn exit_code(result: crate::Result<ExitCode>) -> i32 {
    match result {
        Ok(ExitCode::Success) => EXIT_OK,
        Ok(ExitCode::Partial) => EXIT_PARTIAL,
        Err(e) => {
            eprintln!("tecpiv: error: {e}");
            EXIT_FATAL
        }
    }
}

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
    exit_code(match &cli.command {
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
        Command::Pre(args) => pre::run(args),
        Command::BenchCase(args) => bench_case::run(args),
        Command::Advise(args) => advise::run(args),
        Command::Preview(args) => preview::run(args),
        Command::Plan(args) => plan::run(args),
        Command::View(args) => view::run(args),
        Command::Validate(args) => report::run(args),
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::Cli;
    use clap::CommandFactory;
    use std::collections::HashSet;

    /// What clap's own `debug_assert` would catch and more, checked in release builds too (clap
    /// compiles its checks only with debug assertions): unique ids, long and short names within
    /// each command, help on every option, positionals numbered without gaps, and a help page
    /// that renders.
    fn problems(cmd: &mut clap::Command, path: &str, out: &mut Vec<String>) {
        cmd.build();
        let path = format!("{path} {}", cmd.get_name()).trim().to_string();
        let (mut ids, mut longs, mut shorts) = (HashSet::new(), HashSet::new(), HashSet::new());
        let mut positions = Vec::new();
        for arg in cmd.get_arguments() {
            let id = arg.get_id().as_str().to_string();
            if !ids.insert(id.clone()) {
                out.push(format!("{path}: argument id `{id}` twice"));
            }
            for long in arg.get_long_and_visible_aliases().unwrap_or_default() {
                if !longs.insert(long.to_string()) {
                    out.push(format!("{path}: --{long} twice"));
                }
            }
            for short in arg.get_short_and_visible_aliases().unwrap_or_default() {
                if !shorts.insert(short) {
                    out.push(format!("{path}: -{short} twice"));
                }
            }
            if arg.is_positional() {
                positions.push(arg.get_index().unwrap_or(0));
            }
            let builtin = matches!(id.as_str(), "help" | "version");
            if !builtin && !arg.is_hide_set() && arg.get_help().is_none() {
                out.push(format!("{path}: `{id}` has no help text"));
            }
        }
        positions.sort_unstable();
        if positions.iter().enumerate().any(|(k, &i)| i != k + 1) {
            out.push(format!(
                "{path}: positional indices {positions:?} have gaps"
            ));
        }
        if cmd.get_about().is_none() && path != "tecpiv" {
            out.push(format!("{path}: no description"));
        }
        if cmd.render_help().to_string().trim().is_empty() {
            out.push(format!("{path}: empty help"));
        }
        for sub in cmd.get_subcommands_mut() {
            problems(sub, &path, out);
        }
    }

    /// Fails with every problem [`problems`] finds in `cmd` and its subcommands.
    pub(crate) fn assert_consistent(mut cmd: clap::Command) {
        let mut found = Vec::new();
        problems(&mut cmd, "", &mut found);
        assert!(found.is_empty(), "{}", found.join("\n"));
        cmd.debug_assert();
    }

    #[test]
    fn whole_command_line_is_consistent() {
        assert_consistent(Cli::command());
    }

    #[test]
    fn every_subcommand_answers_help() {
        let names: Vec<String> = Cli::command()
            .get_subcommands()
            .map(|s| s.get_name().to_string())
            .collect();
        assert!(names.len() >= 12, "{names:?}");
        for name in names {
            let err = Cli::command()
                .try_get_matches_from(["tecpiv", name.as_str(), "--help"])
                .expect_err("--help stops parsing");
            assert_eq!(err.kind(), clap::error::ErrorKind::DisplayHelp, "{name}");
        }
    }
}
