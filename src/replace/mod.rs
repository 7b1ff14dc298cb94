//! Replacement of rejected vectors (TecPIV §3.4).
//!
//! Every vector that is neither valid nor masked (rejected by a filter, or with no correlation)
//! is an unknown. Masked vectors lie outside the model: they are never filled and never serve
//! as data; to the PDE methods they are a wall (zero normal derivative), like the grid edge.
//! Filled vectors get `interpolated = true` and keep their status code, so the reason for the
//! rejection stays in the output. Unknowns whose 4-connected region (through non-masked
//! vectors) touches no valid vector cannot be filled: they are left as they are, unflagged,
//! and counted in the report. A field without any valid vector is therefore not an error.

mod holes;
mod local_median;
mod pde;

use crate::error::{Error, Result};
use crate::field::VectorField;
use serde::{Deserialize, Serialize};
use std::fmt;

/// How the unknowns are filled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "snake_case", deny_unknown_fields)]
pub enum Replacement {
    /// Least-squares minimum of the squared second differences ∂²/∂x², ∂²/∂y² over every
    /// stencil touching an unknown (inpaint_nans' Laplacian family). Reproduces linear fields
    /// exactly, also in holes at the border, where it extrapolates the gradient.
    Laplacian,
    /// Springs between 4-neighbours (inpaint_nans' spring metaphor): a harmonic fill that
    /// stays within the range of the surrounding data and extrapolates flat at the border.
    Springs,
    /// Median of the valid (and already filled) vectors in a (2·radius+1)² neighbourhood,
    /// filled from the edge of each hole inwards.
    LocalMedian {
        #[serde(default = "default_radius")]
        radius: usize,
    },
}

fn default_radius() -> usize {
    1
}

impl Replacement {
    pub fn name(&self) -> &'static str {
        match self {
            Replacement::Laplacian => "laplacian",
            Replacement::Springs => "springs",
            Replacement::LocalMedian { .. } => "median",
        }
    }

    pub fn check(&self) -> Result<()> {
        if let Replacement::LocalMedian { radius } = *self {
            if !(1..=3).contains(&radius) {
                return Err(Error::Settings(format!(
                    "median replacement: radius {radius} must be 1, 2 or 3"
                )));
            }
        }
        Ok(())
    }
}

/// What replacement did.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct ReplaceReport {
    pub method: &'static str,
    pub filled: usize,
    /// Unknowns in regions without any valid vector, left unfilled.
    pub unfilled: usize,
    /// Masked vectors, left as they are.
    pub masked: usize,
    /// Valid vectors with a non-finite component, demoted to no correlation and filled.
    pub non_finite: usize,
}

impl fmt::Display for ReplaceReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "replacement ({}): {} filled", self.method, self.filled)?;
        if self.unfilled > 0 {
            write!(
                f,
                ", {} left unfilled (no valid vector in their region)",
                self.unfilled
            )?;
        }
        if self.masked > 0 {
            write!(f, ", {} masked left as they are", self.masked)?;
        }
        Ok(())
    }
}

/// Fills the unknowns of `field` by `method`; see the module documentation for which vectors
/// are filled. Fails only on bad settings or if the sparse factorisation fails.
pub fn replace(field: &mut VectorField, method: &Replacement) -> Result<ReplaceReport> {
    method.check()?;
    let non_finite = crate::validate::demote_non_finite(field);
    let holes = holes::Holes::find(field);
    for &k in holes.cells.iter().chain(&holes.unfillable) {
        field.interpolated[k] = false;
    }
    if !holes.cells.is_empty() {
        let (u, v) = match *method {
            Replacement::Laplacian => pde::solve(field, &holes, pde::Operator::Laplacian)?,
            Replacement::Springs => pde::solve(field, &holes, pde::Operator::Springs)?,
            Replacement::LocalMedian { radius } => local_median::fill(field, &holes, radius),
        };
        for (a, &k) in holes.cells.iter().enumerate() {
            field.u[k] = u[a] as f32;
            field.v[k] = v[a] as f32;
            field.interpolated[k] = true;
        }
    }
    Ok(ReplaceReport {
        method: method.name(),
        filled: holes.cells.len(),
        unfilled: holes.unfillable.len(),
        masked: holes.masked,
        non_finite,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::Status;
    use crate::grid::{Grid, GridSpec};

    fn linear(nx: usize, ny: usize) -> VectorField {
        let grid = Grid::new(&GridSpec::square(16, 16), 16 * nx, 16 * ny).unwrap();
        let mut f = VectorField::zeros(grid);
        for iy in 0..ny {
            for ix in 0..nx {
                let k = f.index(ix, iy);
                f.u[k] = 0.5 + 0.1 * ix as f32 - 0.05 * iy as f32;
                f.v[k] = -1.0 + 0.02 * ix as f32 + 0.07 * iy as f32;
            }
        }
        f
    }

    #[test]
    fn laplacian_reproduces_linear_field_in_border_and_corner_holes() {
        let truth = linear(12, 9);
        let mut f = truth.clone();
        // A corner block, a strip along the bottom edge and an interior blob.
        let mut rejected = Vec::new();
        for iy in 0..9 {
            for ix in 0..12 {
                if (ix < 3 && iy < 3) || iy == 8 && ix > 4 || (5..8).contains(&ix) && iy == 4 {
                    rejected.push(f.index(ix, iy));
                }
            }
        }
        for &k in &rejected {
            f.status[k] = Status::Median;
            f.u[k] = 99.0;
            f.v[k] = f32::NAN;
        }
        let r = replace(&mut f, &Replacement::Laplacian).unwrap();
        assert_eq!(r.filled, rejected.len());
        for &k in &rejected {
            assert!(f.interpolated[k]);
            assert_eq!(f.status[k], Status::Median);
            assert!(
                (f.u[k] - truth.u[k]).abs() < 1e-4,
                "{k}: {} vs {}",
                f.u[k],
                truth.u[k]
            );
            assert!((f.v[k] - truth.v[k]).abs() < 1e-4);
        }
    }

    #[test]
    fn springs_fill_a_single_hole_with_the_neighbour_mean() {
        let mut f = linear(5, 5);
        let k = f.index(2, 2);
        let mean = (f.u[k - 1] + f.u[k + 1] + f.u[k - 5] + f.u[k + 5]) / 4.0;
        f.status[k] = Status::NoCorrelation;
        f.u[k] = 0.0;
        replace(&mut f, &Replacement::Springs).unwrap();
        assert!((f.u[k] - mean).abs() < 1e-6);
    }

    #[test]
    fn masked_vectors_stay_and_isolated_regions_are_reported() {
        let mut f = linear(6, 4);
        // Column 3 masked splits the grid; the right part is all rejected: nothing to fill from.
        for iy in 0..4 {
            let m = f.index(3, iy);
            f.status[m] = Status::Masked;
            for ix in 4..6 {
                let k = f.index(ix, iy);
                f.status[k] = Status::Median;
            }
        }
        let k = f.index(1, 1);
        f.status[k] = Status::Snr;
        let masked_u = f.u[f.index(3, 0)];
        for method in [
            Replacement::Laplacian,
            Replacement::Springs,
            Replacement::LocalMedian { radius: 1 },
        ] {
            let mut g = f.clone();
            let r = replace(&mut g, &method).unwrap();
            assert_eq!((r.filled, r.unfilled, r.masked), (1, 8, 4), "{method:?}");
            assert!(g.interpolated[k] && !g.interpolated[g.index(4, 0)]);
            assert_eq!(g.u[g.index(3, 0)], masked_u);
            assert!(r.to_string().contains("8 left unfilled"), "{r}");
        }
    }

    #[test]
    fn all_invalid_field_fills_nothing_and_says_so() {
        let mut f = linear(4, 4);
        f.status.iter_mut().for_each(|s| *s = Status::NoCorrelation);
        f.u.iter_mut().for_each(|u| *u = f32::NAN);
        let r = replace(&mut f, &Replacement::Laplacian).unwrap();
        assert_eq!((r.filled, r.unfilled), (0, 16));
        assert!(f.interpolated.iter().all(|i| !i));
    }

    #[test]
    fn one_valid_vector_fills_everything_with_its_value() {
        let mut f = linear(7, 5);
        let keep = f.index(6, 4);
        for k in 0..f.len() {
            if k != keep {
                f.status[k] = Status::Median;
            }
        }
        for method in [
            Replacement::Laplacian,
            Replacement::Springs,
            Replacement::LocalMedian { radius: 2 },
        ] {
            let mut g = f.clone();
            let r = replace(&mut g, &method).unwrap();
            assert_eq!(r.filled, 34);
            for k in 0..g.len() {
                assert!(
                    (g.u[k] - f.u[keep]).abs() < 1e-3,
                    "{method:?} {k} {}",
                    g.u[k]
                );
                assert!((g.v[k] - f.v[keep]).abs() < 1e-3);
            }
        }
    }

    #[test]
    fn bad_radius_is_a_settings_error() {
        let mut f = linear(3, 3);
        let e = replace(&mut f, &Replacement::LocalMedian { radius: 0 }).unwrap_err();
        assert!(e.to_string().contains("radius 0"), "{e}");
    }
}
