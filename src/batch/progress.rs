//! One progress line on stderr: pairs done, pairs/s and ETA. Rewritten in place on a terminal;
//! in a log (Slurm, a pipe) a new line at most every few seconds, so logs stay short.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

pub struct Progress {
    total: usize,
    start: Instant,
    last: Option<Instant>,
    terminal: bool,
    enabled: bool,
}

/// Seconds as `1h02m`, `3m05s` or `12s`.
pub fn human(seconds: f64) -> String {
    if !seconds.is_finite() {
        return "?".into();
    }
    let s = seconds.round() as u64;
    match s {
        0..=59 => format!("{s}s"),
        60..=3599 => format!("{}m{:02}s", s / 60, s % 60),
        _ => format!("{}h{:02}m", s / 3600, (s % 3600) / 60),
    }
}

impl Progress {
    /// Progress over `total` pairs to compute; `enabled` false prints nothing.
    pub fn new(total: usize, enabled: bool) -> Progress {
        Progress {
            total,
            start: Instant::now(),
            last: None,
            terminal: std::io::stderr().is_terminal(),
            enabled,
        }
    }

    /// `done` pairs handled so far (computed or failed), `failed` of them failed; `name` is
    /// the pair just handled.
    pub fn update(&mut self, done: usize, failed: usize, name: &str) {
        if !self.enabled {
            return;
        }
        let now = Instant::now();
        let due = self.terminal
            || done == self.total
            || self.last.is_none_or(|t| now - t >= Duration::from_secs(5));
        if !due {
            return;
        }
        self.last = Some(now);
        let elapsed = (now - self.start).as_secs_f64();
        let rate = done as f64 / elapsed.max(1e-9);
        let eta = (self.total - done) as f64 / rate;
        let failed = if failed > 0 {
            format!(", {failed} failed")
        } else {
            String::new()
        };
        let line = format!(
            "[{done}/{}] {name}: {rate:.2} pairs/s, elapsed {}, ETA {}{failed}",
            self.total,
            human(elapsed),
            human(eta)
        );
        let mut err = std::io::stderr().lock();
        if self.terminal {
            let end = if done == self.total { "\n" } else { "" };
            let _ = write!(err, "\r\x1b[2K{line}{end}");
        } else {
            let _ = writeln!(err, "{line}");
        }
        let _ = err.flush();
    }

    /// Prints a message on its own line (a failure), without breaking the progress line.
    pub fn message(&self, text: &str) {
        let mut err = std::io::stderr().lock();
        if self.terminal && self.enabled {
            let _ = write!(err, "\r\x1b[2K");
        }
        let _ = writeln!(err, "{text}");
    }
}

/// Peak resident memory of this process so far (VmHWM), in MiB; `None` off Linux. Printed
/// with the batch summary, for sizing a cluster job's memory request.
pub fn peak_memory_mib() -> Option<f64> {
    peak_memory_mib_of("self")
}

/// Peak resident memory (VmHWM) of process `pid` ("self" for this one), in MiB; `None` off
/// Linux or when the process is gone.
pub fn peak_memory_mib_of(pid: &str) -> Option<f64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let kb: f64 = status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some(kb / 1024.0)
}

#[cfg(test)]
mod tests {
    #[test]
    fn peak_memory_is_known_on_linux() {
        if cfg!(target_os = "linux") {
            assert!(super::peak_memory_mib().is_some_and(|m| m > 0.0));
        }
    }

    #[test]
    fn durations_read_naturally() {
        assert_eq!(super::human(12.4), "12s");
        assert_eq!(super::human(185.0), "3m05s");
        assert_eq!(super::human(3720.0), "1h02m");
        assert_eq!(super::human(f64::INFINITY), "?");
    }
}
