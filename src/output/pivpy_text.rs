//! Five whitespace-separated columns `x y u v chc` with a `#` header line: pivpy's OpenPIV reader
//! takes column 5 as `chc` (1 = usable) and misreads OpenPIV's own six-column files, whose
//! column 5 is a flag with 0 = valid. tecpiv's coordinates (pixels, y down), x varying fastest,
//! numbers in their shortest exact form.

use super::numfmt::shortest;
use crate::field::VectorField;
use std::io::Write;

pub fn write(w: &mut dyn Write, field: &VectorField) -> std::io::Result<()> {
    writeln!(w, "# x\ty\tu\tv\tchc")?;
    let g = &field.grid;
    for iy in 0..g.ny {
        let y = g.y(iy);
        for ix in 0..g.nx {
            let k = field.index(ix, iy);
            writeln!(
                w,
                "{}\t{}\t{}\t{}\t{}",
                g.x(ix),
                y,
                shortest(field.u[k]),
                shortest(field.v[k]),
                field.chc(k)
            )?;
        }
    }
    Ok(())
}
