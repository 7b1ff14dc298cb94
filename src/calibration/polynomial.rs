//! Two-dimensional polynomial maps of total degree 2–4, fitted by linear least squares.
//! Inputs are centred and scaled to about [−1, 1] first, so that a degree-4 fit on pixel
//! coordinates of a 50-Mpixel image stays well conditioned.

use crate::error::{Error, Result};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// (x, y) ↦ (Σ aₖ mₖ(u, v), Σ bₖ mₖ(u, v)) with u = (x − cx)·s, v = (y − cy)·s and the
/// monomials mₖ ordered by total degree: 1, u, v, u², uv, v², u³, …
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Polynomial {
    pub degree: u32,
    pub centre: [f64; 2],
    pub scale: f64,
    pub coeffs_x: Vec<f64>,
    pub coeffs_y: Vec<f64>,
}

/// Number of monomials of total degree ≤ `degree`.
pub fn n_terms(degree: u32) -> usize {
    ((degree + 1) * (degree + 2) / 2) as usize
}

fn monomials(degree: u32, u: f64, v: f64, out: &mut [f64]) {
    let mut k = 0;
    for d in 0..=degree as i32 {
        for j in 0..=d {
            out[k] = u.powi(d - j) * v.powi(j);
            k += 1;
        }
    }
}

impl Polynomial {
    /// The least-squares map from `src` to `dst`.
    pub fn fit(src: &[[f64; 2]], dst: &[[f64; 2]], degree: u32) -> Result<Self> {
        let m = n_terms(degree);
        if src.len() != dst.len() || src.len() < m {
            return Err(Error::Settings(format!(
                "a degree-{degree} polynomial needs at least {m} points, {} given",
                src.len()
            )));
        }
        let n = src.len() as f64;
        let cx = src.iter().map(|p| p[0]).sum::<f64>() / n;
        let cy = src.iter().map(|p| p[1]).sum::<f64>() / n;
        let half = src
            .iter()
            .map(|p| (p[0] - cx).abs().max((p[1] - cy).abs()))
            .fold(0.0, f64::max);
        if half <= 0.0 || !half.is_finite() {
            return Err(Error::Settings(
                "polynomial fit: the points do not span an area".into(),
            ));
        }
        let scale = 1.0 / half;
        let mut a = DMatrix::<f64>::zeros(src.len(), m);
        let mut row = vec![0.0; m];
        for (k, p) in src.iter().enumerate() {
            monomials(degree, (p[0] - cx) * scale, (p[1] - cy) * scale, &mut row);
            for c in 0..m {
                a[(k, c)] = row[c];
            }
        }
        let svd = a.svd(true, true);
        let smax = svd.singular_values.max();
        if svd.singular_values.min() <= 1e-10 * smax {
            return Err(Error::Settings(format!(
                "polynomial fit of degree {degree}: the points do not determine it (too few or \
                 on a line)"
            )));
        }
        let solve = |b: DVector<f64>| -> Result<Vec<f64>> {
            svd.solve(&b, 1e-14 * smax)
                .map(|x| x.iter().copied().collect())
                .map_err(|e| Error::Settings(format!("polynomial fit: {e}")))
        };
        let bx = DVector::from_iterator(dst.len(), dst.iter().map(|q| q[0]));
        let by = DVector::from_iterator(dst.len(), dst.iter().map(|q| q[1]));
        Ok(Polynomial {
            degree,
            centre: [cx, cy],
            scale,
            coeffs_x: solve(bx)?,
            coeffs_y: solve(by)?,
        })
    }

    #[inline]
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let u = (p[0] - self.centre[0]) * self.scale;
        let v = (p[1] - self.centre[1]) * self.scale;
        let mut m = [0.0; 15];
        monomials(self.degree, u, v, &mut m);
        let n = self.coeffs_x.len();
        let x = self.coeffs_x.iter().zip(&m[..n]).map(|(a, b)| a * b).sum();
        let y = self.coeffs_y.iter().zip(&m[..n]).map(|(a, b)| a * b).sum();
        [x, y]
    }

    /// Checks a loaded polynomial for consistency (degree and coefficient counts).
    pub fn validate(&self) -> std::result::Result<(), String> {
        if !(1..=4).contains(&self.degree) {
            return Err(format!("polynomial degree {} is not 1–4", self.degree));
        }
        let m = n_terms(self.degree);
        if self.coeffs_x.len() != m || self.coeffs_y.len() != m {
            return Err(format!(
                "a degree-{} polynomial has {m} coefficients per axis",
                self.degree
            ));
        }
        if !(self.scale.is_finite() && self.scale > 0.0) {
            return Err("polynomial scale must be a positive number".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_a_cubic_exactly() {
        let f = |p: [f64; 2]| {
            let (x, y) = (p[0], p[1]);
            [
                3.0 + 0.5 * x - 0.2 * y + 1e-3 * x * y + 2e-6 * x * x * x,
                -1.0 + 0.1 * x + 0.7 * y - 3e-4 * y * y + 1e-6 * x * y * y,
            ]
        };
        let src: Vec<[f64; 2]> = (0..8)
            .flat_map(|i| (0..7).map(move |j| [i as f64 * 90.0 + 5.0, j as f64 * 70.0 - 3.0]))
            .collect();
        let dst: Vec<[f64; 2]> = src.iter().map(|&p| f(p)).collect();
        let poly = Polynomial::fit(&src, &dst, 3).unwrap();
        for p in [[17.0, 33.0], [600.0, 400.0]] {
            let (a, b) = (poly.apply(p), f(p));
            assert!(
                (a[0] - b[0]).abs() < 1e-8 && (a[1] - b[1]).abs() < 1e-8,
                "{a:?} {b:?}"
            );
        }
        assert_eq!(n_terms(4), 15);
    }

    #[test]
    fn too_few_points_is_an_error() {
        let pts = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]];
        assert!(Polynomial::fit(&pts, &pts, 2).is_err());
    }
}
