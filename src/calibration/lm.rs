//! Levenberg–Marquardt for the small dense least-squares problems of calibration (tens of
//! parameters, hundreds or thousands of residuals). The Jacobian is taken by central differences:
//! the models are cheap to evaluate and a numerical Jacobian cannot drift out of step with them.

use nalgebra::{DMatrix, DVector};

/// Stopping rules.
#[derive(Clone, Copy, Debug)]
pub struct LmOptions {
    pub max_iterations: usize,
    /// Stop when a step lowers the cost by less than this fraction.
    pub relative_tolerance: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            max_iterations: 200,
            relative_tolerance: 1e-12,
        }
    }
}

/// Where the minimisation ended.
#[derive(Clone, Debug)]
pub struct LmOutcome {
    pub params: Vec<f64>,
    /// Sum of squared residuals at `params`.
    pub cost: f64,
}

/// Minimises Σ r(p)² over the parameters whose `free` flag is set, starting from `start`.
/// `residuals(p, out)` fills `out` (always the same length).
pub fn minimise<F>(residuals: F, start: &[f64], free: &[bool], opts: LmOptions) -> LmOutcome
where
    F: Fn(&[f64], &mut Vec<f64>),
{
    assert_eq!(start.len(), free.len());
    let idx: Vec<usize> = (0..start.len()).filter(|&k| free[k]).collect();
    let mut p = start.to_vec();
    let mut r = Vec::new();
    residuals(&p, &mut r);
    let mut cost = sum_sq(&r);
    if idx.is_empty() || r.is_empty() || !cost.is_finite() {
        return LmOutcome { params: p, cost };
    }
    let m = r.len();
    let n = idx.len();
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let (mut rp, mut rm) = (Vec::new(), Vec::new());
    'outer: while iterations < opts.max_iterations {
        iterations += 1;
        let jac = jacobian_into(&residuals, &mut p, &idx, m, &mut rp, &mut rm);
        let rv = DVector::from_column_slice(&r);
        let jtj = jac.transpose() * &jac;
        let jtr = jac.transpose() * rv;
        loop {
            let mut a = jtj.clone();
            for d in 0..n {
                a[(d, d)] += lambda * jtj[(d, d)].max(1e-12);
            }
            let Some(chol) = a.cholesky() else {
                lambda *= 10.0;
                if lambda > 1e16 {
                    break 'outer;
                }
                continue;
            };
            let step = chol.solve(&(-&jtr));
            let mut trial = p.clone();
            for (col, &k) in idx.iter().enumerate() {
                trial[k] += step[col];
            }
            residuals(&trial, &mut rp);
            let trial_cost = sum_sq(&rp);
            if trial_cost.is_finite() && trial_cost < cost {
                let gain = (cost - trial_cost) / cost.max(f64::MIN_POSITIVE);
                p = trial;
                std::mem::swap(&mut r, &mut rp);
                cost = trial_cost;
                lambda = (lambda / 3.0).max(1e-15);
                if gain < opts.relative_tolerance || cost == 0.0 {
                    break 'outer;
                }
                break;
            }
            lambda *= 4.0;
            if lambda > 1e16 {
                break 'outer;
            }
        }
    }
    LmOutcome { params: p, cost }
}

/// The Jacobian of the residuals with respect to the free parameters, by central differences.
pub fn jacobian<F>(residuals: F, params: &[f64], free: &[bool]) -> DMatrix<f64>
where
    F: Fn(&[f64], &mut Vec<f64>),
{
    let idx: Vec<usize> = (0..params.len()).filter(|&k| free[k]).collect();
    let mut p = params.to_vec();
    let mut r = Vec::new();
    residuals(&p, &mut r);
    let (mut rp, mut rm) = (Vec::new(), Vec::new());
    jacobian_into(&residuals, &mut p, &idx, r.len(), &mut rp, &mut rm)
}

fn jacobian_into<F>(
    residuals: &F,
    p: &mut [f64],
    idx: &[usize],
    m: usize,
    rp: &mut Vec<f64>,
    rm: &mut Vec<f64>,
) -> DMatrix<f64>
where
    F: Fn(&[f64], &mut Vec<f64>),
{
    let mut jac = DMatrix::<f64>::zeros(m, idx.len());
    for (col, &k) in idx.iter().enumerate() {
        let h = 1e-6 * p[k].abs().max(1e-3);
        let orig = p[k];
        p[k] = orig + h;
        residuals(p, rp);
        p[k] = orig - h;
        residuals(p, rm);
        p[k] = orig;
        for row in 0..m {
            jac[(row, col)] = (rp[row] - rm[row]) / (2.0 * h);
        }
    }
    jac
}

fn sum_sq(r: &[f64]) -> f64 {
    r.iter().map(|x| x * x).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_an_exponential_decay() {
        // y = 3 exp(-0.7 t) + 0.5, exact data: the minimum is the truth.
        let t: Vec<f64> = (0..30).map(|k| k as f64 * 0.2).collect();
        let y: Vec<f64> = t.iter().map(|t| 3.0 * (-0.7 * t).exp() + 0.5).collect();
        let res = |p: &[f64], out: &mut Vec<f64>| {
            out.clear();
            out.extend(
                t.iter()
                    .zip(&y)
                    .map(|(t, y)| p[0] * (-p[1] * t).exp() + p[2] - y),
            );
        };
        let out = minimise(res, &[1.0, 0.1, 0.0], &[true; 3], LmOptions::default());
        assert!((out.params[0] - 3.0).abs() < 1e-7, "{:?}", out.params);
        assert!((out.params[1] - 0.7).abs() < 1e-7);
        assert!((out.params[2] - 0.5).abs() < 1e-7);
    }

    #[test]
    fn keeps_fixed_parameters() {
        let res = |p: &[f64], out: &mut Vec<f64>| {
            out.clear();
            out.push(p[0] - 2.0);
            out.push(p[1] - 5.0);
        };
        let out = minimise(res, &[0.0, 1.0], &[true, false], LmOptions::default());
        assert!((out.params[0] - 2.0).abs() < 1e-9);
        assert_eq!(out.params[1], 1.0);
    }
}
