//! numpy arrays handed over as native-order bytes (`ndarray.tobytes()`), checked for length.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyBytes;

fn words<T>(
    bytes: &Bound<'_, PyBytes>,
    n: usize,
    name: &str,
    from: impl Fn([u8; 4]) -> T,
) -> PyResult<Vec<T>> {
    let raw = bytes.as_bytes();
    if raw.len() != n * 4 {
        return Err(PyValueError::new_err(format!(
            "{name}: {} bytes do not hold {n} 4-byte values",
            raw.len()
        )));
    }
    Ok(raw
        .chunks_exact(4)
        .map(|c| from([c[0], c[1], c[2], c[3]]))
        .collect())
}

pub fn f32s(bytes: &Bound<'_, PyBytes>, n: usize, name: &str) -> PyResult<Vec<f32>> {
    words(bytes, n, name, f32::from_ne_bytes)
}

pub fn i32s(bytes: &Bound<'_, PyBytes>, n: usize, name: &str) -> PyResult<Vec<i32>> {
    words(bytes, n, name, i32::from_ne_bytes)
}
