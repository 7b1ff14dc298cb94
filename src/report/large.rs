//! The paper's very large pair: 8000² px, 1.8×10⁷ particles (0.28 px⁻²), a 2000 px shear
//! zone, w = 128 at s = 32 (61,009 vectors).

use super::doc::{num, Bound, Section, Table};
use super::measure::{error, pair, single, timed};
use super::Context;
use crate::batch::peak_memory_mib;
use crate::error::Result;
use crate::grid::{Grid, GridSpec};
use crate::synth::{Axis, Flow};

pub fn section(ctx: &Context) -> Result<Section> {
    let n = ctx.pick(8000, 1024);
    let zone = n as f64 / 4.0;
    let flow = Flow::ShearZone {
        centre: n as f64 / 2.0,
        width: zone,
        v_left: 0.0,
        v_right: 5.0,
        axis: Axis::X,
    };
    let (frames, render_s) = timed(|| pair(n, n, 0.28, &flow, 8));
    let (a, b) = frames?;
    let engine = ctx.cpu.engine();
    let (field, secs) = ctx
        .cpu
        .install(|_| timed(|| single(engine, (&a, &b), 128, 32)));
    let field = field?;
    let e = error(&field, &flow);
    let expected = Grid::new(&GridSpec::square(128, 32), n, n)?.len();
    let per_s = field.len() as f64 / secs;
    let mut s = Section::new(
        "Very large pair",
        format!(
            "The paper's largest pair at {n}×{n} px: particles 3 ± 0.5 px at 0.28 px⁻² \
             ({:.2e} particles in the view), a shear zone {zone} px wide from 0 to 5 px, one \
             pass at w = 128, s = 32 on {} CPU threads (frames rendered in {render_s:.0} s, \
             not counted).",
            0.28 * (n * n) as f64,
            ctx.cpu.threads().count()
        ),
    );
    let mut t = Table::columns("vectors | correlation (s) | vectors/s | RMS error (px) | invalid | peak memory of the process (MiB)");
    t.row(vec![
        field.len().to_string(),
        format!("{secs:.2}"),
        format!("{per_s:.0}"),
        num(e.rms),
        e.invalid.to_string(),
        peak_memory_mib().map_or("?".into(), |m| format!("{m:.0}")),
    ]);
    s.tables.push(t);
    s.check(
        "large/vectors",
        field.len() as f64,
        Bound::Within(expected as f64, expected as f64),
    );
    s.check("large/rms", e.rms, Bound::Below(0.1));
    s.paper = Some(format!(
        "8000² px, 1.8×10⁷ particles, w = 128, s = 32: 61,009 vectors in ~150 s per pair on a \
         12-core workstation (TecPIV, MATLAB), {:.0} vectors/s; here {per_s:.0} vectors/s{}.",
        61009.0 / 150.0,
        if ctx.quick {
            " at the reduced size"
        } else {
            ""
        }
    ));
    Ok(s)
}
