//! Plane-to-plane projective maps: the normalised direct linear transform (Hartley), refined by
//! Levenberg–Marquardt on the geometric error in the destination plane.

use super::lm::{minimise, LmOptions};
use nalgebra::{DMatrix, Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

/// A 3×3 projective map, row-major, acting on (x, y, 1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Homography(pub [f64; 9]);

impl Homography {
    pub fn identity() -> Self {
        Homography([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])
    }

    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::from_row_slice(&self.0)
    }

    pub fn from_matrix(m: &Matrix3<f64>) -> Self {
        let s = if m[(2, 2)].abs() > 1e-300 {
            m[(2, 2)]
        } else {
            m.norm()
        };
        let mut h = [0.0; 9];
        for r in 0..3 {
            for c in 0..3 {
                h[r * 3 + c] = m[(r, c)] / s;
            }
        }
        Homography(h)
    }

    #[inline]
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let h = &self.0;
        let w = h[6] * p[0] + h[7] * p[1] + h[8];
        [
            (h[0] * p[0] + h[1] * p[1] + h[2]) / w,
            (h[3] * p[0] + h[4] * p[1] + h[5]) / w,
        ]
    }

    pub fn inverse(&self) -> Option<Self> {
        self.matrix()
            .try_inverse()
            .map(|m| Homography::from_matrix(&m))
    }

    /// The map taking `src[k]` to `dst[k]` (at least four points, not three on a line).
    pub fn fit(src: &[[f64; 2]], dst: &[[f64; 2]]) -> Option<Self> {
        if src.len() != dst.len() || src.len() < 4 {
            return None;
        }
        let ts = Normaliser::of(src)?;
        let td = Normaliser::of(dst)?;
        let s: Vec<[f64; 2]> = src.iter().map(|&p| ts.apply(p)).collect();
        let d: Vec<[f64; 2]> = dst.iter().map(|&p| td.apply(p)).collect();
        let hn = dlt(&s, &d)?;
        // Geometric refinement in the normalised frame, where all parameters are of order one.
        let res = |h: &[f64], out: &mut Vec<f64>| {
            out.clear();
            let hh = Homography([h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]]);
            for (a, b) in s.iter().zip(&d) {
                let q = hh.apply(*a);
                out.push(q[0] - b[0]);
                out.push(q[1] - b[1]);
            }
        };
        let mut free = [true; 9];
        // Fix the entry of largest magnitude: the scale of a homography is arbitrary.
        let big = (0..9)
            .max_by(|&a, &b| hn.0[a].abs().total_cmp(&hn.0[b].abs()))
            .unwrap_or(8);
        free[big] = false;
        let out = minimise(res, &hn.0, &free, LmOptions::default());
        let mut refined = [0.0; 9];
        refined.copy_from_slice(&out.params);
        let m = td.matrix().try_inverse()? * Matrix3::from_row_slice(&refined) * ts.matrix();
        let h = Homography::from_matrix(&m);
        h.0.iter().all(|x| x.is_finite()).then_some(h)
    }
}

/// Linear solution of the homography equations: the eigenvector of AᵀA with the smallest
/// eigenvalue (AᵀA is 9×9 whatever the number of points, so four points give a null vector).
fn dlt(src: &[[f64; 2]], dst: &[[f64; 2]]) -> Option<Homography> {
    let n = src.len();
    let mut a = DMatrix::<f64>::zeros(2 * n, 9);
    for (k, (p, q)) in src.iter().zip(dst).enumerate() {
        let (x, y, u, v) = (p[0], p[1], q[0], q[1]);
        let r0 = [-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u];
        let r1 = [0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v];
        for c in 0..9 {
            a[(2 * k, c)] = r0[c];
            a[(2 * k + 1, c)] = r1[c];
        }
    }
    let ata = a.transpose() * &a;
    let eig = SymmetricEigen::new(ata);
    let (mut kmin, mut vmin) = (0, f64::INFINITY);
    for k in 0..9 {
        if eig.eigenvalues[k] < vmin {
            vmin = eig.eigenvalues[k];
            kmin = k;
        }
    }
    // A second (near-)zero eigenvalue means the points do not fix the map (collinear points).
    let mut sorted: Vec<f64> = eig.eigenvalues.iter().copied().collect();
    sorted.sort_by(f64::total_cmp);
    if sorted[1] <= 1e-9 * sorted[8].max(f64::MIN_POSITIVE) {
        return None;
    }
    let v = eig.eigenvectors.column(kmin);
    let m = Matrix3::new(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]);
    Some(Homography::from_matrix(&m))
}

/// Hartley's normalisation: centroid to the origin, mean distance √2.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Normaliser {
    cx: f64,
    cy: f64,
    s: f64,
}

impl Normaliser {
    pub(crate) fn of(pts: &[[f64; 2]]) -> Option<Self> {
        let n = pts.len() as f64;
        let cx = pts.iter().map(|p| p[0]).sum::<f64>() / n;
        let cy = pts.iter().map(|p| p[1]).sum::<f64>() / n;
        let mean = pts
            .iter()
            .map(|p| ((p[0] - cx).powi(2) + (p[1] - cy).powi(2)).sqrt())
            .sum::<f64>()
            / n;
        (mean > 0.0 && mean.is_finite()).then(|| Normaliser {
            cx,
            cy,
            s: std::f64::consts::SQRT_2 / mean,
        })
    }

    pub(crate) fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        [(p[0] - self.cx) * self.s, (p[1] - self.cy) * self.s]
    }

    fn matrix(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.s,
            0.0,
            -self.s * self.cx,
            0.0,
            self.s,
            -self.s * self.cy,
            0.0,
            0.0,
            1.0,
        )
    }
}

/// Columns of a homography as vectors (Zhang's h1, h2, h3).
pub(crate) fn columns(h: &Homography) -> [Vector3<f64>; 3] {
    let m = h.matrix();
    [
        m.column(0).into_owned(),
        m.column(1).into_owned(),
        m.column(2).into_owned(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_map_from_exact_points() {
        let truth = Homography([1.2, 0.1, 30.0, -0.05, 0.9, 12.0, 1e-4, -2e-4, 1.0]);
        let src: Vec<[f64; 2]> = (0..6)
            .flat_map(|i| (0..5).map(move |j| [i as f64 * 40.0, j as f64 * 35.0]))
            .collect();
        let dst: Vec<[f64; 2]> = src.iter().map(|&p| truth.apply(p)).collect();
        let h = Homography::fit(&src, &dst).unwrap();
        for (a, b) in h.0.iter().zip(&truth.0) {
            assert!((a - b).abs() < 1e-9 * b.abs().max(1.0), "{h:?}");
        }
        let back = h.inverse().unwrap();
        let p = back.apply(truth.apply([17.0, 23.0]));
        assert!((p[0] - 17.0).abs() < 1e-9 && (p[1] - 23.0).abs() < 1e-9);
    }

    #[test]
    fn four_points_are_enough_and_collinear_points_are_refused() {
        let src = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let dst = [[10.0, 10.0], [20.0, 11.0], [21.0, 22.0], [9.0, 19.0]];
        let h = Homography::fit(&src, &dst).unwrap();
        for (s, d) in src.iter().zip(&dst) {
            let q = h.apply(*s);
            assert!((q[0] - d[0]).abs() < 1e-9 && (q[1] - d[1]).abs() < 1e-9);
        }
        let line: Vec<[f64; 2]> = (0..6).map(|k| [k as f64, 2.0 * k as f64]).collect();
        assert!(Homography::fit(&line, &line).is_none());
    }
}
