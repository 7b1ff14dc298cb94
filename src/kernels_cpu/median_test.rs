//! Twin of `shaders/median_test.wgsl`: one pass of the normalised median test (Westerweel &
//! Scarano 2005) over a vector grid, in two dispatches. [`STAGE_SCORE`] writes each valid
//! vector's normalised residual against the state at the start of the pass; [`STAGE_REJECT`]
//! rejects the failing vectors whose score is the largest among the failing vectors of their
//! neighbourhood, and counts them. The CPU validation ([`crate::validate`]) runs these
//! functions; it keeps the residuals in f64 where the kernel, without f64, has f32.
//!
//! Bindings: 0 `params` (uniform [`MedianParams`]), 1 `u`, 2 `v` (storage f32), 3 `status`
//! (storage u32: [`VALID`] or not; the reject stage writes [`REJECTED`]), 4 `score` (storage
//! f32, [`UNTESTED`] for vectors not tested), 5 `counts` (storage u32, vectors rejected by each
//! pass, at index `iteration`).

use crate::validate::median_in_place;
use bytemuck::{Pod, Zeroable};

pub const STAGE_SCORE: u32 = 0;
pub const STAGE_REJECT: u32 = 1;
/// Status of a vector that is tested and serves as a neighbour.
pub const VALID: u32 = 1;
/// Status the reject stage gives an outlier.
pub const REJECTED: u32 = 2;
/// Score of a vector that is not valid or has too few valid neighbours: it never fails.
pub const UNTESTED: f32 = -1.0;
/// Reject when either component's residual exceeds the threshold; else their norm.
pub const COMBINE_EITHER: u32 = 0;
pub const COMBINE_NORM: u32 = 1;

/// A median of one or two values says nothing about an outlier: with fewer valid neighbours
/// than this (at an edge, beside rejected vectors) the neighbourhood grows by one ring, up to
/// `MAX_GROWTH` rings, and a vector still short of neighbours is left untested.
pub const MIN_NEIGHBOURS: usize = 3;
pub const MAX_GROWTH: usize = 2;
/// Neighbours of the widest neighbourhood (radius 3 grown by 2: 11 × 11 less the centre), the
/// size of the kernel's private arrays.
pub const MAX_NEIGHBOURS: usize = 120;
/// Invocations of a workgroup, one per vector.
pub const THREADS: usize = 64;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct MedianParams {
    pub nx: u32,
    pub ny: u32,
    /// 1, 2 or 3.
    pub radius: u32,
    pub combine: u32,
    pub epsilon: f32,
    pub threshold: f32,
    pub stage: u32,
    /// The pass, the index into `counts`.
    pub iteration: u32,
}

/// The neighbours' u and v and their deviations, kept from vector to vector so that a pass
/// allocates per thread, not per vector (the kernel's private arrays).
#[derive(Default)]
pub struct Scratch {
    nu: Vec<f64>,
    nv: Vec<f64>,
    deviations: Vec<f64>,
}

/// The normalised residual of vector `k`, combined over u and v; [`UNTESTED`] for vectors that
/// are not valid or have too few valid neighbours.
pub fn score(
    p: &MedianParams,
    u: &[f32],
    v: &[f32],
    status: &[u32],
    k: usize,
    scratch: &mut Scratch,
) -> f64 {
    if status[k] != VALID {
        return UNTESTED as f64;
    }
    let (nx, ny) = (p.nx as usize, p.ny as usize);
    let (ix, iy) = (k % nx, k / nx);
    let Scratch { nu, nv, deviations } = scratch;
    for r in p.radius as usize..=p.radius as usize + MAX_GROWTH {
        nu.clear();
        nv.clear();
        for jy in iy.saturating_sub(r)..(iy + r + 1).min(ny) {
            for jx in ix.saturating_sub(r)..(ix + r + 1).min(nx) {
                let j = jy * nx + jx;
                if j != k && status[j] == VALID {
                    nu.push(f64::from(u[j]));
                    nv.push(f64::from(v[j]));
                }
            }
        }
        if nu.len() >= MIN_NEIGHBOURS {
            break;
        }
    }
    if nu.len() < MIN_NEIGHBOURS {
        return UNTESTED as f64;
    }
    let epsilon = f64::from(p.epsilon);
    let ru = residual(f64::from(u[k]), nu, deviations, epsilon);
    let rv = residual(f64::from(v[k]), nv, deviations, epsilon);
    if p.combine == COMBINE_NORM {
        ru.hypot(rv)
    } else {
        ru.max(rv)
    }
}

/// |x − median| / (median absolute deviation of the neighbours + ε).
pub fn residual(x: f64, neighbours: &mut [f64], scratch: &mut Vec<f64>, epsilon: f64) -> f64 {
    let med = median_in_place(neighbours);
    scratch.clear();
    scratch.extend(neighbours.iter().map(|n| (n - med).abs()));
    let spread = median_in_place(scratch);
    (x - med).abs() / (spread + epsilon)
}

/// Whether the reject stage rejects vector `k`, given every vector's score: it fails, and no
/// failing vector of its neighbourhood scores higher.
pub fn rejects(p: &MedianParams, score: impl Fn(usize) -> f64, k: usize) -> bool {
    let threshold = f64::from(p.threshold);
    let fails = |j: usize| score(j) > threshold;
    if !fails(k) {
        return false;
    }
    let (nx, ny, r) = (p.nx as usize, p.ny as usize, p.radius as usize);
    let (ix, iy) = (k % nx, k / nx);
    (iy.saturating_sub(r)..(iy + r + 1).min(ny)).all(|jy| {
        (ix.saturating_sub(r)..(ix + r + 1).min(nx)).all(|jx| {
            let j = jy * nx + jx;
            !fails(j) || score(j) <= score(k)
        })
    })
}

/// The whole dispatch of `p.stage`.
pub fn run(
    p: &MedianParams,
    u: &[f32],
    v: &[f32],
    status: &mut [u32],
    scores: &mut [f32],
    counts: &mut [u32],
) {
    let n = (p.nx * p.ny) as usize;
    if p.stage == STAGE_SCORE {
        let mut scratch = Scratch::default();
        for (k, s) in scores.iter_mut().enumerate().take(n) {
            *s = score(p, u, v, status, k, &mut scratch) as f32;
        }
    } else {
        for (k, s) in status.iter_mut().enumerate().take(n) {
            if rejects(p, |j| f64::from(scores[j]), k) {
                *s = REJECTED;
                counts[p.iteration as usize] += 1;
            }
        }
    }
}
