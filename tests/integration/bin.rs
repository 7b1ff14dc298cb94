//! Running the `tecpiv` binary from the tests of the commands.

use std::ffi::OsStr;
use std::process::{Command, Output};

/// The binary as a command, for arguments and environment to be added.
pub fn command() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tecpiv"))
}

/// Runs `cmd`, which must succeed; a failure shows its stderr.
pub fn succeed(cmd: &mut Command) -> Output {
    let out = cmd.output().expect("run the command");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Runs the binary with `args`.
pub fn tecpiv<S: AsRef<OsStr>>(args: &[S]) -> Output {
    command().args(args).output().expect("run tecpiv")
}

/// Runs the binary with `args`, which must succeed.
pub fn tecpiv_ok<S: AsRef<OsStr>>(args: &[S]) -> Output {
    succeed(command().args(args))
}
