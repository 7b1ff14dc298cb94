//! Running the `tecpiv` binary from the tests of the commands.

use std::ffi::OsStr;
use std::process::{Command, Output};

/// Runs the binary with `args`.
pub fn tecpiv<S: AsRef<OsStr>>(args: &[S]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tecpiv"))
        .args(args)
        .output()
        .expect("run tecpiv")
}

/// Runs the binary with `args`, which must succeed.
pub fn tecpiv_ok<S: AsRef<OsStr>>(args: &[S]) -> Output {
    let out = tecpiv(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    out
}
