//! The report's header: what made it (commit, command), on what machine, when and how long.

use super::Context;
use std::process::Command;

/// The first line of `cmd args` that succeeded, trimmed.
fn output(cmd: &str, args: &[&str]) -> Option<String> {
    let out = Command::new(cmd).args(args).output().ok()?;
    let text = String::from_utf8(out.stdout).ok()?;
    (out.status.success() && !text.trim().is_empty()).then(|| text.trim().to_string())
}

/// The value of `key` in a `key : value` file such as /proc/cpuinfo.
fn proc_value(file: &str, key: &str) -> Option<String> {
    let text = std::fs::read_to_string(file).ok()?;
    text.lines()
        .find(|l| l.starts_with(key))
        .and_then(|l| l.split(':').nth(1))
        .map(|v| v.trim().to_string())
}

/// CPU model, cores and memory, as /proc tells them.
pub fn machine() -> String {
    let model = proc_value("/proc/cpuinfo", "model name").unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let memory = proc_value("/proc/meminfo", "MemTotal")
        .and_then(|v| v.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(String::new(), |kb| format!(", {:.0} GiB", kb / 1048576.0));
    format!("{model}, {cores} cores{memory}")
}

pub fn header(ctx: &Context, seconds: f64) -> String {
    let commit = std::env::var("TECPIV_COMMIT")
        .ok()
        .or_else(|| output("git", &["rev-parse", "--short=12", "HEAD"]))
        .unwrap_or_else(|| "unknown".into());
    let dirty = output("git", &["status", "--porcelain", "--untracked-files=no"])
        .map_or("", |_| " (with uncommitted changes)");
    let date = output("date", &["-u", "+%Y-%m-%d %H:%M UTC"]).unwrap_or_default();
    let load = std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|l| l.split_whitespace().next().map(str::to_string))
        .unwrap_or_else(|| "?".into());
    let (mode, command) = if ctx.quick {
        ("quick (reduced sizes)", "tecpiv validate --quick -o DIR")
    } else {
        (
            "full (the paper's sizes)",
            "tecpiv validate -o docs/validation",
        )
    };
    let peers = match &ctx.peers {
        Some(p) => p.describe(),
        None => {
            "not run (`--peers PYTHON` names a Python with `openpiv`, and `fluidimage` for it too)"
                .into()
        }
    };
    format!(
        "# tecpiv validation report\n\n\
         The TecPIV paper's synthetic tests (Boutelier, §4) and cases beyond them, each measured \
         against its analytic field. Regenerate with `{command}` (add `--peers PYTHON` for the \
         peers' numbers); `cargo test --release --test integration -- validate_quick` runs the quick \
         report and asserts its checks.\n\n\
         | | |\n|---|---|\n\
         | run | {mode} |\n\
         | commit | {commit}{dirty} |\n\
         | machine | {} |\n\
         | CPU engine | {} threads |\n\
         | date | {date} |\n\
         | load average at the end | {load} |\n\
         | time | {seconds:.0} s |\n\
         | peers | {peers} |\n\n\
         Errors are deterministic (each image is a function of its seed); times depend on the \
         machine and its load.\n\n{}",
        machine(),
        ctx.cpu.threads().count(),
        if ctx.peers.is_some() { PEERS } else { "" },
    )
}

/// How the peers are run, said once for every section.
const PEERS: &str = "Peers run on the same frames in the same run, with the same windows and \
    overlap, from `benches/validate_peers.py`: OpenPIV windef with its default validation and \
    replacement (image deformation between passes); fluidimage's `WorkPIV` with its default \
    correlation, 2-D Gaussian sub-pixel fit and fix of false vectors (window offset by the \
    rounded displacement between passes, no deformation), its final field interpolated \
    linearly on the last grid. Their times are their correlation alone, images in memory.\n\n";
