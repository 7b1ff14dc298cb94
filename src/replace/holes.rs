//! Which vectors are unknown and which of them can be filled.

use crate::field::{Status, VectorField};
use std::collections::VecDeque;

pub(super) struct Holes {
    /// Vector index of each fillable unknown, in increasing order.
    pub cells: Vec<usize>,
    /// Unknown number of each vector (`usize::MAX` for knowns, masked and unfillable).
    pub unknown_of: Vec<usize>,
    /// Unknowns whose region holds no valid vector.
    pub unfillable: Vec<usize>,
    pub masked: usize,
}

pub(super) const NONE: usize = usize::MAX;

impl Holes {
    pub fn find(field: &VectorField) -> Holes {
        let (nx, ny) = (field.grid.nx, field.grid.ny);
        let n = field.len();
        let is_unknown = |k: usize| !matches!(field.status[k], Status::Valid | Status::Masked);
        let mut region = vec![NONE; n];
        let mut fillable_region = Vec::new();
        let mut queue = VecDeque::new();
        for start in 0..n {
            if !is_unknown(start) || region[start] != NONE {
                continue;
            }
            let id = fillable_region.len();
            let mut touches_valid = false;
            region[start] = id;
            queue.push_back(start);
            while let Some(k) = queue.pop_front() {
                for j in neighbours4(k, nx, ny) {
                    if field.status[j] == Status::Valid {
                        touches_valid = true;
                    } else if is_unknown(j) && region[j] == NONE {
                        region[j] = id;
                        queue.push_back(j);
                    }
                }
            }
            fillable_region.push(touches_valid);
        }
        let mut cells = Vec::new();
        let mut unfillable = Vec::new();
        let mut unknown_of = vec![NONE; n];
        for k in 0..n {
            if region[k] == NONE {
                continue;
            }
            if fillable_region[region[k]] {
                unknown_of[k] = cells.len();
                cells.push(k);
            } else {
                unfillable.push(k);
            }
        }
        Holes {
            cells,
            unknown_of,
            unfillable,
            masked: field
                .status
                .iter()
                .filter(|s| **s == Status::Masked)
                .count(),
        }
    }
}

/// In-grid 4-neighbours of vector `k`.
pub(super) fn neighbours4(k: usize, nx: usize, ny: usize) -> impl Iterator<Item = usize> {
    let (ix, iy) = (k % nx, k / nx);
    [
        (ix > 0).then(|| k - 1),
        (ix + 1 < nx).then(|| k + 1),
        (iy > 0).then(|| k - nx),
        (iy + 1 < ny).then(|| k + nx),
    ]
    .into_iter()
    .flatten()
}
