//! Local-median fill, from the edge of each hole inwards: a pass fills the unknowns with the
//! most known neighbours (valid or filled in an earlier pass), so the values of a large hole
//! come from well-supported cells first and the result does not depend on the sweep order.

use super::holes::Holes;
use crate::field::{Status, VectorField};
use crate::validate::median_in_place;

/// A cell with this many known neighbours is filled without waiting for better-supported ones.
const ENOUGH_NEIGHBOURS: usize = 3;

pub(super) fn fill(field: &VectorField, holes: &Holes, radius: usize) -> (Vec<f64>, Vec<f64>) {
    let (nx, ny) = (field.grid.nx, field.grid.ny);
    let mut known: Vec<bool> = field.status.iter().map(|s| *s == Status::Valid).collect();
    let mut u: Vec<f64> = field.u.iter().map(|&x| f64::from(x)).collect();
    let mut v: Vec<f64> = field.v.iter().map(|&x| f64::from(x)).collect();
    let mut pending: Vec<usize> = holes.cells.clone();
    let (mut bu, mut bv) = (Vec::new(), Vec::new());
    while !pending.is_empty() {
        let counts: Vec<usize> = pending
            .iter()
            .map(|&k| window(k, nx, ny, radius).filter(|&j| known[j]).count())
            .collect();
        let best = counts.iter().copied().max().unwrap_or(0);
        if best == 0 {
            // Unreachable for fillable holes, which touch a valid vector; kept as a guard.
            break;
        }
        let need = best.min(ENOUGH_NEIGHBOURS);
        let mut updates = Vec::new();
        let mut rest = Vec::new();
        for (&k, &c) in pending.iter().zip(&counts) {
            if c < need {
                rest.push(k);
                continue;
            }
            bu.clear();
            bv.clear();
            for j in window(k, nx, ny, radius).filter(|&j| known[j]) {
                bu.push(u[j]);
                bv.push(v[j]);
            }
            updates.push((k, median_in_place(&mut bu), median_in_place(&mut bv)));
        }
        for (k, mu, mv) in updates {
            u[k] = mu;
            v[k] = mv;
            known[k] = true;
        }
        pending = rest;
    }
    let pick = |x: &[f64]| holes.cells.iter().map(|&k| x[k]).collect();
    (pick(&u), pick(&v))
}

/// The (2·radius+1)² neighbourhood of `k` inside the grid, centre excluded.
fn window(k: usize, nx: usize, ny: usize, radius: usize) -> impl Iterator<Item = usize> {
    let (ix, iy) = (k % nx, k / nx);
    (iy.saturating_sub(radius)..(iy + radius + 1).min(ny))
        .flat_map(move |jy| {
            (ix.saturating_sub(radius)..(ix + radius + 1).min(nx)).map(move |jx| jy * nx + jx)
        })
        .filter(move |&j| j != k)
}
