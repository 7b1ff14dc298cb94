//! OpenPIV's `tools.save` layout: NumPy `savetxt` with the header `# x\ty\tu\tv\tflags\tmask`,
//! tab separated, `%.4e`, rows of the image from top to bottom with x varying fastest.
//! OpenPIV saves after `tools.transform_coordinates`, which reverses the y coordinates within
//! the grid (y up: the top row gets the largest y) and negates v; this writer does the same.
//! `flags`: 0 valid, 1 invalid, 2 interpolated; `mask`: 1 where the vector is masked.
//! A calibrated field is already in board axes (y up, v up, mm) and is written as it is.

use super::{numfmt::c_exp, rows, Row};
use crate::field::{Space, Status, VectorField};
use std::io::Write;

pub fn write(w: &mut dyn Write, field: &VectorField) -> std::io::Result<()> {
    writeln!(w, "# x\ty\tu\tv\tflags\tmask")?;
    let g = &field.grid;
    for Row { k, iy, x, y, .. } in rows(field) {
        let flags = if field.interpolated[k] {
            2.0
        } else if field.status[k] == Status::Valid {
            0.0
        } else {
            1.0
        };
        let mask = if field.status[k] == Status::Masked {
            1.0
        } else {
            0.0
        };
        let (y_up, v_up) = match field.space {
            Space::Pixels => (g.y(g.ny - 1 - iy), -(field.v[k] as f64)),
            Space::Physical(_) => (y, field.v[k] as f64),
        };
        let cells = [x, y_up, field.u[k] as f64, v_up, flags, mask];
        let text: Vec<String> = cells.iter().map(|&c| c_exp(c, 4)).collect();
        writeln!(w, "{}", text.join("\t"))?;
    }
    Ok(())
}
