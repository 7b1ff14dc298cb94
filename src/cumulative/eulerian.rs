//! Eulerian cumulative displacement: the sum of the incremental fields at the fixed grid
//! points (TecPIV's method). It is the displacement of whatever material passes each point,
//! exact where the flow varies little along the paths (a shear zone along its strike), and
//! differs from the Lagrangian one where material crosses gradients.
//!
//! An unusable increment (rejected, masked, non-finite and not filled) adds nothing to its
//! point, which is then short of that pair: the point keeps the partial sum, is counted, and
//! its total carries the most recent rejection status, so that it is never taken as valid.

use super::sample::{check_lengths, usable};
use crate::error::{Error, Result};
use crate::field::{Status, VectorField};
use crate::grid::Grid;

/// Running sum of increments on one grid; memory is a few numbers per vector.
#[derive(Clone, Debug)]
pub struct Eulerian {
    grid: Grid,
    u: Vec<f64>,
    v: Vec<f64>,
    /// Increments that were unusable at each vector.
    missing: Vec<u32>,
    /// Increments that were filled by replacement at each vector.
    filled: Vec<u32>,
    /// Status of the most recent unusable increment at each vector.
    reason: Vec<Status>,
    increments: usize,
    delta_t: Option<f64>,
}

impl Eulerian {
    pub fn new(grid: Grid) -> Self {
        let n = grid.len();
        Eulerian {
            grid,
            u: vec![0.0; n],
            v: vec![0.0; n],
            missing: vec![0; n],
            filled: vec![0; n],
            reason: vec![Status::Valid; n],
            increments: 0,
            delta_t: Some(0.0),
        }
    }

    /// Adds one incremental field; it must lie on this grid.
    pub fn add(&mut self, increment: &VectorField) -> Result<()> {
        check_lengths(increment)?;
        if increment.grid != self.grid {
            return Err(Error::Mismatch(format!(
                "increment {} has a {}×{} grid (window {}×{}, step {}×{}, origin {},{}) \
                 but the cumulative field a {}×{} grid (window {}×{}, step {}×{}, origin {},{})",
                self.increments,
                increment.grid.nx,
                increment.grid.ny,
                increment.grid.window_x,
                increment.grid.window_y,
                increment.grid.step_x,
                increment.grid.step_y,
                increment.grid.origin_x,
                increment.grid.origin_y,
                self.grid.nx,
                self.grid.ny,
                self.grid.window_x,
                self.grid.window_y,
                self.grid.step_x,
                self.grid.step_y,
                self.grid.origin_x,
                self.grid.origin_y,
            )));
        }
        for k in 0..self.grid.len() {
            if usable(increment, k) {
                self.u[k] += f64::from(increment.u[k]);
                self.v[k] += f64::from(increment.v[k]);
                if increment.interpolated[k] {
                    self.filled[k] += 1;
                }
            } else {
                self.missing[k] += 1;
                self.reason[k] = if increment.status[k] == Status::Valid {
                    // Valid but not finite: nothing was measured there.
                    Status::NoCorrelation
                } else {
                    increment.status[k]
                };
            }
        }
        self.delta_t = super::summed_time(self.delta_t, increment.delta_t);
        self.increments += 1;
        Ok(())
    }

    /// Number of increments added.
    pub fn increments(&self) -> usize {
        self.increments
    }

    /// Per vector, how many increments were unusable there.
    pub fn missing(&self) -> &[u32] {
        &self.missing
    }

    /// The cumulative field. A vector short of any increment gets the status of the last one
    /// it missed; one with filled increments is marked interpolated. Extra fields
    /// `eul_missing` and `eul_filled` count them.
    pub fn total(&self) -> VectorField {
        let mut f = VectorField::zeros(self.grid);
        for k in 0..self.grid.len() {
            f.u[k] = self.u[k] as f32;
            f.v[k] = self.v[k] as f32;
            f.status[k] = if self.missing[k] > 0 {
                self.reason[k]
            } else {
                Status::Valid
            };
            f.interpolated[k] = self.filled[k] > 0;
        }
        let count = |c: &[u32]| c.iter().map(|&x| x as f32).collect();
        f.set_extra(
            "eul_missing",
            "1",
            "number of increments unusable at this point (not in the Eulerian sum)",
            count(&self.missing),
        );
        f.set_extra(
            "eul_filled",
            "1",
            "number of increments filled by replacement at this point",
            count(&self.filled),
        );
        f.delta_t = self.delta_t.filter(|_| self.increments > 0);
        f.provenance.tool_version = crate::VERSION.to_string();
        f.provenance.engine = "cumulative".into();
        f.provenance.adapter = format!(
            "Eulerian sum of {} increments on the fixed grid",
            self.increments
        );
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridSpec;

    fn grid() -> Grid {
        Grid::new(&GridSpec::square(16, 8), 64, 48).unwrap()
    }

    #[test]
    fn sums_and_counts_missing_and_filled() {
        let mut e = Eulerian::new(grid());
        let mut a = VectorField::zeros(grid());
        a.u.iter_mut().for_each(|u| *u = 0.25);
        a.v.iter_mut().for_each(|v| *v = -0.5);
        a.delta_t = Some(2.0);
        e.add(&a).unwrap();
        a.status[3] = Status::Median;
        a.status[4] = Status::Snr;
        a.interpolated[4] = true;
        a.v[5] = f32::NAN;
        e.add(&a).unwrap();
        let t = e.total();
        assert_eq!(t.u[0], 0.5);
        assert_eq!(t.v[0], -1.0);
        assert_eq!((t.u[3], t.status[3]), (0.25, Status::Median));
        assert_eq!(
            (t.u[4], t.status[4], t.interpolated[4]),
            (0.5, Status::Valid, true)
        );
        assert_eq!(t.status[5], Status::NoCorrelation);
        assert_eq!(t.extra("eul_missing").unwrap().values[3], 1.0);
        assert_eq!(t.extra("eul_filled").unwrap().values[4], 1.0);
        assert_eq!(t.delta_t, Some(4.0));
        assert_eq!(e.increments(), 2);
    }

    #[test]
    fn another_grid_is_an_error() {
        let mut e = Eulerian::new(grid());
        let other = Grid::new(&GridSpec::square(16, 16), 64, 48).unwrap();
        let err = e.add(&VectorField::zeros(other)).unwrap_err();
        assert!(err.to_string().contains("grid"), "{err}");
    }
}
