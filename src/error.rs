//! One error type for the library. Messages name the file (when there is one) and what was wrong,
//! because a batch over hundreds of DSLR frames must say which frame failed and why.

use std::path::PathBuf;

/// Every fallible library call returns this.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading or writing a file failed at the operating-system level.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A file was read but its content is not a usable image (corrupt, truncated, unsupported).
    #[error("{path}: {reason}")]
    BadImage { path: PathBuf, reason: String },
    /// A file format that tecpiv does not read or write.
    #[error("{path}: unsupported format: {reason}")]
    Unsupported { path: PathBuf, reason: String },
    /// Two inputs that must agree do not (image sizes, grids).
    #[error("mismatched inputs: {0}")]
    Mismatch(String),
    /// A setting that cannot work (window larger than the image, zero step, bad key).
    #[error("invalid setting: {0}")]
    Settings(String),
    /// No usable GPU adapter, or the GPU failed.
    #[error("GPU: {0}")]
    Gpu(String),
    /// A data file (not an image) was read but its content is not what it should hold.
    #[error("{path}: unreadable data: {reason}")]
    BadData { path: PathBuf, reason: String },
    /// Writing an output file failed for a reason other than I/O.
    #[error("{path}: cannot write output: {reason}")]
    Output { path: PathBuf, reason: String },
}

impl Error {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    /// A corrupt or unreadable image.
    pub fn bad_image(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        Error::BadImage {
            path: path.into(),
            reason: reason.into(),
        }
    }
}

/// Shorthand used throughout the crate.
pub type Result<T> = std::result::Result<T, Error>;

/// `Ok` where `ok`, else the settings error that `rule` words: the form of a parameter check.
pub fn require(ok: bool, rule: impl FnOnce() -> String) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(Error::Settings(rule()))
    }
}
