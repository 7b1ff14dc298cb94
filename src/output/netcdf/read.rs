//! Reading the layout [`super`] writes (and the same layout from other tools): the header is
//! checked against the file's size first, then the grid and positions, then frame by frame.

use super::{Series, FIXED_VARS, GRID_ATTRS, PAIR_FILES_ATTR, WORLD_VARS};
use crate::error::{Error, Result};
use crate::field::{ExtraField, PhysicalPositions, Provenance, Space, Status, VectorField};
use crate::grid::Grid;
use crate::output::grid_infer::infer_grid;
use netcdf3::{DataSet, DataType, DataVector, FileReader};
use std::path::Path;

/// Reads a single field (dims y, x), or the only frame of a one-frame series.
pub fn read(path: &Path) -> Result<VectorField> {
    let mut series = read_series(path)?;
    if series.fields.len() != 1 {
        return Err(Error::bad_image(
            path,
            format!(
                "holds a series of {} frames; read it with read_series",
                series.fields.len()
            ),
        ));
    }
    Ok(series.fields.remove(0))
}

/// Reads every frame of a file with dims (t, y, x), or the one field of a (y, x) file (its
/// time is 0).
pub fn read_series(path: &Path) -> Result<Series> {
    let mut file = File::open(path)?;
    let shape = file.shape()?;
    let (grid, space) = file.positions(&shape)?;
    let times = match (shape.series, file.set.has_var("t")) {
        (true, true) => file.f64("t", None)?,
        _ => (0..shape.frames).map(|i| i as f64).collect(),
    };
    let time_units = file
        .set
        .get_var_attr_as_string("t", "units")
        .unwrap_or_else(|| "frame".into());
    let extras = file.extra_names(&shape);
    let delta_t = file
        .set
        .get_global_attr_f64("delta_t")
        .and_then(|v| v.first().copied());
    let provenance = provenance_from(&file.set);
    let stages = file
        .set
        .get_global_attr_as_string("stages")
        .unwrap_or_default();
    let mut fields = Vec::with_capacity(shape.frames);
    for i in 0..shape.frames {
        let mut field = file.frame(grid, shape.series.then_some(i), &extras)?;
        field.delta_t = delta_t;
        field.provenance = provenance.clone();
        field.stages = stages.clone();
        field.space = space.clone();
        fields.push(field);
    }
    let start_times = match (shape.series, file.set.has_var("t_a")) {
        (true, true) => file.f64("t_a", None)?,
        _ => vec![f64::NAN; shape.frames],
    };
    let pair_files = match file.set.get_global_attr_as_string(PAIR_FILES_ATTR) {
        Some(json) => serde_json::from_str::<Vec<[String; 2]>>(&json)
            .ok()
            .filter(|p| p.len() == shape.frames)
            .ok_or_else(|| {
                file.bad(format!(
                    "attribute '{PAIR_FILES_ATTR}' is not a list of {} [A, B] names",
                    shape.frames
                ))
            })?,
        None => Vec::new(),
    };
    Ok(Series {
        fields,
        times,
        start_times,
        pair_files,
        time_units,
    })
}

/// An open file: its header apart from the reader, whose reads need it mutably.
struct File<'a> {
    path: &'a Path,
    set: DataSet,
    r: FileReader,
    len: u64,
}

/// The extent of the fields a file holds.
struct Shape {
    nx: usize,
    ny: usize,
    /// `u` has dims (t, y, x) rather than (y, x).
    series: bool,
    frames: usize,
    /// The dims of `u`, which every per-vector variable shares.
    dims: Vec<String>,
}

impl<'a> File<'a> {
    /// Opens `path` once its header has passed the structural checks and no variable claims
    /// more bytes than the file has.
    fn open(path: &'a Path) -> Result<Self> {
        let bad = |reason: String| Error::bad_image(path, reason);
        let len = std::fs::metadata(path)
            .map_err(|e| Error::io(path, e))?
            .len();
        crate::output::cdf_check::check_header(path)
            .map_err(|e| bad(format!("not a usable NetCDF-3 file: {e}")))?;
        let open = || FileReader::open(path).map_err(|e| bad(format!("not a NetCDF-3 file: {e}")));
        let (set, _) = open()?.close();
        for var in set.get_vars() {
            let bytes = var
                .get_dims()
                .iter()
                .try_fold(var.data_type().size_of() as u64, |acc, d| {
                    acc.checked_mul(d.size() as u64)
                });
            if bytes.is_none_or(|b| b > len) {
                return Err(bad(format!(
                    "variable '{}' is larger than the file",
                    var.name()
                )));
            }
        }
        Ok(File {
            path,
            set,
            r: open()?,
            len,
        })
    }

    fn bad(&self, reason: String) -> Error {
        Error::bad_image(self.path, reason)
    }

    fn dims_of(&self, name: &str) -> Option<Vec<String>> {
        self.set.get_var(name).map(|v| v.dim_names())
    }

    /// The grid's size, whether the file is a series, and how many frames it holds, each
    /// checked against the file's size.
    fn shape(&self) -> Result<Shape> {
        let (len, set) = (self.len, &self.set);
        let nx = set
            .dim_size("x")
            .ok_or_else(|| self.bad("no dimension 'x'".into()))?;
        let ny = set
            .dim_size("y")
            .ok_or_else(|| self.bad("no dimension 'y'".into()))?;
        if nx == 0 || ny == 0 || (nx as u64).saturating_mul(ny as u64) > len {
            return Err(self.bad(format!(
                "dimensions {nx}×{ny} do not fit a file of {len} bytes"
            )));
        }
        let dims = self
            .dims_of("u")
            .ok_or_else(|| self.bad("no variable 'u'".into()))?;
        let series = match dims
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>()
            .as_slice()
        {
            ["y", "x"] => false,
            ["t", "y", "x"] => true,
            other => {
                return Err(self.bad(format!(
                    "'u' has dims {other:?}; tecpiv reads (y, x) or (t, y, x)"
                )))
            }
        };
        let frames = if series {
            set.num_records().unwrap_or(0)
        } else {
            1
        };
        // Each frame holds at least u and v as 4-byte floats: a header claiming more is corrupt.
        if (frames as u64).saturating_mul(8 * (nx * ny) as u64) > len {
            return Err(self.bad(format!(
                "header claims {frames} frames of {nx}×{ny}, more than the file holds"
            )));
        }
        Ok(Shape {
            nx,
            ny,
            series,
            frames,
            dims,
        })
    }

    /// The pixel grid (from the grid attributes, or inferred from pixel coordinates) and the
    /// vectors' positions: pixels, mm axes, or 2-D board positions `x_world`, `y_world`.
    fn positions(&mut self, shape: &Shape) -> Result<(Grid, Space)> {
        let (nx, ny) = (shape.nx, shape.ny);
        let xs = self.f64("x", None)?;
        let ys = self.f64("y", None)?;
        if xs.len() != nx || ys.len() != ny {
            return Err(self.bad("coordinates x, y do not match their dimensions".into()));
        }
        let x_units = self.set.get_var_attr_as_string("x", "units");
        let pixel_axes = x_units.as_deref().is_none_or(crate::field::is_pixel_unit);
        let grid = match grid_from_attrs(&self.set) {
            Some(g) if g.nx == nx && g.ny == ny => g,
            _ if pixel_axes => infer_grid(self.path, &xs, &ys)?,
            _ => {
                return Err(self.bad(format!(
                    "x is in {} but the grid attributes (grid_window_x, …) that give the pixel \
                     grid are missing",
                    x_units.unwrap_or_default()
                )))
            }
        };
        let space = if self.has_world() {
            let unit = self
                .set
                .get_var_attr_as_string(WORLD_VARS[0], "units")
                .unwrap_or_default();
            let x = self.f64(WORLD_VARS[0], None)?;
            let y = self.f64(WORLD_VARS[1], None)?;
            if x.len() != nx * ny || y.len() != nx * ny {
                return Err(self.bad("x_world, y_world do not match the grid".into()));
            }
            Space::Physical(PhysicalPositions { unit, x, y })
        } else if pixel_axes {
            Space::Pixels
        } else {
            Space::Physical(PhysicalPositions {
                unit: x_units.unwrap_or_default(),
                x: (0..nx * ny).map(|k| xs[k % nx]).collect(),
                y: (0..nx * ny).map(|k| ys[k / nx]).collect(),
            })
        };
        Ok((grid, space))
    }

    /// Both 2-D board coordinates are there on the (y, x) grid.
    fn has_world(&self) -> bool {
        WORLD_VARS
            .iter()
            .all(|n| self.dims_of(n).is_some_and(|d| d == ["y", "x"]))
    }

    /// Per-vector variables beyond the fixed ones (and the board coordinates): the extra
    /// fields, byte variables left out.
    fn extra_names(&self, shape: &Shape) -> Vec<String> {
        let world = self.has_world();
        self.set
            .get_var_names()
            .into_iter()
            .filter(|n| !FIXED_VARS.iter().any(|(f, ..)| f == n))
            .filter(|n| !(world && WORLD_VARS.contains(&n.as_str())))
            .filter(|n| self.dims_of(n).as_ref() == Some(&shape.dims))
            .filter(|n| !matches!(self.set.var_data_type(n), Some(DataType::U8)))
            .collect()
    }

    /// Record `rec` (or the whole variables of a single field) as a field on `grid`.
    fn frame(&mut self, grid: Grid, rec: Option<usize>, extras: &[String]) -> Result<VectorField> {
        let n = grid.len();
        let mut field = VectorField::zeros(grid);
        field.u = self.f32("u", rec)?;
        field.v = self.f32("v", rec)?;
        let chc = self.optional("chc", rec)?;
        field.status = match (self.optional("status", rec)?, chc) {
            (Some(codes), _) => codes
                .iter()
                .map(|&c| {
                    (c.fract() == 0.0 && (0.0..=6.0).contains(&c))
                        .then(|| Status::from_code(c as u8))
                        .flatten()
                        .ok_or_else(|| self.bad(format!("status {c} is not a code 0–6")))
                })
                .collect::<Result<_>>()?,
            // No reason is known for an unusable vector: masked is the cautious reading,
            // because replacement never fills masked vectors.
            (None, Some(chc)) => chc
                .iter()
                .map(|&c| {
                    if c != 0.0 {
                        Status::Valid
                    } else {
                        Status::Masked
                    }
                })
                .collect(),
            (None, None) => vec![Status::Valid; n],
        };
        if let Some(v) = self.optional("interpolated", rec)? {
            field.interpolated = v.iter().map(|&b| b != 0.0).collect();
        }
        field.snr = self.f32_or_nan("snr", rec, n)?;
        field.peak_ratio = self.f32_or_nan("peak_ratio", rec, n)?;
        for name in extras {
            field.extra.push(ExtraField {
                name: name.clone(),
                units: self
                    .set
                    .get_var_attr_as_string(name, "units")
                    .unwrap_or_default(),
                long_name: self
                    .set
                    .get_var_attr_as_string(name, "long_name")
                    .unwrap_or_else(|| name.clone()),
                values: self.f32(name, rec)?,
            });
        }
        for (name, len) in [("u", field.u.len()), ("status", field.status.len())] {
            if len != n {
                return Err(self.bad(format!("'{name}' has {len} values, expected {n}")));
            }
        }
        Ok(field)
    }

    /// The values of a variable (record `rec` of a record variable), as f64, whatever its type.
    fn f64(&mut self, name: &str, rec: Option<usize>) -> Result<Vec<f64>> {
        let data = match rec {
            Some(i) => self.r.read_record(name, i),
            None => self.r.read_var(name),
        }
        .map_err(|e| {
            let why = match e {
                netcdf3::error::ReadError::IOErrorKind(std::io::ErrorKind::UnexpectedEof) => {
                    "truncated: the file ends inside its data".to_string()
                }
                other => other.to_string(),
            };
            self.bad(format!("cannot read variable '{name}': {why}"))
        })?;
        Ok(match data {
            DataVector::I8(v) => v.into_iter().map(f64::from).collect(),
            DataVector::U8(v) => v.into_iter().map(f64::from).collect(),
            DataVector::I16(v) => v.into_iter().map(f64::from).collect(),
            DataVector::I32(v) => v.into_iter().map(f64::from).collect(),
            DataVector::F32(v) => v.into_iter().map(f64::from).collect(),
            DataVector::F64(v) => v,
        })
    }

    /// [`File::f64`] of a variable the file may lack.
    fn optional(&mut self, name: &str, rec: Option<usize>) -> Result<Option<Vec<f64>>> {
        if self.set.has_var(name) {
            self.f64(name, rec).map(Some)
        } else {
            Ok(None)
        }
    }

    /// A float variable as f32, with its `_FillValue` (when not NaN already) turned into NaN.
    fn f32(&mut self, name: &str, rec: Option<usize>) -> Result<Vec<f32>> {
        let fill = self
            .set
            .get_var(name)
            .and_then(|v| v.get_attr("_FillValue"))
            .and_then(|a| match a.data_type() {
                DataType::F32 => a.get_f32().and_then(|v| v.first()).map(|&f| f as f64),
                DataType::F64 => a.get_f64().and_then(|v| v.first()).copied(),
                _ => None,
            });
        let values = self.f64(name, rec)?;
        Ok(values
            .into_iter()
            .map(|v| match fill {
                Some(f) if v == f => f32::NAN,
                _ => v as f32,
            })
            .collect())
    }

    /// [`File::f32`], or `n` NaNs where the file lacks the variable.
    fn f32_or_nan(&mut self, name: &str, rec: Option<usize>, n: usize) -> Result<Vec<f32>> {
        if self.set.has_var(name) {
            self.f32(name, rec)
        } else {
            Ok(vec![f32::NAN; n])
        }
    }
}

fn grid_from_attrs(set: &DataSet) -> Option<Grid> {
    let mut v = [0usize; 8];
    for (slot, name) in v.iter_mut().zip(GRID_ATTRS) {
        let value = *set.get_global_attr_i32(name)?.first()?;
        *slot = usize::try_from(value).ok()?;
    }
    let nx = set.dim_size("x")?;
    let ny = set.dim_size("y")?;
    Some(Grid {
        nx,
        ny,
        window_x: v[0],
        window_y: v[1],
        step_x: v[2],
        step_y: v[3],
        origin_x: v[4],
        origin_y: v[5],
        image_width: v[6],
        image_height: v[7],
    })
}

fn provenance_from(set: &DataSet) -> Provenance {
    let text = |name: &str| set.get_global_attr_as_string(name).unwrap_or_default();
    Provenance {
        tool_version: text("tool_version"),
        engine: text("engine"),
        adapter: text("adapter"),
        input_files: serde_json::from_str(&text("input_files")).unwrap_or_default(),
        settings: text("settings"),
    }
}
