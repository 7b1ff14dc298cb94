//! `tecpiv init [PATH]`: writes the commented project template.

use super::ExitCode;
use crate::error::{Error, Result};
use crate::image_io::atomic::write_atomically;
use crate::project::TEMPLATE;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes a commented project file to start from.
#[derive(clap::Args, Debug, Clone)]
pub struct InitArgs {
    /// Where to write it; missing directories on the way are created.
    #[arg(default_value = "tecpiv.toml")]
    pub path: PathBuf,
    /// Replace an existing file.
    #[arg(long)]
    pub force: bool,
}

pub fn run(args: &InitArgs) -> Result<ExitCode> {
    write_template(&args.path, args.force)?;
    eprintln!(
        "{}: project template written; put the frames in frames/ beside it (or edit \
         [images]) and run `tecpiv run {}`",
        args.path.display(),
        args.path.display()
    );
    Ok(ExitCode::Success)
}

/// Writes [`TEMPLATE`] to `path` (creating its directory), refusing to replace a file unless
/// `force`.
pub fn write_template(path: &Path, force: bool) -> Result<()> {
    if path.exists() && !force {
        return Err(Error::Output {
            path: path.to_path_buf(),
            reason: "exists already; give --force to replace it".into(),
        });
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::Output {
            path: path.to_path_buf(),
            reason: format!("cannot create its directory {}: {e}", dir.display()),
        })?;
    }
    write_atomically(path, |w| {
        w.write_all(TEMPLATE.as_bytes())
            .map_err(|e| Error::io(path, e))
    })
}
