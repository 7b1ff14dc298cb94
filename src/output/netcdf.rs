//! NetCDF classic (CDF-1, or CDF-2 when a series outgrows 2 GiB offsets) in the layout that
//! xarray and pivpy read: dims `y, x` for one field, `t, y, x` for a series (`t` unlimited, one
//! record per pair, so a series streams frame by frame); 1-D coordinates `x`, `y` (`t`);
//! variables `u`, `v`, `chc`, `status`, `interpolated`, `snr`, `peak_ratio` and every extra
//! field, each with `units` and `long_name`; float variables have `_FillValue = NaN`. The grid
//! parameters are global attributes so that [`read`] rebuilds the exact
//! [`Grid`](crate::grid::Grid).
//!
//! A calibrated field has `x`, `y` in mm (board axes, y up) when its vectors lie on rows and
//! columns (rectified frames); otherwise `x`, `y` stay the pixel centres in the camera image and
//! 2-D auxiliary coordinates `x_world`, `y_world` (y, x) give each vector's board position, named
//! in the `coordinates` attribute of `u` and `v` (CF). `u`, `v` are then in mm, v up.

use super::title;
use crate::error::{Error, Result};
use crate::field::{PhysicalPositions, Space, Status, VectorField, PIXEL_UNIT};
use crate::image_io::atomic::write_atomically;
use netcdf3::{DataSet, DataType, FileWriter, Version};
use std::cell::RefCell;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::Path;
use std::rc::Rc;

mod read;
pub use read::{read, read_series};

/// Schema tag pivpy looks for.
const PIVPY_SCHEMA_VERSION: &str = "1";

/// Global attributes holding the grid, in [`Grid`](crate::grid::Grid) field order (after nx, ny).
pub const GRID_ATTRS: [&str; 8] = [
    "grid_window_x",
    "grid_window_y",
    "grid_step_x",
    "grid_step_y",
    "grid_origin_x",
    "grid_origin_y",
    "image_width",
    "image_height",
];

/// Per-vector variables that are not extras: (name, type, units, long_name). Flags are NC_INT:
/// the netcdf3 crate pads short integer attributes (`flag_values`) with fill bytes where the
/// format wants zeros, which its own reader then rejects.
const FIXED_VARS: [(&str, DataType, &str, &str); 7] = [
    (
        "u",
        DataType::F32,
        PIXEL_UNIT,
        "displacement along +x (right)",
    ),
    (
        "v",
        DataType::F32,
        PIXEL_UNIT,
        "displacement along +y (down)",
    ),
    ("chc", DataType::I32, "1", "usable vector (valid or filled)"),
    ("status", DataType::I32, "1", "vector status"),
    ("interpolated", DataType::I32, "1", "filled by replacement"),
    (
        "snr",
        DataType::F32,
        "1",
        "correlation signal-to-noise ratio",
    ),
    (
        "peak_ratio",
        DataType::F32,
        "1",
        "first to second peak ratio",
    ),
];

/// Global attribute of a series naming each step's two frames: a JSON list of [A, B] file
/// names (without directories).
pub const PAIR_FILES_ATTR: &str = "pair_files";

/// What a series records of the pair of each step: its frames and the time of the first.
#[derive(Clone, Debug, PartialEq)]
pub struct PairRecord {
    /// Frames A and B (paths; the file keeps their names).
    pub frames: [String; 2],
    /// Time of frame A, in the series' time units.
    pub t_a: f64,
}

/// Fields of a series file, with the time of each.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub fields: Vec<VectorField>,
    /// Time of each pair's second frame (the `t` coordinate).
    pub times: Vec<f64>,
    /// Time of each pair's first frame (`t_a`), NaN where the file does not say.
    pub start_times: Vec<f64>,
    /// Names of each step's frames A and B (`pair_files`); empty when the file has none.
    pub pair_files: Vec<[String; 2]>,
    /// `units` of the `t` coordinate.
    pub time_units: String,
}

fn output_error(path: &Path, what: impl std::fmt::Debug) -> Error {
    Error::Output {
        path: path.to_path_buf(),
        reason: format!("NetCDF: {what:?}"),
    }
}

/// Writes one field with dims (y, x).
pub fn write(path: &Path, field: &VectorField) -> Result<()> {
    let set = define(path, field, None)?;
    write_dataset(path, &set, |w| {
        write_coords(path, w, field)?;
        for (name, values) in per_vector(field) {
            match values {
                Values::F32(v) => w.write_var_f32(name, &v),
                Values::I32(v) => w.write_var_i32(name, &v),
            }
            .map_err(|e| output_error(path, e))?;
        }
        Ok(())
    })
}

/// Writes a series with dims (t, y, x); `times` are the `t` coordinate (units "frame").
pub fn write_series(path: &Path, fields: &[VectorField], times: &[f64]) -> Result<()> {
    let first = fields.first().ok_or_else(|| Error::Output {
        path: path.to_path_buf(),
        reason: "a series needs at least one field".into(),
    })?;
    if fields.len() != times.len() {
        return Err(Error::Mismatch(format!(
            "{}: {} fields but {} times",
            path.display(),
            fields.len(),
            times.len()
        )));
    }
    write_series_with(path, first, times, "frame", |i| Ok(fields[i].clone()))
}

/// Writes a series whose fields come one at a time from `next(i)`, so memory does not grow with
/// the number of frames. Every field must have the grid and extra fields of `template`. The
/// time of each pair's first frame (`t_a`) is `t` less the field's Δt.
pub fn write_series_with<F>(
    path: &Path,
    template: &VectorField,
    times: &[f64],
    time_units: &str,
    next: F,
) -> Result<()>
where
    F: FnMut(usize) -> Result<VectorField>,
{
    write_series_of_pairs(path, template, times, time_units, &[], next)
}

/// [`write_series_with`] recording each step's pair: its frames' names (`pair_files`) and the
/// time of its first frame (`t_a`). `pairs` has one record per time, or none.
pub fn write_series_of_pairs<F>(
    path: &Path,
    template: &VectorField,
    times: &[f64],
    time_units: &str,
    pairs: &[PairRecord],
    mut next: F,
) -> Result<()>
where
    F: FnMut(usize) -> Result<VectorField>,
{
    if !pairs.is_empty() && pairs.len() != times.len() {
        return Err(Error::Mismatch(format!(
            "{}: {} times but {} pair records",
            path.display(),
            times.len(),
            pairs.len()
        )));
    }
    super::check_field(path, template)?;
    if times.is_empty() {
        return Err(Error::Output {
            path: path.to_path_buf(),
            reason: "a series needs at least one time".into(),
        });
    }
    let set = define(path, template, Some((times.len(), time_units, pairs)))?;
    write_dataset(path, &set, |w| {
        write_coords(path, w, template)?;
        for (i, &t) in times.iter().enumerate() {
            let field = next(i)?;
            super::check_field(path, &field)?;
            if field.grid != template.grid
                || field.space != template.space
                || field.extra.len() != template.extra.len()
                || field
                    .extra
                    .iter()
                    .zip(&template.extra)
                    .any(|(a, b)| a.name != b.name)
            {
                return Err(Error::Mismatch(format!(
                    "{}: frame {i} has another grid, positions or extra fields than frame 0",
                    path.display()
                )));
            }
            let t_a = match pairs.get(i) {
                Some(p) => p.t_a,
                None => field.delta_t.map_or(f64::NAN, |dt| t - dt),
            };
            w.write_record_f64("t", i, &[t])
                .and_then(|_| w.write_record_f64("t_a", i, &[t_a]))
                .map_err(|e| output_error(path, e))?;
            for (name, values) in per_vector(&field) {
                match values {
                    Values::F32(v) => w.write_record_f32(name, i, &v),
                    Values::I32(v) => w.write_record_i32(name, i, &v),
                }
                .map_err(|e| output_error(path, e))?;
            }
        }
        Ok(())
    })
}

/// The file name of `path` without its directory.
fn file_name(path: &str) -> String {
    Path::new(path)
        .file_name()
        .map_or_else(|| path.to_string(), |n| n.to_string_lossy().into_owned())
}

enum Values {
    F32(Vec<f32>),
    I32(Vec<i32>),
}

/// Every per-vector variable of `field` with its data, in file order.
fn per_vector(field: &VectorField) -> Vec<(&str, Values)> {
    let n = field.len();
    let mut out = vec![
        ("u", Values::F32(field.u.clone())),
        ("v", Values::F32(field.v.clone())),
        (
            "chc",
            Values::I32((0..n).map(|k| i32::from(field.chc(k))).collect()),
        ),
        (
            "status",
            Values::I32(field.status.iter().map(|s| i32::from(s.code())).collect()),
        ),
        (
            "interpolated",
            Values::I32(field.interpolated.iter().map(|&b| i32::from(b)).collect()),
        ),
        ("snr", Values::F32(field.snr.clone())),
        ("peak_ratio", Values::F32(field.peak_ratio.clone())),
    ];
    out.extend(
        field
            .extra
            .iter()
            .map(|e| (e.name.as_str(), Values::F32(e.values.clone()))),
    );
    out
}

/// Names of the 2-D board positions of a calibrated field whose grid is bent.
const WORLD_VARS: [&str; 2] = ["x_world", "y_world"];

/// The 1-D coordinates of `field` and, when its vectors are not on rows and columns, its
/// per-vector physical positions.
fn coordinates(field: &VectorField) -> (Vec<f64>, Vec<f64>, Option<&PhysicalPositions>) {
    match (field.axes(), &field.space) {
        (Some((xs, ys)), _) => (xs, ys, None),
        (None, Space::Physical(p)) => (field.grid.xs(), field.grid.ys(), Some(p)),
        (None, Space::Pixels) => (field.grid.xs(), field.grid.ys(), None),
    }
}

fn write_coords(path: &Path, w: &mut FileWriter, field: &VectorField) -> Result<()> {
    let (xs, ys, world) = coordinates(field);
    w.write_var_f64("x", &xs)
        .and_then(|_| w.write_var_f64("y", &ys))
        .map_err(|e| output_error(path, e))?;
    if let Some(p) = world {
        w.write_var_f64(WORLD_VARS[0], &p.x)
            .and_then(|_| w.write_var_f64(WORLD_VARS[1], &p.y))
            .map_err(|e| output_error(path, e))?;
    }
    Ok(())
}

/// The header: dimensions, variables, attributes. `series` = (frames, time units, records of
/// the pairs).
fn define(
    path: &Path,
    field: &VectorField,
    series: Option<(usize, &str, &[PairRecord])>,
) -> Result<DataSet> {
    let mut d = DataSet::new();
    let g = &field.grid;
    let err = |e: netcdf3::InvalidDataSet| output_error(path, e);
    let dims: &[&str] = if let Some((frames, time_units, pairs)) = series {
        d.set_unlimited_dim("t", frames).map_err(err)?;
        d.add_var_f64("t", &["t"]).map_err(err)?;
        d.add_var_attr_string("t", "units", time_units)
            .map_err(err)?;
        d.add_var_attr_string("t", "long_name", "time of the pair's second frame")
            .map_err(err)?;
        d.add_var_f64("t_a", &["t"]).map_err(err)?;
        d.add_var_attr_string("t_a", "units", time_units)
            .map_err(err)?;
        d.add_var_attr_string("t_a", "long_name", "time of the pair's first frame")
            .map_err(err)?;
        if !pairs.is_empty() {
            let names: Vec<[String; 2]> = pairs
                .iter()
                .map(|p| p.frames.clone().map(|f| file_name(&f)))
                .collect();
            let json = serde_json::to_string(&names).expect("strings serialise");
            d.add_global_attr_string(PAIR_FILES_ATTR, json)
                .map_err(err)?;
        }
        &["t", "y", "x"]
    } else {
        &["y", "x"]
    };
    d.add_fixed_dim("y", g.ny).map_err(err)?;
    d.add_fixed_dim("x", g.nx).map_err(err)?;
    let (_, _, world) = coordinates(field);
    let physical = matches!(field.space, Space::Physical(_));
    let axes: [(&str, &str, &str); 2] = match (physical, world) {
        (true, None) => [
            (
                "y",
                field.length_unit(),
                "board y of the window centre (up)",
            ),
            (
                "x",
                field.length_unit(),
                "board x of the window centre (right)",
            ),
        ],
        (true, Some(_)) => [
            ("y", PIXEL_UNIT, "camera image y (row, down)"),
            ("x", PIXEL_UNIT, "camera image x (column, right)"),
        ],
        (false, _) => [
            ("y", PIXEL_UNIT, "y of the window centre (row, down)"),
            ("x", PIXEL_UNIT, "x of the window centre (column, right)"),
        ],
    };
    for (name, units, long_name) in axes {
        d.add_var_f64(name, &[name]).map_err(err)?;
        d.add_var_attr_string(name, "units", units).map_err(err)?;
        d.add_var_attr_string(name, "long_name", long_name)
            .map_err(err)?;
    }
    if let Some(p) = world {
        for (name, long_name) in WORLD_VARS.iter().zip([
            "board x of the vector (right)",
            "board y of the vector (up)",
        ]) {
            d.add_var_f64(name, &["y", "x"]).map_err(err)?;
            d.add_var_attr_string(name, "units", &p.unit).map_err(err)?;
            d.add_var_attr_string(name, "long_name", long_name)
                .map_err(err)?;
        }
    }
    let mut vars: Vec<(String, DataType, String, String)> = FIXED_VARS
        .iter()
        .map(|(n, t, u, l)| (n.to_string(), t.clone(), u.to_string(), l.to_string()))
        .collect();
    if physical {
        let unit = field.length_unit().to_string();
        vars[0].2 = unit.clone();
        vars[0].3 = "displacement along board x (right)".into();
        vars[1].2 = unit;
        vars[1].3 = "displacement along board y (up)".into();
    }
    vars.extend(field.extra.iter().map(|e| {
        (
            e.name.clone(),
            DataType::F32,
            e.units.clone(),
            e.long_name.clone(),
        )
    }));
    for (name, ty, units, long_name) in &vars {
        d.add_var(name, dims, ty.clone()).map_err(err)?;
        d.add_var_attr_string(name, "units", units).map_err(err)?;
        d.add_var_attr_string(name, "long_name", long_name)
            .map_err(err)?;
        if *ty == DataType::F32 {
            d.add_var_attr_f32(name, "_FillValue", vec![FILL_PLACEHOLDER])
                .map_err(err)?;
        }
    }
    let codes: Vec<i32> = (0..=6u8)
        .filter_map(Status::from_code)
        .map(|s| i32::from(s.code()))
        .collect();
    let meanings: Vec<&str> = (0..=6u8)
        .filter_map(Status::from_code)
        .map(Status::name)
        .collect();
    d.add_var_attr_i32("status", "flag_values", codes)
        .map_err(err)?;
    d.add_var_attr_string("status", "flag_meanings", meanings.join(" "))
        .map_err(err)?;
    d.add_var_attr_string("status", "comment", Status::legend())
        .map_err(err)?;
    d.add_var_attr_i32("chc", "flag_values", vec![0, 1])
        .map_err(err)?;
    d.add_var_attr_string("chc", "flag_meanings", "unusable usable")
        .map_err(err)?;
    if world.is_some() {
        for name in ["u", "v"] {
            d.add_var_attr_string(name, "coordinates", WORLD_VARS.join(" "))
                .map_err(err)?;
        }
    }

    let p = &field.provenance;
    d.add_global_attr_string("title", title(field))
        .map_err(err)?;
    d.add_global_attr_string("source", format!("tecpiv {}", crate::VERSION))
        .map_err(err)?;
    d.add_global_attr_string("pivpy_schema_version", PIVPY_SCHEMA_VERSION)
        .map_err(err)?;
    if let Some(dt) = field.delta_t {
        d.add_global_attr_f64("delta_t", vec![dt]).map_err(err)?;
    }
    let inputs = serde_json::to_string(&p.input_files).map_err(|e| output_error(path, e))?;
    for (name, value) in [
        ("tool_version", p.tool_version.as_str()),
        ("engine", p.engine.as_str()),
        ("adapter", p.adapter.as_str()),
        ("input_files", inputs.as_str()),
        ("settings", p.settings.as_str()),
        ("status_legend", Status::legend().as_str()),
        ("stages", field.stages.as_str()),
    ] {
        if name == "stages" && value.is_empty() {
            continue;
        }
        d.add_global_attr_string(name, value).map_err(err)?;
    }
    let grid_values = [
        g.window_x,
        g.window_y,
        g.step_x,
        g.step_y,
        g.origin_x,
        g.origin_y,
        g.image_width,
        g.image_height,
    ];
    for (name, value) in GRID_ATTRS.iter().zip(grid_values) {
        let value = i32::try_from(value).map_err(|_| output_error(path, "grid too large"))?;
        d.add_global_attr_i32(name, vec![value]).map_err(err)?;
    }
    Ok(d)
}

/// `_FillValue` placeholder written through the netcdf3 crate and replaced by NaN afterwards:
/// the crate finds variables by `==`, which a NaN attribute makes fail (NaN ≠ NaN).
const FILL_PLACEHOLDER: f32 = netcdf3::NC_FILL_F32;

/// The file handle the NetCDF writer owns, shared so that we can flush it and patch the header;
/// it keeps a copy of the header bytes while `recording`.
#[derive(Clone)]
struct Shared(Rc<RefCell<SharedInner>>);

struct SharedInner {
    out: BufWriter<std::fs::File>,
    pos: u64,
    recording: bool,
    header: Vec<u8>,
}

impl Write for Shared {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let mut s = self.0.borrow_mut();
        let n = s.out.write(buf)?;
        if s.recording {
            let start = s.pos as usize;
            if s.header.len() < start + n {
                s.header.resize(start + n, 0);
            }
            s.header[start..start + n].copy_from_slice(&buf[..n]);
        }
        s.pos += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.0.borrow_mut().out.flush()
    }
}

impl Seek for Shared {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        let mut s = self.0.borrow_mut();
        s.pos = s.out.seek(to)?;
        Ok(s.pos)
    }
}

impl Shared {
    /// Overwrites every float `_FillValue` placeholder in the header with NaN.
    fn patch_fill_values(&self) -> std::io::Result<()> {
        let mut s = self.0.borrow_mut();
        // Attribute encoding: name length, "_FillValue" padded to 12 bytes, NC_FLOAT (5),
        // one value, the value itself (big-endian).
        let mut pattern = vec![0, 0, 0, 10];
        pattern.extend_from_slice(b"_FillValue\0\0");
        pattern.extend_from_slice(&[0, 0, 0, 5, 0, 0, 0, 1]);
        pattern.extend_from_slice(&FILL_PLACEHOLDER.to_be_bytes());
        let at: Vec<usize> = s
            .header
            .windows(pattern.len())
            .enumerate()
            .filter(|(_, w)| *w == pattern.as_slice())
            .map(|(i, _)| i + pattern.len() - 4)
            .collect();
        for offset in at {
            s.out.seek(SeekFrom::Start(offset as u64))?;
            s.out.write_all(&f32::NAN.to_be_bytes())?;
        }
        s.out.flush()
    }
}

/// Writes the header of `set` (classic, or 64-bit offsets when classic cannot hold it), runs
/// `body` for the data, closes the file; all through the atomic writer.
fn write_dataset<F>(path: &Path, set: &DataSet, body: F) -> Result<()>
where
    F: FnOnce(&mut FileWriter) -> Result<()>,
{
    write_atomically(path, |file| {
        // The atomic writer's own buffer stays empty: everything goes through a clone of its
        // file handle, flushed here before the atomic writer syncs and renames.
        let handle = file.get_ref().try_clone().map_err(|e| Error::io(path, e))?;
        let shared = Shared(Rc::new(RefCell::new(SharedInner {
            out: BufWriter::new(handle),
            pos: 0,
            recording: true,
            header: Vec::new(),
        })));
        let name = path.to_string_lossy();
        let mut writer = FileWriter::open_seek_write(&name, Box::new(shared.clone()))
            .map_err(|e| output_error(path, e))?;
        match writer.set_def(set, Version::Classic, 0) {
            Ok(()) => {}
            Err(netcdf3::WriteError::ClassicVersionNotPossible) => {
                writer = FileWriter::open_seek_write(&name, Box::new(shared.clone()))
                    .map_err(|e| output_error(path, e))?;
                writer
                    .set_def(set, Version::Offset64Bit, 0)
                    .map_err(|e| output_error(path, e))?;
            }
            Err(e) => return Err(output_error(path, e)),
        }
        shared.0.borrow_mut().recording = false;
        body(&mut writer)?;
        writer.close().map_err(|e| output_error(path, e))?;
        shared.patch_fill_values().map_err(|e| Error::io(path, e))?;
        let s = shared.0.borrow();
        s.out.get_ref().sync_all().map_err(|e| Error::io(path, e))
    })
}
