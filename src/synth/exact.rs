//! Exact displacement fields on an interrogation grid, to compare measured fields against.

use super::flow::Flow;
use crate::field::VectorField;
use crate::grid::Grid;

/// The exact per-pair displacement at the grid's vector positions, all vectors valid.
///
/// Because a [`Flow`] is the same map for every pair, this is the exact field of every pair of
/// a series too (evaluated at the positions of the pair's first frame, which is where PIV
/// places its vectors).
pub fn exact_field(flow: &Flow, grid: &Grid) -> VectorField {
    fill(
        flow,
        grid,
        |x, y| flow.displacement(x, y),
        "exact per-pair displacement",
    )
}

/// The exact Lagrangian cumulative displacement after `pairs` pairs of a series, of the
/// particle that sits at each grid position in frame 0.
pub fn exact_cumulative_field(flow: &Flow, grid: &Grid, pairs: usize) -> VectorField {
    fill(
        flow,
        grid,
        |x, y| {
            let (xn, yn) = flow.advect(x, y, pairs);
            (xn - x, yn - y)
        },
        &format!("exact Lagrangian displacement over {pairs} pairs"),
    )
}

fn fill(flow: &Flow, grid: &Grid, d: impl Fn(f64, f64) -> (f64, f64), what: &str) -> VectorField {
    let mut field = VectorField::zeros(*grid);
    for iy in 0..grid.ny {
        let y = grid.y(iy);
        for ix in 0..grid.nx {
            let (u, v) = d(grid.x(ix), y);
            let k = iy * grid.nx + ix;
            field.u[k] = u as f32;
            field.v[k] = v as f32;
        }
    }
    field.provenance.tool_version = crate::VERSION.to_string();
    field.provenance.engine = "exact".into();
    field.provenance.adapter = what.into();
    field.provenance.settings = toml::to_string(flow).unwrap_or_else(|_| format!("{flow:?}"));
    field
}
