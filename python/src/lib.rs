//! The compiled half of the `tecpiv` Python package: each function parses its keywords with
//! the command's own clap definition, runs the library with the GIL released, and hands the
//! result back through tecpiv's own NetCDF writer (see [`cdf`]). The `tecpiv` Python module
//! wraps these in numpy and xarray.

mod arrays;
mod cdf;
mod errors;
mod flags;
mod frames;
mod runtimes;

use errors::to_py;
use frames::Frame;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use std::path::PathBuf;
use tecpiv::cli::piv::{process_pair, PivArgs};
use tecpiv::cli::post::PostArgs;
use tecpiv::cli::run::RunArgs;
use tecpiv::cli::synth::SynthArgs;
use tecpiv::field::{Status, VectorField};
use tecpiv::grid::Grid;
use tecpiv::output::{self, Format};
use tecpiv::pipeline::Pipeline;

/// A scratch directory for the NetCDF hand-over, removed when dropped.
fn scratch() -> PyResult<tempfile::TempDir> {
    tempfile::Builder::new()
        .prefix("tecpiv-py")
        .tempdir()
        .map_err(|e| PyOSError::new_err(format!("cannot create a temporary directory: {e}")))
}

/// `field` in the layout of tecpiv's NetCDF file (see [`cdf::read`]).
fn field_dict<'py>(py: Python<'py>, field: &VectorField) -> PyResult<Bound<'py, PyDict>> {
    let dir = scratch()?;
    let path = dir.path().join("field.nc");
    py.allow_threads(|| output::write_field_as(&path, field, Format::NetCdf))
        .map_err(to_py)?;
    cdf::read(py, &path)
}

/// `tecpiv piv` on two frames (paths or `(bytes, width, height, channels)` of float32) with
/// the command's flags; the field as a NetCDF dictionary.
#[pyfunction]
fn piv<'py>(
    py: Python<'py>,
    frame_a: &Bound<'py, PyAny>,
    frame_b: &Bound<'py, PyAny>,
    flags: Vec<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let a = Frame::extract(frame_a, "frame_a")?;
    let b = Frame::extract(frame_b, "frame_b")?;
    let names = [a.label("frame_a"), b.label("frame_b")];
    let mut argv = flags;
    argv.extend(["--output".into(), "field.nc".into(), "--".into()]);
    argv.extend(names.iter().cloned());
    let args: PivArgs = flags::parse("tecpiv.piv", &argv)?;
    let field = py
        .allow_threads(|| {
            let pipeline = Pipeline::new(args.pair_settings()?)?;
            let rt = runtimes::cached(&args.backend, args.threads)?;
            let (ia, ib) = rt
                .threads()
                .install(|| frames::pair(&a, &b, args.enhance.grey_from))?;
            process_pair(&pipeline, &rt, (&ia, &ib), names).map(|(field, _)| field)
        })
        .map_err(to_py)?;
    field_dict(py, &field)
}

/// Frames A and B (float32 bytes), width, height, bits per sample, the exact field.
type SynthPair<'py> = (
    Bound<'py, PyBytes>,
    Bound<'py, PyBytes>,
    usize,
    usize,
    u32,
    Bound<'py, PyDict>,
);

/// `tecpiv synth` for one pair, in memory: (frame A, frame B as float32 bytes, width, height,
/// bits, the exact field as a NetCDF dictionary).
#[pyfunction]
fn synth<'py>(py: Python<'py>, flags: Vec<String>) -> PyResult<SynthPair<'py>> {
    let args: SynthArgs = flags::parse("tecpiv.synth", &flags)?;
    if args.frames != 2 {
        return Err(PyValueError::new_err(
            "tecpiv.synth renders one pair (frames=2); `tecpiv synth` writes series",
        ));
    }
    let (width, height) = args.size;
    let (a, b, exact) = py
        .allow_threads(|| {
            let (settings, flow, grid) = args.checked()?;
            let (a, b) =
                tecpiv::synth::try_render_pair(width, height, &settings, &flow, args.seed)?;
            Ok::<_, tecpiv::Error>((a, b, tecpiv::synth::exact_field(&flow, &grid)))
        })
        .map_err(to_py)?;
    let bytes = |data: &[f32]| {
        let raw: Vec<u8> = data.iter().flat_map(|v| v.to_ne_bytes()).collect();
        PyBytes::new(py, &raw)
    };
    Ok((
        bytes(&a.data),
        bytes(&b.data),
        width,
        height,
        args.bits,
        field_dict(py, &exact)?,
    ))
}

/// A field or series file written by tecpiv, as a NetCDF dictionary.
#[pyfunction]
fn open<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    if !path.is_file() {
        return Err(PyOSError::new_err(format!(
            "{}: no such file",
            path.display()
        )));
    }
    cdf::read(py, &path)
}

/// `tecpiv run PROJECT` with the command's flags: true when every selected pair succeeded,
/// and the path of the project's series file.
#[pyfunction]
fn run(py: Python<'_>, flags: Vec<String>) -> PyResult<(bool, PathBuf)> {
    let args: RunArgs = flags::parse("tecpiv.run", &flags)?;
    py.allow_threads(|| {
        let code = tecpiv::cli::run::run(&args)?;
        let project = tecpiv::project::Project::load(&args.project)?;
        let series = project.output.directory.join(tecpiv::batch::SERIES_NAME);
        Ok((code == tecpiv::cli::ExitCode::Success, series))
    })
    .map_err(to_py)
}

/// `--derivatives` with its flags (`--dt`, `--scale`, `--derivative-scheme`) on a pixel field
/// given by its grid (`nx, ny` and the eight grid attributes of the NetCDF file) and its
/// per-vector arrays; the field with its derivatives as a NetCDF dictionary.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn derivatives<'py>(
    py: Python<'py>,
    grid: [usize; 10],
    u: &Bound<'py, PyBytes>,
    v: &Bound<'py, PyBytes>,
    status: &Bound<'py, PyBytes>,
    interpolated: &Bound<'py, PyBytes>,
    delta_t: Option<f64>,
    flags: Vec<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let post: PostArgs = flags::parse("tecpiv.derivatives", &flags)?;
    let settings = post.settings().map_err(to_py)?;
    let Some(d) = settings.derivatives else {
        return Err(PyValueError::new_err(
            "derivatives: --derivatives is not set",
        ));
    };
    let [nx, ny, window_x, window_y, step_x, step_y, origin_x, origin_y, image_width, image_height] =
        grid;
    let mut field = VectorField::zeros(Grid {
        nx,
        ny,
        window_x,
        window_y,
        step_x,
        step_y,
        origin_x,
        origin_y,
        image_width,
        image_height,
    });
    let n = field.len();
    let codes = arrays::i32s(status, n, "status")?;
    field.status = codes
        .iter()
        .map(|&c| {
            u8::try_from(c)
                .ok()
                .and_then(Status::from_code)
                .ok_or_else(|| {
                    PyValueError::new_err(format!("derivatives: {c} is not a vector status"))
                })
        })
        .collect::<PyResult<_>>()?;
    field.u = arrays::f32s(u, n, "u")?;
    field.v = arrays::f32s(v, n, "v")?;
    field.interpolated = arrays::i32s(interpolated, n, "interpolated")?
        .iter()
        .map(|&i| i != 0)
        .collect();
    field.delta_t = delta_t;
    py.allow_threads(|| {
        tecpiv::derivatives::compute_with(&mut field, d.scale_px_per_mm, d.dt, d.scheme)
    })
    .map_err(to_py)?;
    field_dict(py, &field)
}

#[pymodule]
fn _tecpiv(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", tecpiv::VERSION)?;
    m.add("GRID_ATTRS", tecpiv::output::GRID_ATTRS.to_vec())?;
    m.add_function(wrap_pyfunction!(piv, m)?)?;
    m.add_function(wrap_pyfunction!(synth, m)?)?;
    m.add_function(wrap_pyfunction!(open, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(derivatives, m)?)?;
    Ok(())
}
