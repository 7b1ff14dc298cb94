//! Normalised median test (Westerweel & Scarano 2005, TecPIV eq. 6).
//!
//! For each component, with D̃ the median of the valid neighbours (centre excluded) and r̃ the
//! median of their absolute deviations from D̃, the normalised residual is
//! r = |D − D̃| / (r̃ + ε). The residual is normalised by the local spread, so one threshold
//! works in calm and in strongly deforming regions alike.
//!
//! ε is the acceptable fluctuation level, the field's noise (Westerweel & Scarano): the value
//! given is a floor, raised to the residual noise measured on the field itself
//! ([`noise_level`]). A field whose every vector carries the noise of decorrelated texture then
//! keeps its vectors, while an outlier, far outside that noise, is still rejected; a clean
//! field's noise stays below the floor and the test is the literature's.

use crate::field::{Status, VectorField};
use crate::kernels_cpu::median_test::{self as twin, MedianParams, MIN_NEIGHBOURS};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How the residuals of u and v decide.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MedianCombine {
    /// Reject when either component's residual exceeds the threshold (Westerweel & Scarano).
    #[default]
    Either,
    /// Reject when √(r_u² + r_v²) exceeds the threshold (as PIVlab does); slightly stricter.
    Norm,
}

#[derive(Clone, Copy)]
pub(super) struct MedianTest {
    pub radius: usize,
    pub epsilon: f64,
    pub threshold: f64,
    pub combine: MedianCombine,
}

impl MedianTest {
    /// The kernel's parameters for a field of `nx` × `ny` vectors.
    pub(super) fn params(&self, nx: usize, ny: usize) -> MedianParams {
        MedianParams {
            nx: nx as u32,
            ny: ny as u32,
            radius: self.radius as u32,
            combine: match self.combine {
                MedianCombine::Either => twin::COMBINE_EITHER,
                MedianCombine::Norm => twin::COMBINE_NORM,
            },
            epsilon: self.epsilon as f32,
            threshold: self.threshold as f32,
            ..MedianParams::default()
        }
    }
}

/// [`apply`] with ε raised to the field's [`noise_level`]; returns (vectors rejected, passes
/// run, ε used).
pub(super) fn apply_above_noise(
    field: &mut VectorField,
    test: &MedianTest,
    iterations: usize,
) -> (usize, usize, f64) {
    let epsilon = test.epsilon.max(noise_level(field));
    let (rejected, passes) = apply(field, &MedianTest { epsilon, ..*test }, iterations);
    (rejected, passes, epsilon)
}

/// Runs up to `iterations` passes; returns (vectors rejected, passes run).
pub(super) fn apply(
    field: &mut VectorField,
    test: &MedianTest,
    iterations: usize,
) -> (usize, usize) {
    let mut total = 0;
    let mut passes = 0;
    for _ in 0..iterations {
        passes += 1;
        let rejected = one_pass(field, test);
        if rejected.is_empty() {
            break;
        }
        total += rejected.len();
        for k in rejected {
            field.status[k] = Status::Median;
        }
    }
    (total, passes)
}

/// The residual noise of a field (px): 1.4826 × the median, over the valid vectors with at
/// least [`MIN_NEIGHBOURS`] valid 3 × 3 neighbours and over both components, of the distance
/// to the neighbours' median — a standard deviation that outliers (a minority) do not move.
pub fn noise_level(field: &VectorField) -> f64 {
    let (nx, ny) = (field.grid.nx, field.grid.ny);
    let pairs: Vec<Option<(f64, f64)>> = (0..field.len())
        .into_par_iter()
        .with_min_len(64)
        .map_init(
            || (Vec::with_capacity(8), Vec::with_capacity(8)),
            |(nu, nv), k| {
                if field.status[k] != Status::Valid {
                    return None;
                }
                let (ix, iy) = (k % nx, k / nx);
                nu.clear();
                nv.clear();
                for jy in iy.saturating_sub(1)..(iy + 2).min(ny) {
                    for jx in ix.saturating_sub(1)..(ix + 2).min(nx) {
                        let j = jy * nx + jx;
                        if j != k && field.status[j] == Status::Valid {
                            nu.push(f64::from(field.u[j]));
                            nv.push(f64::from(field.v[j]));
                        }
                    }
                }
                (nu.len() >= MIN_NEIGHBOURS).then(|| {
                    (
                        (f64::from(field.u[k]) - median_in_place(nu)).abs(),
                        (f64::from(field.v[k]) - median_in_place(nv)).abs(),
                    )
                })
            },
        )
        .collect();
    let mut residuals: Vec<f64> = pairs
        .into_iter()
        .flatten()
        .flat_map(|(u, v)| [u, v])
        .collect();
    if residuals.is_empty() {
        return 0.0;
    }
    1.4826 * median_in_place(&mut residuals)
}

/// The scatter of a field (px): its noise with the flow's curvature taken out. At each vector
/// whose 3 × 3 block is valid, the tensor product of second differences, (1, −2, 1) along x
/// times (1, −2, 1) along y, cancels every field that is at most quadratic in x and y (and
/// x²y, xy²) and multiplies independent noise of standard deviation σ by 6; the scatter is
/// 1.4826 × the median over both components, divided by 6. [`noise_level`] reads a curved
/// flow on a coarse grid as noise (a clean Rankine vortex at 16-px steps by 0.05–0.07 px);
/// this does not (0.01–0.02 px).
pub fn scatter_level(field: &VectorField) -> f64 {
    let (nx, ny) = (field.grid.nx, field.grid.ny);
    let usable = |k: usize| {
        field.status[k] == Status::Valid && field.u[k].is_finite() && field.v[k].is_finite()
    };
    const TAPS: [f64; 3] = [1.0, -2.0, 1.0];
    let mut residuals = Vec::with_capacity(2 * field.len());
    for iy in 1..ny.saturating_sub(1) {
        for ix in 1..nx.saturating_sub(1) {
            let block = || {
                (0..3)
                    .flat_map(move |dy| (0..3).map(move |dx| (dx, dy)))
                    .map(|(dx, dy)| ((iy + dy - 1) * nx + ix + dx - 1, TAPS[dx] * TAPS[dy]))
            };
            if !block().all(|(k, _)| usable(k)) {
                continue;
            }
            let (du, dv) = block().fold((0.0, 0.0), |(du, dv), (k, c)| {
                (
                    du + c * f64::from(field.u[k]),
                    dv + c * f64::from(field.v[k]),
                )
            });
            residuals.push(du.abs());
            residuals.push(dv.abs());
        }
    }
    if residuals.is_empty() {
        return 0.0;
    }
    1.4826 * median_in_place(&mut residuals) / 6.0
}

/// Tests every valid vector against the state at the start of the pass, so the result does
/// not depend on the order of the sweep. Of the vectors that fail, a pass rejects those whose
/// score is the largest among the failing vectors of their neighbourhood: an outlier inflates
/// the residuals of its valid neighbours, and a valid vector surrounded by several outliers
/// would otherwise be rejected with them. Once the outliers are gone, the next pass tests it
/// against clean neighbours.
fn one_pass(field: &VectorField, test: &MedianTest) -> Vec<usize> {
    let p = test.params(field.grid.nx, field.grid.ny);
    let status: Vec<u32> = field
        .status
        .iter()
        .map(|&s| if s == Status::Valid { twin::VALID } else { 0 })
        .collect();
    // In parallel: between the passes of a multi-pass run this is the largest serial step.
    let score: Vec<f64> = (0..field.len())
        .into_par_iter()
        .with_min_len(64)
        .map_init(twin::Scratch::default, |scratch, k| {
            twin::score(&p, &field.u, &field.v, &status, k, scratch)
        })
        .collect();
    (0..field.len())
        .filter(|&k| twin::rejects(&p, |j| score[j], k))
        .collect()
}

/// Counts up to which [`median_in_place`] sorts instead of selecting.
const SMALL: usize = 32;

/// Median of finite values (mean of the two middle ones for an even count); reorders `values`.
/// Panics on an empty slice: callers guarantee at least one value.
pub(crate) fn median_in_place(values: &mut [f64]) -> f64 {
    let n = values.len();
    assert!(n > 0, "median of no values");
    let mid = n / 2;
    if n <= SMALL {
        // A neighbourhood's few values: sorted by insertion, the same middle values as the
        // selection below (both order by `total_cmp`) at a fraction of its cost.
        for i in 1..n {
            let mut j = i;
            while j > 0 && values[j - 1].total_cmp(&values[j]).is_gt() {
                values.swap(j - 1, j);
                j -= 1;
            }
        }
        return if n % 2 == 1 {
            values[mid]
        } else {
            0.5 * (values[mid - 1] + values[mid])
        };
    }
    let (low, m, _) = values.select_nth_unstable_by(mid, f64::total_cmp);
    let upper = *m;
    if n % 2 == 1 {
        upper
    } else {
        let lower = low.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lower + upper)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Grid, GridSpec};

    fn test_default() -> MedianTest {
        MedianTest {
            radius: 1,
            epsilon: 0.1,
            threshold: 2.0,
            combine: MedianCombine::Either,
        }
    }

    #[test]
    fn scatter_ignores_a_quadratic_flow_and_reads_independent_noise() {
        let grid = Grid::new(&GridSpec::square(16, 8), 496, 496).unwrap();
        let mut field = VectorField::zeros(grid);
        // Box–Muller on a fixed linear congruential sequence: σ = 0.1 px per component.
        let mut state = 12345u64;
        let mut uniform = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let mut gauss =
            || (-2.0 * uniform().ln()).sqrt() * (std::f64::consts::TAU * uniform()).cos();
        let noise: Vec<(f64, f64)> = (0..field.len())
            .map(|_| (0.1 * gauss(), 0.1 * gauss()))
            .collect();
        let curved = |k: usize| {
            let (x, y) = ((k % grid.nx) as f64, (k / grid.nx) as f64);
            (
                0.004 * x * x - 0.003 * x * y + 0.1 * y,
                -0.002 * y * y + 0.05 * x,
            )
        };
        for k in 0..field.len() {
            (field.u[k], field.v[k]) = (curved(k).0 as f32, curved(k).1 as f32);
        }
        assert!(scatter_level(&field) < 1e-4, "{}", scatter_level(&field));
        for ((u, v), &(nu, nv)) in field.u.iter_mut().zip(field.v.iter_mut()).zip(&noise) {
            *u += nu as f32;
            *v += nv as f32;
        }
        let s = scatter_level(&field);
        assert!((s - 0.1).abs() < 0.01, "{s}");
    }

    #[test]
    fn small_counts_give_the_selection_s_median_to_the_bit() {
        let mut s = 12345u64;
        for n in 1..=40usize {
            for round in 0..20 {
                let values: Vec<f64> = (0..n)
                    .map(|_| {
                        s = s
                            .wrapping_mul(6364136223846793005)
                            .wrapping_add(1442695040888963407);
                        let x = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                        // Ties and signed zeros in some rounds.
                        if round % 3 == 0 {
                            (x * 4.0).round() * 0.0 + (x * 4.0).round()
                        } else {
                            x
                        }
                    })
                    .collect();
                let mut sorted = values.clone();
                sorted.sort_by(f64::total_cmp);
                let mid = n / 2;
                let lower = sorted[..mid]
                    .iter()
                    .copied()
                    .fold(f64::NEG_INFINITY, f64::max);
                let want = if n % 2 == 1 {
                    sorted[mid]
                } else {
                    0.5 * (lower + sorted[mid])
                };
                let got = median_in_place(&mut values.clone());
                assert_eq!(got.to_bits(), want.to_bits(), "n = {n}");
            }
        }
    }

    #[test]
    fn scores_with_one_scratch_for_all_vectors_are_those_with_fresh_buffers() {
        // Noise, outliers, holes and a masked border, so that neighbourhoods grow and shrink
        // from vector to vector and the buffers carry longer lists into shorter ones.
        let grid = Grid::new(&GridSpec::square(16, 8), 160, 120).unwrap();
        let mut f = VectorField::zeros(grid);
        let mut s = 777u64;
        let mut next = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for k in 0..f.len() {
            f.u[k] = (0.02 * k as f64 + 0.3 * next()) as f32;
            f.v[k] = (-0.01 * k as f64 + 0.3 * next()) as f32;
            let r = next();
            if r < 0.05 {
                f.u[k] += 9.0;
            } else if r < 0.15 {
                f.status[k] = Status::Median;
            } else if k % grid.nx == 0 {
                f.status[k] = Status::Masked;
            }
        }
        for radius in [1, 2] {
            let test = MedianTest {
                radius,
                ..test_default()
            };
            let p = test.params(grid.nx, grid.ny);
            let status: Vec<u32> = f
                .status
                .iter()
                .map(|&s| if s == Status::Valid { twin::VALID } else { 0 })
                .collect();
            let mut scratch = twin::Scratch::default();
            for k in 0..f.len() {
                let shared = twin::score(&p, &f.u, &f.v, &status, k, &mut scratch);
                let fresh = twin::score(&p, &f.u, &f.v, &status, k, &mut twin::Scratch::default());
                assert_eq!(
                    shared.to_bits(),
                    fresh.to_bits(),
                    "radius {radius}, vector {k}"
                );
            }
        }
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median_in_place(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median_in_place(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median_in_place(&mut [7.0]), 7.0);
    }

    #[test]
    fn residual_matches_hand_computation() {
        // Neighbours 1,2,3,4,5,6,7,8: median 4.5, deviations 3.5,2.5,1.5,0.5,0.5,1.5,2.5,3.5
        // → median deviation 2.0; x = 10 gives 5.5 / 2.1.
        let mut n: Vec<f64> = (1..=8).map(f64::from).collect();
        let r = twin::residual(10.0, &mut n, &mut Vec::new(), 0.1);
        assert!((r - 5.5 / 2.1).abs() < 1e-12);
    }

    #[test]
    fn single_outlier_in_linear_field_is_rejected_alone() {
        let grid = Grid::new(&GridSpec::square(16, 8), 160, 160).unwrap();
        let mut f = VectorField::zeros(grid);
        for iy in 0..grid.ny {
            for ix in 0..grid.nx {
                let k = f.index(ix, iy);
                f.u[k] = 0.05 * ix as f32;
                f.v[k] = -0.03 * iy as f32;
            }
        }
        let k = f.index(7, 9);
        f.v[k] += 1.0;
        let (n, passes) = apply(&mut f, &test_default(), 3);
        assert_eq!(n, 1);
        assert_eq!(passes, 2);
        assert_eq!(f.status[k], Status::Median);
    }

    #[test]
    fn rejected_and_masked_vectors_are_not_neighbours() {
        let grid = Grid::new(&GridSpec::square(16, 16), 48, 48).unwrap();
        let mut f = VectorField::zeros(grid);
        // Centre is fine; five of its neighbours carry wild values but are not valid.
        for (j, s) in [(0, Status::Masked), (1, Status::MinMax), (2, Status::Snr)] {
            f.u[j] = 50.0;
            f.status[j] = s;
        }
        for j in [3, 5] {
            f.u[j] = 50.0;
            f.status[j] = Status::NoCorrelation;
        }
        let (n, _) = apply(&mut f, &test_default(), 1);
        assert_eq!(n, 0);
    }

    #[test]
    fn valid_vector_among_outliers_survives_while_they_are_rejected() {
        let grid = Grid::new(&GridSpec::square(16, 8), 160, 160).unwrap();
        let mut f = VectorField::zeros(grid);
        for k in 0..f.len() {
            f.u[k] = 0.02 * (k % grid.nx) as f32;
        }
        // Three outliers around (0, 5) on the edge: five neighbours, three of them wild.
        let centre = f.index(0, 5);
        let outliers = [f.index(0, 4), f.index(1, 5), f.index(1, 6)];
        for (i, &k) in outliers.iter().enumerate() {
            f.u[k] = 9.0 + i as f32;
            f.v[k] = -7.0;
        }
        let (n, _) = apply(&mut f, &test_default(), 10);
        assert_eq!(n, 3);
        assert!(outliers.iter().all(|&k| f.status[k] == Status::Median));
        assert_eq!(f.status[centre], Status::Valid);
    }

    #[test]
    fn too_few_neighbours_leaves_vector_untested() {
        // Row of three: two neighbours at most, however far the neighbourhood grows.
        let grid = Grid::new(&GridSpec::square(16, 16), 48, 16).unwrap();
        let mut f = VectorField::zeros(grid);
        f.u[0] = 30.0;
        assert_eq!(apply(&mut f, &test_default(), 3).0, 0);
    }

    #[test]
    fn neighbourhood_grows_when_neighbours_are_missing() {
        // Row of six: vector 0 has one neighbour at radius 1, three within radius 3.
        let grid = Grid::new(&GridSpec::square(16, 16), 96, 16).unwrap();
        let mut f = VectorField::zeros(grid);
        f.u[0] = 30.0;
        assert_eq!(apply(&mut f, &test_default(), 3).0, 1);
        assert_eq!(f.status[0], Status::Median);
    }

    #[test]
    fn norm_combination_is_stricter_than_either() {
        let grid = Grid::new(&GridSpec::square(16, 16), 48, 48).unwrap();
        let mut f = VectorField::zeros(grid);
        // Neighbour spread 0 → residual = |Δ| / ε. Δ = 0.15 on both: 1.5 each, norm 2.12.
        f.u[4] = 0.15;
        f.v[4] = 0.15;
        let mut g = f.clone();
        assert_eq!(apply(&mut f, &test_default(), 1).0, 0);
        let norm = MedianTest {
            combine: MedianCombine::Norm,
            ..test_default()
        };
        assert_eq!(apply(&mut g, &norm, 1).0, 1);
    }
}
