//! Bounds on sizes, counts and memory, checked before the work they would spoil: a thread
//! count that starts thousands of threads, a filter kernel wider than any frame, or an image
//! whose buffers cannot fit in memory is refused at once with the option it came from.

use crate::error::{Error, Result};

/// Smallest interrogation window (px per axis): a correlation plane of n samples measures
/// shifts below n/2, and a peak needs its 3-point neighbourhood inside that range.
pub const MIN_WINDOW: usize = 4;

/// Largest image (pixels) tecpiv creates or reads: 16× a 64-Mpixel DSLR frame.
pub const MAX_PIXELS: u64 = 1 << 30;

/// Largest Gaussian background kernel (px): weights beyond ±6σ are below 2·10⁻⁸, so a wider
/// kernel than 12σ + 1 only costs time, and σ of a few hundred pixels covers any model.
pub const MAX_BACKGROUND_WINDOW: usize = 4097;

/// Threads per core at most: more only adds scheduling.
const THREADS_PER_CORE: usize = 4;

/// Cores of this machine (1 when unknown).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The largest worker-thread count accepted on this machine.
pub fn max_threads() -> usize {
    THREADS_PER_CORE * cores()
}

/// A worker-thread count from `option`: at least one, at most [`max_threads`].
pub fn check_threads(option: &str, threads: usize) -> Result<()> {
    if threads == 0 {
        return Err(Error::Settings(format!(
            "{option} 0: at least one thread is needed (leave it out for one per core)"
        )));
    }
    if threads > max_threads() {
        return Err(Error::Settings(format!(
            "{option} {threads}: at most {} on this machine ({THREADS_PER_CORE} per core, {} cores)",
            max_threads(),
            cores()
        )));
    }
    Ok(())
}

/// A window of `wx × wy` px named `what`: at least [`MIN_WINDOW`] per axis.
pub fn check_window(what: &str, wx: usize, wy: usize) -> Result<()> {
    if wx < MIN_WINDOW || wy < MIN_WINDOW {
        return Err(Error::Settings(format!(
            "{what} {wx}×{wy} px is below the smallest of {MIN_WINDOW} px: a correlation \
             plane of n px measures shifts below n/2, and a peak needs a pixel on each side"
        )));
    }
    Ok(())
}

/// An image of `width × height` named `what`: at most [`MAX_PIXELS`].
pub fn check_pixels(what: &str, width: usize, height: usize) -> Result<()> {
    let pixels = width as u64 * height as u64;
    if pixels > MAX_PIXELS {
        return Err(Error::Settings(format!(
            "{what} {width}×{height} is {:.1} Gpixel, beyond the largest of {:.1} Gpixel",
            pixels as f64 / 1e9,
            MAX_PIXELS as f64 / 1e9
        )));
    }
    Ok(())
}

/// A Gaussian background kernel of `window` px and σ `sigma` px.
pub fn check_background(window: usize, sigma: f64) -> Result<()> {
    if window > MAX_BACKGROUND_WINDOW {
        return Err(Error::Settings(format!(
            "background window {window} px is beyond the largest of {MAX_BACKGROUND_WINDOW} px \
             (a Gaussian needs no more than 12σ + 1)"
        )));
    }
    if !(sigma.is_finite() && sigma <= window as f64) {
        return Err(Error::Settings(format!(
            "background sigma {sigma} px must be at most the window of {window} px \
             (a wider Gaussian is cut to a box)"
        )));
    }
    Ok(())
}

/// Memory this process may still take (bytes): `MemAvailable` of `/proc/meminfo`, or `None`
/// where it is not known.
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Work named `what` that needs an estimated `bytes`: refused when more than the memory
/// available now (where that is known).
pub fn check_memory(what: &str, bytes: u64) -> Result<()> {
    match available_memory() {
        Some(free) if bytes > free => Err(Error::Settings(format!(
            "{what} needs about {:.1} GiB but {:.1} GiB of memory is available",
            bytes as f64 / GIB,
            free as f64 / GIB
        ))),
        _ => Ok(()),
    }
}

const GIB: f64 = (1u64 << 30) as f64;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_name_the_option_and_the_limit() {
        assert!(check_threads("--threads", 1).is_ok());
        let e = check_threads("--threads", 0).unwrap_err().to_string();
        assert!(e.contains("--threads 0"), "{e}");
        let e = check_threads("--threads", 10_000).unwrap_err().to_string();
        assert!(
            e.contains("--threads 10000") && e.contains("at most"),
            "{e}"
        );
        assert!(check_window("window", 4, 64).is_ok());
        assert!(check_window("window", 3, 64).is_err());
        assert!(check_pixels("image", 32768, 32768).is_ok());
        assert!(check_pixels("image", 100_000, 100_000).is_err());
        assert!(check_background(100, 10.0).is_ok());
        assert!(check_background(100_000, 10.0).is_err());
        assert!(check_background(10, 100.0).is_err());
        assert!(check_memory("a test", u64::MAX).is_err() || available_memory().is_none());
        assert!(check_memory("a test", 1).is_ok());
    }
}
