//! CSV: one header line `x,y,u,v,status,snr,peak_ratio,interpolated,chc,<extras…>`, then one line
//! per vector with x varying fastest, numbers in their shortest exact form, `NaN` for missing
//! values. Positions and displacements are in pixels (y down), or for a calibrated field in mm
//! on the board (y up, v up). A CSV file has room for column names only, so provenance, units,
//! Δt and the exact grid go to a JSON sidecar `<file>.csv.json`; [`read`] uses it when present
//! and rebuilds the grid from the coordinates otherwise (pixels).

use super::{grid_infer::infer_grid, numfmt::shortest, rows, write_text, Row};
use crate::error::{Error, Result};
use crate::field::{
    ExtraField, PhysicalPositions, Provenance, Space, Status, VectorField, PIXEL_UNIT,
};
use crate::grid::Grid;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Fixed columns, in file order.
const FIXED: [&str; 9] = [
    "x",
    "y",
    "u",
    "v",
    "status",
    "snr",
    "peak_ratio",
    "interpolated",
    "chc",
];

/// Sidecar name: the CSV's full name with `.json` appended.
pub fn sidecar_path(csv: &Path) -> PathBuf {
    let mut name = csv.file_name().unwrap_or_default().to_os_string();
    name.push(".json");
    csv.with_file_name(name)
}

/// Units and meaning of one column.
#[derive(Debug, Serialize, Deserialize)]
struct Column {
    name: String,
    units: String,
    long_name: String,
}

/// What the sidecar holds.
#[derive(Debug, Serialize, Deserialize)]
struct Sidecar {
    format: String,
    schema_version: u32,
    grid: Grid,
    delta_t: Option<f64>,
    status_legend: String,
    provenance: Provenance,
    columns: Vec<Column>,
}

const SIDECAR_FORMAT: &str = "tecpiv-csv";

fn fixed_columns(field: &VectorField) -> Vec<Column> {
    let c = |name: &str, units: &str, long_name: &str| Column {
        name: name.into(),
        units: units.into(),
        long_name: long_name.into(),
    };
    let positions = match &field.space {
        Space::Pixels => vec![
            c("x", PIXEL_UNIT, "x of the window centre (column, right)"),
            c("y", PIXEL_UNIT, "y of the window centre (row, down)"),
            c("u", PIXEL_UNIT, "displacement along +x"),
            c("v", PIXEL_UNIT, "displacement along +y (down)"),
        ],
        Space::Physical(p) => vec![
            c("x", &p.unit, "board x of the vector (right)"),
            c("y", &p.unit, "board y of the vector (up)"),
            c("u", &p.unit, "displacement along board x (right)"),
            c("v", &p.unit, "displacement along board y (up)"),
        ],
    };
    positions
        .into_iter()
        .chain([
            c("status", "1", "vector status code (see status_legend)"),
            c(
                "snr",
                "1",
                "correlation signal-to-noise ratio (max - mean) / std",
            ),
            c("peak_ratio", "1", "first to second correlation peak ratio"),
            c("interpolated", "1", "1 where replacement filled the vector"),
            c("chc", "1", "1 valid or interpolated, 0 not"),
        ])
        .collect()
}

/// Writes the sidecar, then the CSV; if the CSV fails, the sidecar is removed again. The CSV
/// appears last, so a run stopped in between never leaves a CSV without its sidecar.
pub fn write(path: &Path, field: &VectorField) -> Result<()> {
    let mut columns = fixed_columns(field);
    columns.extend(field.extra.iter().map(|e| Column {
        name: e.name.clone(),
        units: e.units.clone(),
        long_name: e.long_name.clone(),
    }));
    let sidecar = Sidecar {
        format: SIDECAR_FORMAT.into(),
        schema_version: 1,
        grid: field.grid,
        delta_t: field.delta_t,
        status_legend: Status::legend(),
        provenance: field.provenance.clone(),
        columns,
    };
    let side = sidecar_path(path);
    write_text(&side, |w| {
        serde_json::to_writer_pretty(&mut *w, &sidecar)?;
        w.write_all(b"\n")
    })?;
    let result = write_text(path, |w| write_rows(w, field));
    if result.is_err() {
        let _ = std::fs::remove_file(&side);
    }
    result
}

fn write_rows(w: &mut dyn Write, field: &VectorField) -> std::io::Result<()> {
    let mut header: Vec<&str> = FIXED.to_vec();
    header.extend(field.extra.iter().map(|e| e.name.as_str()));
    writeln!(w, "{}", header.join(","))?;
    for Row { k, x, y, .. } in rows(field) {
        write!(
            w,
            "{},{},{},{},{},{},{},{},{}",
            x,
            y,
            shortest(field.u[k]),
            shortest(field.v[k]),
            field.status[k].code(),
            shortest(field.snr[k]),
            shortest(field.peak_ratio[k]),
            u8::from(field.interpolated[k]),
            field.chc(k)
        )?;
        for e in &field.extra {
            write!(w, ",{}", shortest(e.values[k]))?;
        }
        writeln!(w)?;
    }
    Ok(())
}

/// Reads a CSV in this layout (x fastest). Columns other than the fixed ones become extras.
pub fn read(path: &Path) -> Result<VectorField> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let bad =
        |line: usize, reason: String| Error::bad_image(path, format!("line {line}: {reason}"));
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines
        .next()
        .ok_or_else(|| Error::bad_image(path, "empty CSV file"))?;
    let names: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
    let col = |name: &str| names.iter().position(|n| n == name);
    let (Some(cx), Some(cy), Some(cu), Some(cv)) = (col("x"), col("y"), col("u"), col("v")) else {
        return Err(bad(
            1,
            "the header must name the columns x, y, u and v".into(),
        ));
    };
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for (i, line) in lines {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != names.len() {
            return Err(bad(
                i + 1,
                format!("{} values for {} columns", cells.len(), names.len()),
            ));
        }
        let row = cells
            .iter()
            .map(|c| parse_number(c))
            .collect::<Option<Vec<f64>>>()
            .ok_or_else(|| bad(i + 1, format!("not a number in '{line}'")))?;
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(bad(2, "no vectors".into()));
    }
    let sidecar = read_sidecar(path)?;
    // A calibrated field's positions need not lie on rows and columns: its grid (in pixels)
    // comes from the sidecar, the positions from the rows.
    let physical_unit = sidecar
        .as_ref()
        .and_then(|s| s.columns.iter().find(|c| c.name == "x"))
        .map(|c| c.units.clone())
        .filter(|u| !crate::field::is_pixel_unit(u));
    let grid = match (&sidecar, &physical_unit) {
        (Some(s), Some(_)) => {
            if s.grid.len() != rows.len() {
                return Err(Error::bad_image(
                    sidecar_path(path),
                    format!(
                        "its {}×{} grid does not match the {} vectors of the CSV beside it",
                        s.grid.nx,
                        s.grid.ny,
                        rows.len()
                    ),
                ));
            }
            s.grid
        }
        (Some(s), None) => {
            let (xs, ys) = grid_axes(path, &rows, cx, cy)?;
            let g = s.grid;
            if g.nx != xs.len() || g.ny != ys.len() || !same(&g.xs(), &xs) || !same(&g.ys(), &ys) {
                return Err(Error::bad_image(
                    sidecar_path(path),
                    "its grid does not match the coordinates of the CSV beside it",
                ));
            }
            g
        }
        (None, _) => {
            let (xs, ys) = grid_axes(path, &rows, cx, cy)?;
            infer_grid(path, &xs, &ys)?
        }
    };
    let column = |c: usize| rows.iter().map(move |r| r[c]);
    let f32s = |c: Option<usize>| -> Vec<f32> {
        match c {
            Some(c) => column(c).map(|v| v as f32).collect(),
            None => vec![f32::NAN; rows.len()],
        }
    };
    let mut field = VectorField::zeros(grid);
    if let Some(unit) = physical_unit {
        field.space = Space::Physical(PhysicalPositions {
            unit,
            x: column(cx).collect(),
            y: column(cy).collect(),
        });
    }
    field.u = f32s(Some(cu));
    field.v = f32s(Some(cv));
    field.snr = f32s(col("snr"));
    field.peak_ratio = f32s(col("peak_ratio"));
    if let Some(c) = col("interpolated") {
        field.interpolated = column(c).map(|v| v != 0.0).collect();
    }
    field.status = match (col("status"), col("chc")) {
        (Some(c), _) => column(c)
            .enumerate()
            .map(|(k, v)| {
                status_from(v).ok_or_else(|| bad(k + 2, format!("status {v} is not a code 0–6")))
            })
            .collect::<Result<_>>()?,
        // Without status, an unusable vector has no known reason; masked is the cautious guess
        // because replacement never fills masked vectors.
        (None, Some(c)) => column(c)
            .map(|v| {
                if v != 0.0 {
                    Status::Valid
                } else {
                    Status::Masked
                }
            })
            .collect(),
        (None, None) => vec![Status::Valid; rows.len()],
    };
    for (c, name) in names.iter().enumerate() {
        if FIXED.contains(&name.as_str()) {
            continue;
        }
        let described = sidecar
            .as_ref()
            .and_then(|s| s.columns.iter().find(|col| &col.name == name));
        field.extra.push(ExtraField {
            name: name.clone(),
            units: described.map(|d| d.units.clone()).unwrap_or_default(),
            long_name: described
                .map(|d| d.long_name.clone())
                .unwrap_or_else(|| name.clone()),
            values: f32s(Some(c)),
        });
    }
    if let Some(s) = sidecar {
        field.delta_t = s.delta_t;
        field.provenance = s.provenance;
    }
    Ok(field)
}

/// `NaN`, `inf` and ordinary numbers; Rust's parser accepts all the forms tecpiv writes.
fn parse_number(cell: &str) -> Option<f64> {
    let c = cell.trim();
    match c.to_ascii_lowercase().as_str() {
        "nan" => Some(f64::NAN),
        "inf" | "+inf" | "infinity" => Some(f64::INFINITY),
        "-inf" | "-infinity" => Some(f64::NEG_INFINITY),
        _ => c.parse().ok(),
    }
}

fn status_from(v: f64) -> Option<Status> {
    (v.fract() == 0.0 && (0.0..=255.0).contains(&v))
        .then(|| Status::from_code(v as u8))
        .flatten()
}

/// The x values of the first row and the y value of every row, checking the x-fastest order.
fn grid_axes(path: &Path, rows: &[Vec<f64>], cx: usize, cy: usize) -> Result<(Vec<f64>, Vec<f64>)> {
    let y0 = rows[0][cy];
    let nx = rows.iter().take_while(|r| r[cy] == y0).count();
    if !rows.len().is_multiple_of(nx) {
        return Err(Error::bad_image(
            path,
            format!(
                "{} vectors do not fill rows of {nx} (x must vary fastest)",
                rows.len()
            ),
        ));
    }
    let xs: Vec<f64> = rows[..nx].iter().map(|r| r[cx]).collect();
    let mut ys = Vec::with_capacity(rows.len() / nx);
    for (iy, chunk) in rows.chunks(nx).enumerate() {
        let y = chunk[0][cy];
        for (ix, r) in chunk.iter().enumerate() {
            if r[cy] != y || r[cx] != xs[ix] {
                return Err(Error::bad_image(
                    path,
                    format!(
                        "line {}: vectors are not on a grid with x varying fastest",
                        iy * nx + ix + 2
                    ),
                ));
            }
        }
        ys.push(y);
    }
    Ok((xs, ys))
}

fn same(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(p, q)| (p - q).abs() < 1e-9)
}

fn read_sidecar(csv: &Path) -> Result<Option<Sidecar>> {
    let path = sidecar_path(csv);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::io(&path, e)),
    };
    let s: Sidecar = serde_json::from_str(&text)
        .map_err(|e| Error::bad_image(&path, format!("not a tecpiv CSV sidecar: {e}")))?;
    if s.format != SIDECAR_FORMAT {
        return Err(Error::bad_image(
            &path,
            format!("format '{}' is not '{SIDECAR_FORMAT}'", s.format),
        ));
    }
    Ok(Some(s))
}
