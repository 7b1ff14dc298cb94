//! Writing vector fields to files, and reading tecpiv's own files back.
//!
//! - [`write_field`] picks the format from the extension, [`write_field_as`] takes it explicitly.
//!   Every file is written atomically (temporary name in the same directory, flushed, synced,
//!   renamed), so a failed write leaves no partial file.
//! - NetCDF (classic, pivpy/xarray layout) and CSV (one header line, x fastest, with a JSON
//!   sidecar for provenance and units) carry everything; [`read_field`] reads both back with the
//!   grid intact. The peer text formats (OpenPIV, PIVlab, Tecplot, VTK, pivpy text) follow each
//!   peer's own conventions; `docs/formats.md` lists them exactly.
//! - Raw displacements are kept in `u`, `v` for every vector, trusted or not: the `status`,
//!   `interpolated` and `chc` columns say which to use. Only PIVlab's layout writes NaN for
//!   untrusted vectors, because PIVlab itself does.

mod cdf_check;
mod csv;
mod grid_infer;
mod netcdf;
mod numfmt;
mod openpiv;
mod pivlab;
mod pivpy_text;
mod target;
mod tecplot;
mod vtk;

pub use self::csv::sidecar_path;
pub use self::netcdf::{
    read_series, write_series, write_series_of_pairs, write_series_with, PairRecord, Series,
    GRID_ATTRS,
};
pub use grid_infer::infer_grid;
pub use target::check_target;

use crate::error::{Error, Result};
use crate::field::VectorField;
use crate::image_io::atomic::write_atomically;
use std::io::Write;
use std::path::Path;
use std::str::FromStr;

/// File formats tecpiv writes. Names as given to `--format`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Format {
    /// Comma-separated values, one header line, x varying fastest (+ `<file>.json` sidecar).
    Csv,
    /// NetCDF classic in the pivpy/xarray layout: dims y, x; u, v, chc, status, …
    NetCdf,
    /// OpenPIV `tools.save` text: `# x y u v flags mask`, tab separated, %.4e, y up, v negated.
    OpenPiv,
    /// PIVlab ASCII chart export: three header lines, CRLF, y varying fastest, NaN for invalid.
    PivLab,
    /// Tecplot ASCII, one ZONE in POINT packing (TSI .vec style header, read by pivpy too).
    Tecplot,
    /// VTK legacy ASCII, STRUCTURED_POINTS, for ParaView.
    Vtk,
    /// Five whitespace-separated columns `x y u v chc` (1 = usable), read by pivpy.
    PivpyText,
}

impl Format {
    /// The format implied by a file name; compound extensions (`.pivlab.txt`) win over `.txt`.
    pub fn from_path(path: &Path) -> Result<Format> {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().to_lowercase())
            .unwrap_or_default();
        const BY_SUFFIX: [(&str, Format); 12] = [
            (".pivlab.txt", Format::PivLab),
            (".pivpy.txt", Format::PivpyText),
            (".openpiv.txt", Format::OpenPiv),
            (".csv", Format::Csv),
            (".nc", Format::NetCdf),
            (".nc3", Format::NetCdf),
            (".netcdf", Format::NetCdf),
            (".txt", Format::OpenPiv),
            (".vec", Format::Tecplot),
            (".dat", Format::Tecplot),
            (".tec", Format::Tecplot),
            (".vtk", Format::Vtk),
        ];
        BY_SUFFIX
            .iter()
            .find(|(suffix, _)| name.ends_with(suffix))
            .map(|(_, f)| *f)
            .ok_or_else(|| Error::Unsupported {
                path: path.to_path_buf(),
                reason: "unknown output extension; use .csv, .nc, .txt (OpenPIV), .pivlab.txt, \
                         .pivpy.txt, .dat/.vec (Tecplot) or .vtk, or give --format"
                    .into(),
            })
    }

    pub const ALL: [Format; 7] = [
        Format::Csv,
        Format::NetCdf,
        Format::OpenPiv,
        Format::PivLab,
        Format::Tecplot,
        Format::Vtk,
        Format::PivpyText,
    ];

    /// The name `--format` and project files use (`nc` is accepted for `netcdf` too).
    pub fn name(self) -> &'static str {
        match self {
            Format::Csv => "csv",
            Format::NetCdf => "netcdf",
            Format::OpenPiv => "openpiv",
            Format::PivLab => "pivlab",
            Format::Tecplot => "tecplot",
            Format::Vtk => "vtk",
            Format::PivpyText => "pivpy",
        }
    }

    /// The usual extension for this format, with the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Csv => ".csv",
            Format::NetCdf => ".nc",
            Format::OpenPiv => ".txt",
            Format::PivLab => ".pivlab.txt",
            Format::Tecplot => ".dat",
            Format::Vtk => ".vtk",
            Format::PivpyText => ".pivpy.txt",
        }
    }
}

impl FromStr for Format {
    type Err = Error;

    fn from_str(s: &str) -> Result<Format> {
        let wanted = s.trim().to_lowercase();
        let alias = (wanted == "nc").then_some(Format::NetCdf);
        alias
            .or_else(|| Format::ALL.into_iter().find(|f| f.name() == wanted))
            .ok_or_else(|| {
                Error::Settings(format!(
                    "format '{s}': expected csv, netcdf, openpiv, pivlab, tecplot, vtk or pivpy"
                ))
            })
    }
}

/// Checks before any work that a field can be written to `path` in `format` without touching
/// `inputs` (for CSV, its sidecar too).
pub fn check_field_target(path: &Path, format: Format, inputs: &[&Path]) -> Result<()> {
    check_target(path, inputs)?;
    if format == Format::Csv {
        check_target(&sidecar_path(path), inputs)?;
    }
    Ok(())
}

/// Writes `field` in the format implied by the extension of `path`.
pub fn write_field(path: &Path, field: &VectorField) -> Result<()> {
    write_field_as(path, field, Format::from_path(path)?)
}

/// Writes `field` to `path` in `format`, atomically.
pub fn write_field_as(path: &Path, field: &VectorField, format: Format) -> Result<()> {
    check_field(path, field)?;
    match format {
        Format::Csv => csv::write(path, field),
        Format::NetCdf => netcdf::write(path, field),
        Format::OpenPiv => write_text(path, |w| openpiv::write(w, field)),
        Format::PivLab => write_text(path, |w| pivlab::write(w, field)),
        Format::Tecplot => write_text(path, |w| tecplot::write(w, field)),
        Format::Vtk => write_text(path, |w| vtk::write(w, field)),
        Format::PivpyText => write_text(path, |w| pivpy_text::write(w, field)),
    }
}

/// Reads a field written by tecpiv (or any file in the same layout): `.nc` or `.csv`.
pub fn read_field(path: &Path) -> Result<VectorField> {
    match Format::from_path(path)? {
        Format::Csv => csv::read(path),
        Format::NetCdf => netcdf::read(path),
        other => Err(Error::Unsupported {
            path: path.to_path_buf(),
            reason: format!(
                "{other:?} files are written for other tools; tecpiv reads back .nc and .csv"
            ),
        }),
    }
}

/// All fields of a file: each frame of a series `.nc` (a single field is a series of one),
/// else the one field of a `.csv`.
pub fn read_fields(path: &Path) -> Result<Vec<VectorField>> {
    Ok(read_frames(path)?.fields)
}

/// [`read_fields`] with the times of a series (a `.csv` field is a series of one at time 0).
pub fn read_frames(path: &Path) -> Result<Series> {
    let is_nc = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("nc"));
    if is_nc {
        read_series(path)
    } else {
        Ok(Series {
            fields: vec![read_field(path)?],
            times: vec![0.0],
            start_times: vec![f64::NAN],
            pair_files: Vec::new(),
            time_units: "frame".into(),
        })
    }
}

/// One field of a file; `frame` picks it from a series, and a series of more than one needs it.
pub fn read_frame(path: &Path, frame: Option<usize>) -> Result<VectorField> {
    pick_frame(path, read_fields(path)?, frame).map(|(_, f)| f)
}

/// Field `frame` of the fields read from `path` (the only one when `frame` is `None`), and its
/// index.
pub fn pick_frame(
    path: &Path,
    mut fields: Vec<VectorField>,
    frame: Option<usize>,
) -> Result<(usize, VectorField)> {
    let n = fields.len();
    match frame {
        Some(k) if k < n => Ok((k, fields.swap_remove(k))),
        Some(k) => Err(Error::Settings(format!(
            "{}: frame {k} asked for, the file holds {n}",
            path.display()
        ))),
        None if n == 1 => Ok((0, fields.remove(0))),
        None => Err(Error::Settings(format!(
            "{} holds a series of {n} frames: choose one with --frame K (or use tecpiv animate)",
            path.display()
        ))),
    }
}

/// Names that the fixed columns and variables already use.
const RESERVED: [&str; 13] = [
    "x",
    "y",
    "t_a",
    "x_world",
    "y_world",
    "t",
    "u",
    "v",
    "chc",
    "status",
    "interpolated",
    "snr",
    "peak_ratio",
];

/// Refuses fields whose arrays disagree with the grid, and extra names that no format can hold.
fn check_field(path: &Path, field: &VectorField) -> Result<()> {
    let bad = |reason: String| Error::Output {
        path: path.to_path_buf(),
        reason,
    };
    let n = field.grid.len();
    if n == 0 {
        return Err(bad("the field has no vectors".into()));
    }
    let lengths = [
        ("u", field.u.len()),
        ("v", field.v.len()),
        ("status", field.status.len()),
        ("interpolated", field.interpolated.len()),
        ("snr", field.snr.len()),
        ("peak_ratio", field.peak_ratio.len()),
    ];
    let positions = match &field.space {
        crate::field::Space::Physical(p) => vec![("x", p.x.len()), ("y", p.y.len())],
        crate::field::Space::Pixels => Vec::new(),
    };
    for (name, len) in lengths.into_iter().chain(positions).chain(
        field
            .extra
            .iter()
            .map(|e| (e.name.as_str(), e.values.len())),
    ) {
        if len != n {
            return Err(bad(format!(
                "'{name}' has {len} values but the {}×{} grid has {n}",
                field.grid.nx, field.grid.ny
            )));
        }
    }
    for (k, e) in field.extra.iter().enumerate() {
        let ok_start = e
            .name
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_');
        if !ok_start
            || !e
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_')
        {
            return Err(bad(format!(
                "extra field name '{}' must be letters, digits and '_', not starting with a digit",
                e.name
            )));
        }
        if RESERVED.contains(&e.name.as_str()) || field.extra[..k].iter().any(|p| p.name == e.name)
        {
            return Err(bad(format!(
                "extra field name '{}' is used twice or clashes with a fixed column",
                e.name
            )));
        }
    }
    Ok(())
}

/// Buffered, atomic text output; `body` only formats.
fn write_text<F>(path: &Path, body: F) -> Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    write_atomically(path, |w| body(w).map_err(|e| Error::io(path, e)))
}

/// A vector as the text formats write it: index, row and position in the field's space.
struct Row {
    k: usize,
    iy: usize,
    x: f64,
    y: f64,
}

/// The vectors in the row order of the text formats: x fastest, from the grid's first row.
fn rows(field: &VectorField) -> impl Iterator<Item = Row> + '_ {
    let g = field.grid;
    (0..g.ny).flat_map(move |iy| {
        (0..g.nx).map(move |ix| {
            let (x, y) = field.position(ix, iy);
            Row {
                k: field.index(ix, iy),
                iy,
                x,
                y,
            }
        })
    })
}

/// Title line shared by the text formats that have one.
fn title(field: &VectorField) -> String {
    let version = if field.provenance.tool_version.is_empty() {
        crate::VERSION
    } else {
        field.provenance.tool_version.as_str()
    };
    format!("tecpiv {version} displacement field")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_from_extensions() {
        let f = |p: &str| Format::from_path(Path::new(p)).unwrap();
        assert_eq!(f("a/b.CSV"), Format::Csv);
        assert_eq!(f("b.nc"), Format::NetCdf);
        assert_eq!(f("b.txt"), Format::OpenPiv);
        assert_eq!(f("b.pivlab.txt"), Format::PivLab);
        assert_eq!(f("b.pivpy.txt"), Format::PivpyText);
        assert_eq!(f("b.vec"), Format::Tecplot);
        assert_eq!(f("b.vtk"), Format::Vtk);
        let e = Format::from_path(Path::new("out.xyz")).unwrap_err();
        assert!(
            e.to_string().starts_with("out.xyz: unsupported format"),
            "{e}"
        );
    }

    #[test]
    fn formats_from_names() {
        assert_eq!("netcdf".parse::<Format>().unwrap(), Format::NetCdf);
        assert_eq!("NC".parse::<Format>().unwrap(), Format::NetCdf);
        assert_eq!("pivpy".parse::<Format>().unwrap(), Format::PivpyText);
        assert_eq!("PIVlab".parse::<Format>().unwrap(), Format::PivLab);
        assert!("excel".parse::<Format>().is_err());
        for f in Format::ALL {
            assert_eq!(
                Format::from_path(Path::new(&format!("a{}", f.extension()))).unwrap(),
                f
            );
        }
    }
}
