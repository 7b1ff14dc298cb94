//! Keyword arguments are the command line's flags: the Python layer turns `window=32` into
//! `--window 32`, and the command's own clap definition parses them, so a keyword means exactly
//! what the flag means and is checked by the same code.

use crate::errors::bad_keyword;
use clap::{Args, FromArgMatches};
use pyo3::PyResult;

/// Parses `argv` (positionals and flags, without a program name) into the arguments `A` of
/// the command `name`.
pub fn parse<A: Args + FromArgMatches>(name: &'static str, argv: &[String]) -> PyResult<A> {
    let command = A::augment_args(clap::Command::new(name).no_binary_name(true));
    let matches = command.try_get_matches_from(argv).map_err(bad_keyword)?;
    A::from_arg_matches(&matches).map_err(bad_keyword)
}
