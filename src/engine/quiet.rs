//! Graphics drivers print to the process's stderr while adapters are probed (Mesa's
//! `XDG_RUNTIME_DIR is invalid or not set` when no display session exists), which a user
//! reads as tecpiv failing. The probe runs with stderr sent to `/dev/null`; tecpiv's own
//! report of what it found is printed afterwards.

/// Runs `f` with file descriptor 2 pointing at `/dev/null`, restored afterwards (also when
/// `f` panics). Where that cannot be arranged, `f` runs as is.
#[cfg(unix)]
pub fn without_stderr<T>(f: impl FnOnce() -> T) -> T {
    use std::os::fd::AsRawFd;
    /// Puts the saved descriptor back on drop.
    struct Restore(i32);
    impl Drop for Restore {
        fn drop(&mut self) {
            // SAFETY: `self.0` is a descriptor this guard duplicated and owns.
            unsafe {
                libc::dup2(self.0, 2);
                libc::close(self.0);
            }
        }
    }
    let Ok(null) = std::fs::OpenOptions::new().write(true).open("/dev/null") else {
        return f();
    };
    // SAFETY: duplicating descriptor 2 has no memory effects; a failure returns −1.
    let saved = unsafe { libc::dup(2) };
    if saved < 0 {
        return f();
    }
    let _restore = Restore(saved);
    // SAFETY: both descriptors are open; dup2 only replaces descriptor 2.
    if unsafe { libc::dup2(null.as_raw_fd(), 2) } < 0 {
        return f();
    }
    f()
}

#[cfg(not(unix))]
pub fn without_stderr<T>(f: impl FnOnce() -> T) -> T {
    f()
}
