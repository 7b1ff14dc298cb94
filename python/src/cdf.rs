//! A NetCDF classic file as plain Python values, for the Python layer to wrap in an
//! `xarray.Dataset` and decode as `xarray.open_dataset` does. The fields themselves are written
//! by tecpiv's own NetCDF writer, so the Dataset has the file's layout by construction, and no
//! NetCDF library is needed on the Python side.

use netcdf3::{Attribute, DataType, DataVector, FileReader};
use pyo3::exceptions::PyOSError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use std::path::Path;

/// `{"dims": {name: size}, "attrs": {...}, "vars": {name: (dims, dtype, bytes, attrs)}}`,
/// variables in file order, data in native byte order.
pub fn read<'py>(py: Python<'py>, path: &Path) -> PyResult<Bound<'py, PyDict>> {
    let fail = |e: &dyn std::fmt::Debug| {
        PyOSError::new_err(format!(
            "{}: not a readable NetCDF-3 file: {e:?}",
            path.display()
        ))
    };
    let mut reader = FileReader::open(path).map_err(|e| fail(&e))?;
    let out = PyDict::new(py);
    let dims = PyDict::new(py);
    let mut layout = Vec::new();
    {
        let set = reader.data_set();
        for d in set.get_dims() {
            dims.set_item(d.name(), d.size())?;
        }
        out.set_item("attrs", attributes(py, &set.get_global_attrs())?)?;
        for var in set.get_vars() {
            let names = PyList::new(py, var.dim_names())?;
            layout.push((
                var.name().to_string(),
                names,
                attributes(py, &var.get_attrs())?,
            ));
        }
    }
    out.set_item("dims", dims)?;
    let vars = PyDict::new(py);
    for (name, dim_names, attrs) in layout {
        let data = reader.read_var(&name).map_err(|e| fail(&e))?;
        let (dtype, bytes) = raw(&data);
        vars.set_item(name, (dim_names, dtype, PyBytes::new(py, &bytes), attrs))?;
    }
    out.set_item("vars", vars)?;
    Ok(out)
}

/// Text attributes as `str`, numeric ones as `(dtype, bytes)` for numpy to rebuild with their
/// type (a scalar for one value, an array for several, as netCDF4 and scipy give them).
fn attributes<'py>(py: Python<'py>, attrs: &[&Attribute]) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    for a in attrs {
        let data = match a.data_type() {
            DataType::U8 => {
                out.set_item(a.name(), a.get_as_string().unwrap_or_default())?;
                continue;
            }
            DataType::I8 => DataVector::I8(a.get_i8().unwrap_or_default().to_vec()),
            DataType::I16 => DataVector::I16(a.get_i16().unwrap_or_default().to_vec()),
            DataType::I32 => DataVector::I32(a.get_i32().unwrap_or_default().to_vec()),
            DataType::F32 => DataVector::F32(a.get_f32().unwrap_or_default().to_vec()),
            DataType::F64 => DataVector::F64(a.get_f64().unwrap_or_default().to_vec()),
        };
        let (dtype, bytes) = raw(&data);
        out.set_item(a.name(), (dtype, PyBytes::new(py, &bytes)))?;
    }
    Ok(out)
}

/// numpy dtype and native-order bytes of a variable.
fn raw(data: &DataVector) -> (&'static str, Vec<u8>) {
    fn bytes<T: Copy, const N: usize>(v: &[T], to: impl Fn(T) -> [u8; N]) -> Vec<u8> {
        v.iter().flat_map(|&x| to(x)).collect()
    }
    match data {
        DataVector::I8(v) => ("i1", bytes(v, i8::to_ne_bytes)),
        DataVector::U8(v) => ("S1", v.clone()),
        DataVector::I16(v) => ("i2", bytes(v, i16::to_ne_bytes)),
        DataVector::I32(v) => ("i4", bytes(v, i32::to_ne_bytes)),
        DataVector::F32(v) => ("f4", bytes(v, f32::to_ne_bytes)),
        DataVector::F64(v) => ("f8", bytes(v, f64::to_ne_bytes)),
    }
}
