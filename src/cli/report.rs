//! `tecpiv validate`: the validation report (`crate::report`).

use super::ExitCode;
use crate::error::Result;
use crate::report::{self, Options};
use std::path::PathBuf;

/// Regenerates the validation report: the TecPIV paper's synthetic tests and cases beyond
/// them against their analytic fields, as DIR/index.md with figures.
#[derive(clap::Args, Debug, Clone)]
pub struct ValidateArgs {
    /// Reduced sizes (under a minute) instead of the paper's (15 minutes on two loaded cores).
    #[arg(long)]
    pub quick: bool,
    /// A Python with `openpiv` and Pillow (and `fluidimage`, run where it imports): OpenPIV
    /// windef's (and fluidimage's) numbers on the same images, in the same run. At the paper's
    /// sizes their shear zones take about 1.5 h on two cores and windef 14 GB.
    #[arg(long, value_name = "PYTHON")]
    pub peers: Option<PathBuf>,
    /// Directory of index.md and the figures.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// CPU threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Only the sections whose title contains TEXT (repeatable).
    #[arg(long, value_name = "TEXT")]
    pub only: Vec<String>,
}

pub fn run(args: &ValidateArgs) -> Result<ExitCode> {
    let report = report::run(&Options {
        quick: args.quick,
        peers: args.peers.clone(),
        dir: args.output.clone(),
        threads: args.threads,
        only: args.only.clone(),
    })?;
    let failed = report.failed();
    for c in &failed {
        eprintln!("validate: check {} = {} outside its bound", c.name, c.value);
    }
    println!(
        "wrote {} ({} sections, {} checks, {} outside their bounds)",
        args.output.join("index.md").display(),
        report.sections.len(),
        report.checks().count(),
        failed.len()
    );
    Ok(ExitCode::partial_if(!failed.is_empty()))
}
