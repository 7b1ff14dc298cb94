//! Smoothing by penalised least squares (Garcia 2010, "Robust smoothing of gridded data in one
//! and higher dimensions with missing values", the non-robust variant of `smoothn`).
//!
//! The smoothed field ŷ minimises ‖√W (y − ŷ)‖² + s‖L ŷ‖², with L the discrete Laplacian with
//! reflective borders and W = 1 on usable vectors (valid or interpolated), 0 elsewhere. The
//! discrete cosine transform (DCT-II) diagonalises L, so with full data the solution is one
//! transform, a per-coefficient gain Γ = 1 / (1 + s Λ²) and one inverse transform; with missing
//! data Garcia's iteration ŷ ← IDCT(Γ · DCT(W (y − ŷ) + ŷ)) converges to the same minimiser.
//! The parameter s is given, or chosen by minimising the generalised cross-validation score
//! GCV(s) = (RSS / n) / (1 − Tr(H) / n)², Tr(H) = Σ Γ. One s serves both components, so u and
//! v are filtered alike and the strains built from them stay consistent.
//!
//! Only usable vectors get new values: smoothing never invents data in holes or masks.

use crate::error::{Error, Result};
use crate::field::{Status, VectorField};
use serde::Serialize;
use std::collections::VecDeque;
use std::fmt;

/// Convergence of the weighted iteration: relative change of ŷ between iterations.
const TOLERANCE: f64 = 1e-5;
const MAX_ITERATIONS: usize = 500;
/// Over-relaxation of the weighted iteration (Garcia's choice).
const RELAXATION: f64 = 1.75;

/// What smoothing did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SmoothReport {
    /// The smoothing parameter used.
    pub s: f64,
    /// Whether s was chosen by generalised cross-validation.
    pub automatic: bool,
    pub iterations: usize,
    /// Vectors that received smoothed values.
    pub smoothed: usize,
    /// Why nothing was done, when nothing was.
    pub skipped: Option<&'static str>,
}

impl fmt::Display for SmoothReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.skipped {
            Some(why) => write!(f, "smoothing skipped: {why}"),
            None => write!(
                f,
                "smoothing: s = {:.4e} ({}), {} vectors, {} iteration{}",
                self.s,
                if self.automatic { "GCV" } else { "given" },
                self.smoothed,
                self.iterations,
                if self.iterations == 1 { "" } else { "s" }
            ),
        }
    }
}

/// Smooths u and v of the usable vectors of `field` with parameter `s` (≥ 0), or with the s
/// that minimises GCV when `s` is `None`.
pub fn smoothn(field: &mut VectorField, s: Option<f64>) -> Result<SmoothReport> {
    if let Some(s) = s {
        if !(s.is_finite() && s >= 0.0) {
            return Err(Error::Settings(format!(
                "smoothing parameter {s} must be a number ≥ 0"
            )));
        }
    }
    let (nx, ny) = (field.grid.nx, field.grid.ny);
    let n = nx * ny;
    let weight: Vec<f64> = (0..n)
        .map(|k| {
            let usable = (field.status[k] == Status::Valid || field.interpolated[k])
                && field.u[k].is_finite()
                && field.v[k].is_finite();
            f64::from(u8::from(usable))
        })
        .collect();
    let usable = weight.iter().filter(|w| **w > 0.0).count();
    let skip = |why| SmoothReport {
        s: s.unwrap_or(f64::NAN),
        automatic: s.is_none(),
        iterations: 0,
        smoothed: 0,
        skipped: Some(why),
    };
    if usable == 0 {
        return Ok(skip("no usable vector"));
    }
    if nx < 2 && ny < 2 {
        return Ok(skip("a single vector has nothing to be smoothed against"));
    }
    let ys = [
        field.u.iter().map(|&x| f64::from(x)).collect::<Vec<f64>>(),
        field.v.iter().map(|&x| f64::from(x)).collect::<Vec<f64>>(),
    ];
    let smoother = Smoother::new(nx, ny);
    let (result, s_used, iterations) = if usable == n {
        smoother.full(&ys, s)
    } else {
        smoother.weighted(&ys, &weight, s)
    };
    for k in (0..n).filter(|&k| weight[k] > 0.0) {
        field.u[k] = result[0][k] as f32;
        field.v[k] = result[1][k] as f32;
    }
    Ok(SmoothReport {
        s: s_used,
        automatic: s.is_none(),
        iterations,
        smoothed: usable,
        skipped: None,
    })
}

struct Smoother {
    dct: Dct2d,
    /// Λ² per DCT coefficient.
    lambda2: Vec<f64>,
    /// Bounds of log10 s for the GCV search.
    log_s_range: (f64, f64),
}

type Pair = [Vec<f64>; 2];

impl Smoother {
    fn new(nx: usize, ny: usize) -> Self {
        let eig = |n: usize| -> Vec<f64> {
            (0..n)
                .map(|k| -2.0 + 2.0 * (std::f64::consts::PI * k as f64 / n as f64).cos())
                .collect()
        };
        let (lx, ly) = (eig(nx), eig(ny));
        let lambda2 = (0..nx * ny)
            .map(|k| (lx[k % nx] + ly[k / nx]).powi(2))
            .collect();
        let dims = usize::from(nx > 1) + usize::from(ny > 1);
        Smoother {
            dct: Dct2d::new(nx, ny),
            lambda2,
            log_s_range: (
                s_for_leverage(0.99, dims).log10(),
                s_for_leverage(1e-6, dims).log10(),
            ),
        }
    }

    fn gain(&self, s: f64) -> Vec<f64> {
        self.lambda2.iter().map(|l| 1.0 / (1.0 + s * l)).collect()
    }

    /// GCV denominator (1 − Tr(H)/n)².
    fn gcv_denominator(&self, gain: &[f64]) -> f64 {
        let n = gain.len() as f64;
        (1.0 - gain.iter().sum::<f64>() / n).powi(2)
    }

    /// All vectors usable: one transform, closed-form GCV on the coefficients (Parseval).
    fn full(&self, ys: &Pair, s: Option<f64>) -> (Pair, f64, usize) {
        let coef = [self.dct.forward(&ys[0]), self.dct.forward(&ys[1])];
        let n = self.lambda2.len() as f64;
        let s = s.unwrap_or_else(|| {
            self.minimise_gcv(|s| {
                let g = self.gain(s);
                let rss: f64 = coef
                    .iter()
                    .flat_map(|c| c.iter().zip(&g).map(|(c, g)| ((g - 1.0) * c).powi(2)))
                    .sum();
                rss / (2.0 * n) / self.gcv_denominator(&g)
            })
        });
        let g = self.gain(s);
        let out = coef.map(|c| {
            let filtered: Vec<f64> = c.iter().zip(&g).map(|(c, g)| c * g).collect();
            self.dct.inverse(&filtered)
        });
        (out, s, 1)
    }

    /// Missing data: Garcia's relaxed fixed-point iteration, s re-chosen by GCV at iterations
    /// 1, 2, 4, 8, … while automatic (it settles quickly and each choice costs many transforms).
    fn weighted(&self, ys: &Pair, w: &[f64], s_given: Option<f64>) -> (Pair, f64, usize) {
        let n_obs = w.iter().sum::<f64>();
        let mut yhat = ys
            .clone()
            .map(|y| nearest_fill(&y, w, self.dct.nx, self.dct.ny));
        let mut s = s_given.unwrap_or(1.0);
        let mut iterations = 0;
        while iterations < MAX_ITERATIONS {
            iterations += 1;
            let coef: [Vec<f64>; 2] = [0, 1].map(|c| {
                let z: Vec<f64> = (0..w.len())
                    .map(|k| w[k] * (ys[c][k] - yhat[c][k]) + yhat[c][k])
                    .collect();
                self.dct.forward(&z)
            });
            if s_given.is_none() && iterations.is_power_of_two() {
                s = self.minimise_gcv(|s| {
                    let g = self.gain(s);
                    let rss: f64 = (0..2)
                        .map(|c| {
                            let f: Vec<f64> = coef[c].iter().zip(&g).map(|(c, g)| c * g).collect();
                            let fit = self.dct.inverse(&f);
                            (0..w.len())
                                .map(|k| w[k] * (ys[c][k] - fit[k]).powi(2))
                                .sum::<f64>()
                        })
                        .sum();
                    rss / (2.0 * n_obs) / self.gcv_denominator(&g)
                });
            }
            let g = self.gain(s);
            let mut change = 0.0;
            let mut norm = 0.0;
            for c in 0..2 {
                let f: Vec<f64> = coef[c].iter().zip(&g).map(|(c, g)| c * g).collect();
                let fit = self.dct.inverse(&f);
                for (old, new) in yhat[c].iter_mut().zip(fit) {
                    let next = RELAXATION * new + (1.0 - RELAXATION) * *old;
                    change += (next - *old).powi(2);
                    norm += next * next;
                    *old = next;
                }
            }
            if change <= TOLERANCE * TOLERANCE * norm.max(f64::MIN_POSITIVE) {
                break;
            }
        }
        (yhat, s, iterations)
    }

    /// Minimises `score(s)` over log10 s: a coarse scan (GCV can have several minima) then a
    /// golden-section search in the best bracket.
    fn minimise_gcv(&self, score: impl Fn(f64) -> f64) -> f64 {
        let (lo, hi) = self.log_s_range;
        let f = |p: f64| {
            let v = score(10f64.powf(p));
            if v.is_finite() {
                v
            } else {
                f64::INFINITY
            }
        };
        const SCAN: usize = 25;
        let step = (hi - lo) / (SCAN - 1) as f64;
        let best = (0..SCAN)
            .map(|i| (i, f(lo + step * i as f64)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(0, |(i, _)| i);
        let (mut a, mut b) = (
            lo + step * best.saturating_sub(1) as f64,
            lo + step * (best + 1).min(SCAN - 1) as f64,
        );
        let ratio = (5f64.sqrt() - 1.0) / 2.0;
        let mut c = b - ratio * (b - a);
        let mut d = a + ratio * (b - a);
        let (mut fc, mut fd) = (f(c), f(d));
        while b - a > 1e-3 {
            if fc < fd {
                b = d;
                d = c;
                fd = fc;
                c = b - ratio * (b - a);
                fc = f(c);
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + ratio * (b - a);
                fd = f(d);
            }
        }
        10f64.powf(0.5 * (a + b))
    }
}

/// The s at which the leverage of a single point is `h` (Garcia 2010), in `dims` dimensions;
/// it maps the meaningful leverage range (1e-6, 0.99) to bounds for the GCV search.
fn s_for_leverage(h: f64, dims: usize) -> f64 {
    let hd = h.powf(2.0 / dims.max(1) as f64);
    (((1.0 + (1.0 + 8.0 * hd).sqrt()) / (4.0 * hd)).powi(2) - 1.0) / 16.0
}

/// Starting guess for the weighted iteration: each missing value takes the value of the
/// nearest usable vector (breadth-first over 4-neighbours).
fn nearest_fill(y: &[f64], w: &[f64], nx: usize, ny: usize) -> Vec<f64> {
    let mut out: Vec<f64> = y
        .iter()
        .zip(w)
        .map(|(y, w)| if *w > 0.0 { *y } else { f64::NAN })
        .collect();
    let mut queue: VecDeque<usize> = (0..y.len()).filter(|&k| w[k] > 0.0).collect();
    while let Some(k) = queue.pop_front() {
        let (ix, iy) = (k % nx, k / nx);
        let around = [
            (ix > 0).then(|| k - 1),
            (ix + 1 < nx).then(|| k + 1),
            (iy > 0).then(|| k - nx),
            (iy + 1 < ny).then(|| k + nx),
        ];
        for j in around.into_iter().flatten() {
            if out[j].is_nan() {
                out[j] = out[k];
                queue.push_back(j);
            }
        }
    }
    out
}

mod dct;
use dct::Dct2d;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Grid, GridSpec};

    /// Dense Gaussian elimination with partial pivoting, for the reference solutions.
    fn dense_solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
        let n = b.len();
        for c in 0..n {
            let p = (c..n)
                .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
                .unwrap();
            a.swap(c, p);
            b.swap(c, p);
            for r in c + 1..n {
                let f = a[r][c] / a[c][c];
                let pivot = a[c].clone();
                for (x, p) in a[r][c..].iter_mut().zip(&pivot[c..]) {
                    *x -= f * p;
                }
                b[r] -= f * b[c];
            }
        }
        let mut x = vec![0.0; n];
        for r in (0..n).rev() {
            let s: f64 = (r + 1..n).map(|k| a[r][k] * x[k]).sum();
            x[r] = (b[r] - s) / a[r][r];
        }
        x
    }

    /// (W + s L²) ŷ = W y with L the reflective-border 5-point Laplacian, built directly.
    fn reference(y: &[f64], w: &[f64], nx: usize, ny: usize, s: f64) -> Vec<f64> {
        let n = nx * ny;
        let mut l = vec![vec![0.0; n]; n];
        for (k, row) in l.iter_mut().enumerate() {
            let (ix, iy) = (k % nx, k / nx);
            for (ok, j) in [
                (ix > 0, k.wrapping_sub(1)),
                (ix + 1 < nx, k + 1),
                (iy > 0, k.wrapping_sub(nx)),
                (iy + 1 < ny, k + nx),
            ] {
                if ok {
                    row[j] += 1.0;
                    row[k] -= 1.0;
                }
            }
        }
        let a: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        let l2: f64 = (0..n).map(|m| l[i][m] * l[m][j]).sum();
                        s * l2 + if i == j { w[i] } else { 0.0 }
                    })
                    .collect()
            })
            .collect();
        dense_solve(a, y.iter().zip(w).map(|(y, w)| y * w).collect())
    }

    fn field(nx: usize, ny: usize) -> VectorField {
        let grid = Grid::new(&GridSpec::square(8, 8), 8 * nx, 8 * ny).unwrap();
        let mut f = VectorField::zeros(grid);
        for k in 0..f.len() {
            f.u[k] = (((k * 37 + 11) % 17) as f32 - 8.0) / 4.0;
            f.v[k] = ((k % 5) as f32) * 0.3 + (k / nx) as f32 * 0.1;
        }
        f
    }

    #[test]
    fn given_s_matches_the_penalised_least_squares_solution() {
        let (nx, ny, s) = (7, 5, 0.8);
        let mut f = field(nx, ny);
        let y: Vec<f64> = f.u.iter().map(|&x| f64::from(x)).collect();
        let want = reference(&y, &vec![1.0; nx * ny], nx, ny, s);
        let r = smoothn(&mut f, Some(s)).unwrap();
        assert_eq!((r.iterations, r.smoothed), (1, 35));
        for (a, b) in f.u.iter().zip(&want) {
            assert!((f64::from(*a) - b).abs() < 1e-5, "{a} vs {b}");
        }
    }

    #[test]
    fn missing_data_converges_to_the_weighted_solution_and_holes_stay() {
        let (nx, ny, s) = (6, 6, 2.0);
        let mut f = field(nx, ny);
        let holes = [3, 14, 15, 20, 35];
        for &k in &holes {
            f.status[k] = Status::Median;
            f.u[k] = 50.0;
        }
        let y: Vec<f64> = f.u.iter().map(|&x| f64::from(x)).collect();
        let w: Vec<f64> = (0..36)
            .map(|k| f64::from(u8::from(!holes.contains(&k))))
            .collect();
        let want = reference(&y, &w, nx, ny, s);
        let r = smoothn(&mut f, Some(s)).unwrap();
        assert!(r.iterations > 1 && r.iterations < MAX_ITERATIONS, "{r}");
        for (k, want) in want.iter().enumerate() {
            if holes.contains(&k) {
                assert_eq!(f.u[k], 50.0);
            } else {
                assert!(
                    (f64::from(f.u[k]) - want).abs() < 1e-3,
                    "{k}: {} vs {}",
                    f.u[k],
                    want
                );
            }
        }
    }

    #[test]
    fn automatic_s_reduces_noise_on_a_smooth_field() {
        let (nx, ny) = (40, 30);
        let mut f = field(nx, ny);
        let truth: Vec<f64> = (0..nx * ny)
            .map(|k| {
                let (x, y) = ((k % nx) as f64, (k / nx) as f64);
                (x / 9.0).sin() + 0.5 * (y / 7.0).cos()
            })
            .collect();
        // Deterministic pseudo-noise of σ ≈ 0.1.
        let mut state = 12345u64;
        for (k, t) in truth.iter().enumerate() {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let noise = ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.35;
            f.u[k] = (t + noise) as f32;
            f.v[k] = (0.5 * t - noise) as f32;
        }
        let rms = |f: &VectorField| {
            (f.u.iter()
                .zip(&truth)
                .map(|(a, b)| (f64::from(*a) - b).powi(2))
                .sum::<f64>()
                / truth.len() as f64)
                .sqrt()
        };
        let before = rms(&f);
        let r = smoothn(&mut f, None).unwrap();
        let after = rms(&f);
        assert!(r.automatic && r.s > 0.0);
        assert!(after < 0.5 * before, "rms {before} → {after} with {r}");
    }

    #[test]
    fn degenerate_fields_are_skipped_or_handled() {
        let mut one = field(1, 1);
        assert!(smoothn(&mut one, None).unwrap().skipped.is_some());
        let mut none = field(4, 4);
        none.status
            .iter_mut()
            .for_each(|s| *s = Status::NoCorrelation);
        let r = smoothn(&mut none, None).unwrap();
        assert!(r.to_string().contains("no usable vector"), "{r}");
        let mut line = field(9, 1);
        smoothn(&mut line, None).unwrap();
        assert!(line.u.iter().all(|u| u.is_finite()));
        assert!(smoothn(&mut line, Some(-1.0)).is_err());
    }
}
