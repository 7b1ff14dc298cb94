//! Tecplot ASCII, one ordered zone in POINT packing, with the whole header on the first line as
//! TSI Insight writes it (`TITLE=… VARIABLES=… ZONE I=nx, J=ny, F=POINT`), so that pivpy's .vec
//! reader takes it too (variable names "name units", comma-separated rows, column 5 = chc).
//! I (x) varies fastest. Tecplot ASCII has no NaN: non-finite values are written as 0 and the
//! `chc`/`status` columns mark the vectors, as PIVlab's Tecplot export does. A calibrated field
//! is written in its unit (`"x mm"`, board axes, y up), its positions per point.

use super::{numfmt::shortest, rows, Row};
use crate::field::VectorField;
use std::io::Write;

pub fn write(w: &mut dyn Write, field: &VectorField) -> std::io::Result<()> {
    let unit: String = field
        .length_unit()
        .chars()
        .filter(|c| !c.is_whitespace() && *c != '"')
        .collect();
    let mut vars = vec![
        format!("\"x {unit}\""),
        format!("\"y {unit}\""),
        format!("\"u {unit}\""),
        format!("\"v {unit}\""),
        "\"chc\"".into(),
        "\"status\"".into(),
        "\"interpolated\"".into(),
        "\"snr\"".into(),
        "\"peak_ratio\"".into(),
    ];
    vars.extend(field.extra.iter().map(|e| {
        let units: String = e
            .units
            .chars()
            .filter(|c| !c.is_whitespace() && *c != '"')
            .collect();
        if units.is_empty() {
            format!("\"{}\"", e.name)
        } else {
            format!("\"{} {units}\"", e.name)
        }
    }));
    let g = &field.grid;
    // pivpy reads the title's first quoted word as a variable: keep it one word.
    writeln!(
        w,
        "TITLE=\"tecpiv\" VARIABLES={} ZONE I={}, J={}, F=POINT",
        vars.join(", "),
        g.nx,
        g.ny
    )?;
    let finite = |v: f32| if v.is_finite() { v } else { 0.0 };
    for Row { k, x, y, .. } in rows(field) {
        write!(
            w,
            "{}, {}, {}, {}, {}, {}, {}, {}, {}",
            x,
            y,
            shortest(finite(field.u[k])),
            shortest(finite(field.v[k])),
            field.chc(k),
            field.status[k].code(),
            u8::from(field.interpolated[k]),
            shortest(finite(field.snr[k])),
            shortest(finite(field.peak_ratio[k]))
        )?;
        for e in &field.extra {
            write!(w, ", {}", shortest(finite(e.values[k])))?;
        }
        writeln!(w)?;
    }
    Ok(())
}
