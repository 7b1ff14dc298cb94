//! PIVlab's "ASCII chart" export: three header lines, comma separated, CRLF line ends, `%.10g`
//! numbers (MATLAB `dlmwrite` with precision 10), y varying fastest (MATLAB's column order),
//! NaN in u, v for vectors that are not usable, `Vector type`: 0 masked, 1 valid, 2 rejected or
//! interpolated (PIVlab's `typevector`). Coordinates are tecpiv's (0-based pixels, y down;
//! PIVlab's own are 1-based), or for a calibrated field mm on the board (y up), the units in
//! the header (`x [mm]`, `u [mm/frame]`).

use super::numfmt::c_general;
use crate::field::{Space, Status, VectorField};
use std::io::Write;

pub fn write(w: &mut dyn Write, field: &VectorField) -> std::io::Result<()> {
    let files = &field.provenance.input_files;
    let names = if files.is_empty() {
        "unknown".to_string()
    } else {
        files.join(" & ")
    };
    write!(
        w,
        "{}, ASCII chart output (PIVlab layout)\r\n",
        super::title(field)
    )?;
    let unit = match field.space {
        Space::Pixels => "px",
        Space::Physical(_) => field.length_unit(),
    };
    match field.space {
        Space::Pixels => write!(
            w,
            "FRAME: 1, filenames: {names}, conversion factor xy (px -> m): 1, \
             conversion factor uv (px/frame -> m/s): 1\r\n"
        )?,
        Space::Physical(_) => write!(
            w,
            "FRAME: 1, filenames: {names}, calibrated: board axes in {unit}, y up\r\n"
        )?,
    }
    let mut header = vec![
        format!("x [{unit}]"),
        format!("y [{unit}]"),
        format!("u [{unit}/frame]"),
        format!("v [{unit}/frame]"),
        "Vector type [-]".into(),
    ];
    header.extend(
        field
            .extra
            .iter()
            .map(|e| format!("{} [{}]", e.name, e.units)),
    );
    write!(w, "{}\r\n", header.join(","))?;
    let g = &field.grid;
    for ix in 0..g.nx {
        for iy in 0..g.ny {
            let k = field.index(ix, iy);
            let usable = field.chc(k) == 1;
            let kind = match (field.status[k], field.interpolated[k]) {
                (_, true) => 2.0,
                (Status::Valid, false) => 1.0,
                (Status::Masked, false) => 0.0,
                _ => 2.0,
            };
            let shown = |v: f32| if usable { v as f64 } else { f64::NAN };
            let (x, y) = field.position(ix, iy);
            let mut cells = vec![x, y, shown(field.u[k]), shown(field.v[k]), kind];
            cells.extend(field.extra.iter().map(|e| e.values[k] as f64));
            let text: Vec<String> = cells.iter().map(|&c| c_general(c, 10)).collect();
            write!(w, "{}\r\n", text.join(","))?;
        }
    }
    Ok(())
}
