//! Error of a measured field against an exact one: RMS and mean per component over the valid
//! vectors, excluding a border (vectors whose window touches the image edge see particles
//! entering and leaving and are not representative).

use crate::field::{Status, VectorField};

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorStats {
    /// Vectors compared (valid ones inside the border).
    pub count: usize,
    /// Vectors inside the border that were not valid.
    pub invalid: usize,
    pub mean_u: f64,
    pub mean_v: f64,
    pub rms_u: f64,
    pub rms_v: f64,
    /// RMS of the error vector's length.
    pub rms: f64,
    pub max: f64,
}

impl std::fmt::Display for ErrorStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} vectors ({} invalid): RMS error {:.4} px (u {:.4}, v {:.4}), mean error u {:+.4}, v {:+.4}, max {:.4} px",
            self.count, self.invalid, self.rms, self.rms_u, self.rms_v, self.mean_u, self.mean_v, self.max
        )
    }
}

/// Compares `measured` with `exact` (same grid), skipping `border` rows/columns of vectors at
/// each edge.
pub fn compare(measured: &VectorField, exact: &VectorField, border: usize) -> ErrorStats {
    assert_eq!(measured.grid, exact.grid, "fields on different grids");
    let g = &measured.grid;
    let mut s = ErrorStats::default();
    let (mut su, mut sv, mut su2, mut sv2) = (0.0, 0.0, 0.0, 0.0);
    for iy in border..g.ny.saturating_sub(border) {
        for ix in border..g.nx.saturating_sub(border) {
            let k = measured.index(ix, iy);
            if measured.status[k] != Status::Valid {
                s.invalid += 1;
                continue;
            }
            let du = measured.u[k] as f64 - exact.u[k] as f64;
            let dv = measured.v[k] as f64 - exact.v[k] as f64;
            su += du;
            sv += dv;
            su2 += du * du;
            sv2 += dv * dv;
            s.max = s.max.max((du * du + dv * dv).sqrt());
            s.count += 1;
        }
    }
    if s.count > 0 {
        let n = s.count as f64;
        s.mean_u = su / n;
        s.mean_v = sv / n;
        s.rms_u = (su2 / n).sqrt();
        s.rms_v = (sv2 / n).sqrt();
        s.rms = ((su2 + sv2) / n).sqrt();
    }
    s
}

/// Border, in vectors, that keeps every compared window one window away from the image edge.
pub fn one_window_border(measured: &VectorField) -> usize {
    let g = &measured.grid;
    g.window_x.max(g.window_y).div_ceil(g.step_x.min(g.step_y))
}
