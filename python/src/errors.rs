//! tecpiv's errors as Python exceptions: bad settings and mismatched inputs are `ValueError`,
//! files that cannot be read or written `OSError`, a GPU failure `RuntimeError`; each carries
//! tecpiv's message.

use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::PyErr;
use tecpiv::Error;

pub fn to_py(e: Error) -> PyErr {
    let message = e.to_string();
    match e {
        Error::Settings(_) | Error::Mismatch(_) => PyValueError::new_err(message),
        Error::Io { .. }
        | Error::BadImage { .. }
        | Error::BadData { .. }
        | Error::Unsupported { .. } => PyOSError::new_err(message),
        Error::Output { .. } => PyOSError::new_err(message),
        Error::Gpu(_) => PyRuntimeError::new_err(message),
    }
}

/// A keyword that the command line's parser rejects, with its explanation (no usage block).
pub fn bad_keyword(e: clap::Error) -> PyErr {
    let text = e.render().to_string();
    let text = text.split("\n\nUsage:").next().unwrap_or(&text);
    let text = text.trim().trim_start_matches("error: ");
    PyValueError::new_err(text.to_string())
}
