//! `tecpiv view PROJECT.toml [--port N]`: the project's page on 127.0.0.1 (see [`crate::view`]).

use super::backend::BackendArgs;
use super::ExitCode;
use crate::error::Result;
use crate::view::{self, Compute, View};
use std::io::Write;
use std::path::PathBuf;

/// Serve a local page to set up the series of a project and look at its results.
#[derive(clap::Args, Debug, Clone)]
pub struct ViewArgs {
    /// Project file (see `tecpiv init`).
    pub project: PathBuf,
    /// Port on 127.0.0.1 [default: a free one].
    #[arg(long, default_value_t = 0)]
    pub port: u16,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// Worker threads for advice, trials and the batch [default: one per core].
    #[arg(long)]
    pub threads: Option<usize>,
}

pub fn run(args: &ViewArgs) -> Result<ExitCode> {
    let compute = Compute {
        backend: args.backend.clone(),
        threads: args.threads,
    };
    let page = View::new(&args.project, compute, view::random_token()?)?;
    view::serve(page, args.port, |url| {
        // A closed standard output (the terminal gone, a reader that stopped) must not stop
        // the server.
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "tecpiv view: {} at {url}", args.project.display());
        let _ = writeln!(out, "(only this machine can reach it; stop with Ctrl-C)");
        let _ = out.flush();
    })?;
    Ok(ExitCode::Success)
}
