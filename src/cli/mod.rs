//! Command line: clap definitions and their conversion into library calls.

/// Runs the command line and returns the process exit code.
pub fn main_with_args<I, T>(_args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    2
}
