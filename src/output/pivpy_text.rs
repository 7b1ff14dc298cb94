//! Five whitespace-separated columns `x y u v chc` with a `#` header line: pivpy's OpenPIV reader
//! takes column 5 as `chc` (1 = usable) and misreads OpenPIV's own six-column files, whose
//! column 5 is a flag with 0 = valid. tecpiv's coordinates (pixels, y down; or mm on the board,
//! y up, for a calibrated field), x varying fastest, numbers in their shortest exact form.

use super::{numfmt::shortest, rows, Row};
use crate::field::VectorField;
use std::io::Write;

pub fn write(w: &mut dyn Write, field: &VectorField) -> std::io::Result<()> {
    writeln!(w, "# x\ty\tu\tv\tchc")?;
    for Row { k, x, y, .. } in rows(field) {
        writeln!(
            w,
            "{}\t{}\t{}\t{}\t{}",
            x,
            y,
            shortest(field.u[k]),
            shortest(field.v[k]),
            field.chc(k)
        )?;
    }
    Ok(())
}
