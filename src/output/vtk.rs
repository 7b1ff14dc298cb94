//! VTK legacy ASCII (version 3.0), DATASET STRUCTURED_POINTS: the grid is regular, so ORIGIN and
//! SPACING give every point exactly. Point data: VECTORS `displacement` (u, v, 0), then SCALARS
//! `chc`, `status`, `interpolated` (int) and `snr`, `peak_ratio` and every extra (float). Points
//! in VTK order, x fastest; tecpiv's coordinates (pixels, y down). NaN is written as `nan`.
//! A calibrated field (mm, board axes, y up) is a STRUCTURED_GRID with every point's position,
//! because a non-affine calibration bends the grid.

use super::numfmt::shortest;
use crate::field::{Space, VectorField};
use std::io::Write;

pub fn write(w: &mut dyn Write, field: &VectorField) -> std::io::Result<()> {
    let g = &field.grid;
    let n = g.len();
    writeln!(w, "# vtk DataFile Version 3.0")?;
    writeln!(w, "{} [{}]", super::title(field), field.length_unit())?;
    writeln!(w, "ASCII")?;
    match field.space {
        Space::Pixels => {
            writeln!(w, "DATASET STRUCTURED_POINTS")?;
            writeln!(w, "DIMENSIONS {} {} 1", g.nx, g.ny)?;
            writeln!(w, "ORIGIN {} {} 0", g.x(0), g.y(0))?;
            writeln!(w, "SPACING {} {} 1", g.step_x, g.step_y)?;
        }
        Space::Physical(_) => {
            writeln!(w, "DATASET STRUCTURED_GRID")?;
            writeln!(w, "DIMENSIONS {} {} 1", g.nx, g.ny)?;
            writeln!(w, "POINTS {n} double")?;
            for iy in 0..g.ny {
                for ix in 0..g.nx {
                    let (x, y) = field.position(ix, iy);
                    let num = |c: f64| {
                        if c.is_nan() {
                            "nan".to_string()
                        } else {
                            c.to_string()
                        }
                    };
                    writeln!(w, "{} {} 0", num(x), num(y))?;
                }
            }
        }
    }
    writeln!(w, "POINT_DATA {n}")?;
    writeln!(w, "VECTORS displacement float")?;
    let vtk_num = |v: f32| {
        if v.is_nan() {
            "nan".to_string()
        } else {
            shortest(v)
        }
    };
    for k in 0..n {
        writeln!(w, "{} {} 0", vtk_num(field.u[k]), vtk_num(field.v[k]))?;
    }
    let ints: [(&str, Vec<u8>); 3] = [
        ("chc", (0..n).map(|k| field.chc(k)).collect()),
        ("status", field.status.iter().map(|s| s.code()).collect()),
        (
            "interpolated",
            field.interpolated.iter().map(|&b| u8::from(b)).collect(),
        ),
    ];
    for (name, values) in ints {
        writeln!(w, "SCALARS {name} int 1")?;
        writeln!(w, "LOOKUP_TABLE default")?;
        for v in values {
            writeln!(w, "{v}")?;
        }
    }
    let floats = [("snr", &field.snr), ("peak_ratio", &field.peak_ratio)]
        .into_iter()
        .chain(field.extra.iter().map(|e| (e.name.as_str(), &e.values)));
    for (name, values) in floats {
        writeln!(w, "SCALARS {name} float 1")?;
        writeln!(w, "LOOKUP_TABLE default")?;
        for &v in values.iter() {
            writeln!(w, "{}", vtk_num(v))?;
        }
    }
    Ok(())
}
