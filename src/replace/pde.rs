//! Boundary-value fills: a sparse symmetric positive-definite system over the unknowns only,
//! with the valid vectors as Dirichlet data, factorised once (faer sparse Cholesky) and solved
//! for u and v together.

use super::holes::{neighbours4, Holes, NONE};
use crate::error::{Error, Result};
use crate::field::{Status, VectorField};
use faer::prelude::*;
use faer::sparse::{SparseColMat, Triplet};
use faer::Side;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Operator {
    Laplacian,
    Springs,
}

/// Weight of the spring energy added to the second-difference energy. It makes the system
/// definite when the second differences leave modes free (a region holding one valid vector,
/// a single row of vectors), filling those modes flat, and moves well-posed fills by ~1e-6.
const REGULARISATION: f64 = 1e-6;

/// Normal equations N x = r, assembled row by row (each row holds at most a dozen entries).
struct System {
    rows: Vec<Vec<(usize, f64)>>,
    rhs: Vec<[f64; 2]>,
}

impl System {
    fn new(n: usize) -> Self {
        System {
            rows: vec![Vec::new(); n],
            rhs: vec![[0.0; 2]; n],
        }
    }

    fn add(&mut self, i: usize, j: usize, value: f64) {
        let row = &mut self.rows[i];
        match row.iter_mut().find(|(c, _)| *c == j) {
            Some((_, v)) => *v += value,
            None => row.push((j, value)),
        }
    }
}

pub(super) fn solve(
    field: &VectorField,
    holes: &Holes,
    op: Operator,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let mut sys = System::new(holes.cells.len());
    match op {
        Operator::Springs => add_springs(field, holes, &mut sys, 1.0),
        Operator::Laplacian => {
            add_second_differences(field, holes, &mut sys);
            add_springs(field, holes, &mut sys, REGULARISATION);
        }
    }
    factor_and_solve(sys, op)
}

fn known(field: &VectorField, k: usize) -> [f64; 2] {
    [f64::from(field.u[k]), f64::from(field.v[k])]
}

/// Energy Σ w·(x_a − x_b)² over the springs between 4-neighbours with at least one unknown.
fn add_springs(field: &VectorField, holes: &Holes, sys: &mut System, w: f64) {
    let (nx, ny) = (field.grid.nx, field.grid.ny);
    for (a, &k) in holes.cells.iter().enumerate() {
        for j in neighbours4(k, nx, ny) {
            let b = holes.unknown_of[j];
            if b != NONE {
                if b > a {
                    sys.add(a, a, w);
                    sys.add(b, b, w);
                    sys.add(a, b, -w);
                    sys.add(b, a, -w);
                }
            } else if field.status[j] == Status::Valid {
                sys.add(a, a, w);
                let x = known(field, j);
                sys.rhs[a][0] += w * x[0];
                sys.rhs[a][1] += w * x[1];
            }
        }
    }
}

/// Energy Σ (x₋ − 2x₀ + x₊)² over every in-grid, unmasked three-point stencil along x or y
/// that contains an unknown.
fn add_second_differences(field: &VectorField, holes: &Holes, sys: &mut System) {
    let (nx, ny) = (field.grid.nx, field.grid.ny);
    let usable = |ix: usize, iy: usize| field.status[iy * nx + ix] != Status::Masked;
    // Bit 0: stencil along x centred here already added; bit 1: along y.
    let mut done = vec![0u8; field.len()];
    for &k in &holes.cells {
        let (ix, iy) = (k % nx, k / nx);
        for (bit, horizontal) in [(1u8, true), (2u8, false)] {
            let (pos, len) = if horizontal { (ix, nx) } else { (iy, ny) };
            for centre in pos.saturating_sub(1)..=(pos + 1) {
                if centre == 0 || centre + 1 >= len {
                    continue;
                }
                let cell = |p: usize| if horizontal { (p, iy) } else { (ix, p) };
                let stencil = [cell(centre - 1), cell(centre), cell(centre + 1)];
                if !stencil.iter().all(|&(x, y)| usable(x, y)) {
                    continue;
                }
                let (cx, cy) = stencil[1];
                let c = cy * nx + cx;
                if done[c] & bit != 0 {
                    continue;
                }
                done[c] |= bit;
                let mut unknowns = [(0usize, 0.0f64); 3];
                let mut n_unknown = 0;
                let mut data = [0.0f64; 2];
                for (&(x, y), coef) in stencil.iter().zip([1.0, -2.0, 1.0]) {
                    let j = y * nx + x;
                    match holes.unknown_of[j] {
                        NONE => {
                            let v = known(field, j);
                            data[0] += coef * v[0];
                            data[1] += coef * v[1];
                        }
                        a => {
                            unknowns[n_unknown] = (a, coef);
                            n_unknown += 1;
                        }
                    }
                }
                for &(a, ca) in &unknowns[..n_unknown] {
                    for &(b, cb) in &unknowns[..n_unknown] {
                        sys.add(a, b, ca * cb);
                    }
                    sys.rhs[a][0] -= ca * data[0];
                    sys.rhs[a][1] -= ca * data[1];
                }
            }
        }
    }
}

fn factor_and_solve(sys: System, op: Operator) -> Result<(Vec<f64>, Vec<f64>)> {
    let n = sys.rows.len();
    let fail = |what: String| Error::Settings(format!("replacement ({op:?}): {what}"));
    let triplets: Vec<Triplet<usize, usize, f64>> = sys
        .rows
        .iter()
        .enumerate()
        .flat_map(|(i, row)| row.iter().map(move |&(j, v)| Triplet::new(i, j, v)))
        .collect();
    let matrix = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &triplets)
        .map_err(|e| fail(format!("cannot build the sparse matrix: {e:?}")))?;
    let mut rhs = Mat::<f64>::from_fn(n, 2, |i, j| sys.rhs[i][j]);
    match matrix.sp_cholesky(Side::Lower) {
        Ok(llt) => llt.solve_in_place(rhs.as_mut()),
        // Round-off on a nearly singular system; LU with pivoting still solves it.
        Err(_) => matrix
            .sp_lu()
            .map_err(|e| fail(format!("sparse factorisation failed: {e:?}")))?
            .solve_in_place(rhs.as_mut()),
    }
    let u: Vec<f64> = (0..n).map(|i| rhs[(i, 0)]).collect();
    let v: Vec<f64> = (0..n).map(|i| rhs[(i, 1)]).collect();
    if u.iter().chain(&v).any(|x| !x.is_finite()) {
        return Err(fail("the sparse solve gave non-finite values".into()));
    }
    Ok((u, v))
}
