//! Pinhole camera with Brown–Conrady distortion, calibrated from views of a planar board by
//! Zhang's method (closed-form start from the views' homographies) and Levenberg–Marquardt on
//! the reprojection error. Also the pose of a board seen by a known camera (PnP) and the
//! back-projection of pixels onto the board plane, which rectification and physical units use.
//!
//! Projection of a board point (X, Y, 0): camera point Xc = R·X + t, x = Xc/Zc, y = Yc/Zc,
//! r² = x² + y², x_d = x(1 + k1r² + k2r⁴ + k3r⁶) + 2p1xy + p2(r² + 2x²),
//! y_d = y(1 + …) + p1(r² + 2y²) + 2p2xy, pixel = (fx·x_d + cx, fy·y_d + cy); pixel centres at
//! integer coordinates (Bouguet's and OpenCV's convention, and tecpiv's).

use super::homography::{columns, Homography};
use super::lm::{jacobian, minimise, LmOptions};
use nalgebra::{DMatrix, Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

/// Focal lengths and principal point in pixels; distortion coefficients (OpenCV order).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub k1: f64,
    pub k2: f64,
    #[serde(default)]
    pub k3: f64,
    #[serde(default)]
    pub p1: f64,
    #[serde(default)]
    pub p2: f64,
}

/// Board-to-camera transform: rotation as a Rodrigues vector (radians), translation in board
/// units (mm).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub rotation: [f64; 3],
    pub translation: [f64; 3],
}

/// One view of the board: board coordinates (mm) and the pixels where they were seen.
#[derive(Clone, Copy, Debug)]
pub struct View<'a> {
    pub world: &'a [[f64; 2]],
    pub pixels: &'a [[f64; 2]],
}

/// Which parameters the refinement may move.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct CameraOptions {
    /// Radial terms k1…k_n, n = 0–3.
    pub radial_terms: u8,
    /// Tangential terms p1, p2.
    pub tangential: bool,
    /// Keep the principal point at the image centre (forced for a single view, where the data
    /// cannot fix it).
    pub fix_principal_point: bool,
}

impl Default for CameraOptions {
    fn default() -> Self {
        CameraOptions {
            radial_terms: 2,
            tangential: true,
            fix_principal_point: false,
        }
    }
}

/// A calibrated camera and the poses of its views.
#[derive(Clone, Debug)]
pub struct CameraFit {
    pub intrinsics: Intrinsics,
    pub poses: Vec<Pose>,
    /// Root-mean-square reprojection error over all corners, px.
    pub rms_px: f64,
    /// The same per view.
    pub view_rms_px: Vec<f64>,
    /// One-sigma standard errors of fx, fy, cx, cy from the Jacobian at the solution (zero for
    /// a fixed parameter); large values say the views do not determine the camera.
    pub std_error: [f64; 4],
    /// Parameters that were free in the refinement.
    pub free_parameters: usize,
}

impl Intrinsics {
    /// Applies lens distortion to normalised coordinates.
    #[inline]
    pub fn distort(&self, p: [f64; 2]) -> [f64; 2] {
        let (x, y) = (p[0], p[1]);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        [
            x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
        ]
    }

    /// Inverts [`Intrinsics::distort`] by Newton's method; `None` beyond the radius where the
    /// distortion stops being one-to-one.
    pub fn undistort(&self, d: [f64; 2]) -> Option<[f64; 2]> {
        let (mut x, mut y) = (d[0], d[1]);
        for _ in 0..50 {
            let r2 = x * x + y * y;
            let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
            let dr = self.k1 + r2 * (2.0 * self.k2 + 3.0 * self.k3 * r2);
            let q = self.distort([x, y]);
            let (fx, fy) = (q[0] - d[0], q[1] - d[1]);
            let a = radial + 2.0 * x * x * dr + 2.0 * self.p1 * y + 6.0 * self.p2 * x;
            let b = 2.0 * x * y * dr + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
            let c = 2.0 * x * y * dr + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
            let e = radial + 2.0 * y * y * dr + 6.0 * self.p1 * y + 2.0 * self.p2 * x;
            let det = a * e - b * c;
            if det.is_nan() || det <= 0.0 {
                return None;
            }
            let dx = (e * fx - b * fy) / det;
            let dy = (a * fy - c * fx) / det;
            x -= dx;
            y -= dy;
            if dx.abs() + dy.abs() < 1e-14 * (1.0 + x.abs() + y.abs()) {
                break;
            }
        }
        let q = self.distort([x, y]);
        let err = (q[0] - d[0]).abs() + (q[1] - d[1]).abs();
        (err < 1e-9 && x.is_finite() && y.is_finite()).then_some([x, y])
    }

    /// Board point (mm, on z = 0) to pixel.
    #[inline]
    pub fn project(&self, pose: &Pose, w: [f64; 2]) -> [f64; 2] {
        let r = rotation_matrix(pose.rotation);
        self.project_with(&r, &pose.translation, w)
    }

    #[inline]
    fn project_with(&self, r: &Matrix3<f64>, t: &[f64; 3], w: [f64; 2]) -> [f64; 2] {
        let xc = r[(0, 0)] * w[0] + r[(0, 1)] * w[1] + t[0];
        let yc = r[(1, 0)] * w[0] + r[(1, 1)] * w[1] + t[1];
        let zc = r[(2, 0)] * w[0] + r[(2, 1)] * w[1] + t[2];
        let d = self.distort([xc / zc, yc / zc]);
        [self.fx * d[0] + self.cx, self.fy * d[1] + self.cy]
    }

    /// Pixel to the board point it sees (z = 0), `None` if the ray misses the plane in front
    /// of the camera or the pixel lies beyond the distortion's valid radius.
    pub fn back_project(&self, pose: &Pose, pixel: [f64; 2]) -> Option<[f64; 2]> {
        let n = self.undistort([
            (pixel[0] - self.cx) / self.fx,
            (pixel[1] - self.cy) / self.fy,
        ])?;
        let r = rotation_matrix(pose.rotation);
        let t = Vector3::from(pose.translation);
        let centre = -(r.transpose() * t);
        let dir = r.transpose() * Vector3::new(n[0], n[1], 1.0);
        if dir[2].abs() < 1e-15 {
            return None;
        }
        let s = -centre[2] / dir[2];
        (s > 0.0).then(|| [centre[0] + s * dir[0], centre[1] + s * dir[1]])
    }

    /// Checks a loaded camera for usable values.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let all = [
            self.fx, self.fy, self.cx, self.cy, self.k1, self.k2, self.k3, self.p1, self.p2,
        ];
        if all.iter().any(|v| !v.is_finite()) {
            return Err("camera parameters must be finite numbers".into());
        }
        if self.fx <= 0.0 || self.fy <= 0.0 {
            return Err("focal lengths fx, fy must be positive".into());
        }
        Ok(())
    }
}

/// Rodrigues vector to rotation matrix.
pub fn rotation_matrix(r: [f64; 3]) -> Matrix3<f64> {
    let theta = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    let k = Matrix3::new(0.0, -r[2], r[1], r[2], 0.0, -r[0], -r[1], r[0], 0.0);
    if theta < 1e-12 {
        return Matrix3::identity() + k;
    }
    let a = theta.sin() / theta;
    let b = (1.0 - theta.cos()) / (theta * theta);
    Matrix3::identity() + k * a + k * k * b
}

/// Rotation matrix to Rodrigues vector (through the quaternion, stable near 0 and π).
pub fn rotation_vector(m: &Matrix3<f64>) -> [f64; 3] {
    let q = nalgebra::UnitQuaternion::from_matrix(m);
    let v = q.scaled_axis();
    [v[0], v[1], v[2]]
}

/// The intrinsics implied by the homographies of the views (Zhang 2000, §3.1), trying weaker
/// assumptions first: free principal point (≥ 3 views), zero skew (≥ 2), principal point at the
/// image centre, square pixels. The first that gives a real camera is kept; a fronto-parallel
/// board gives none, and a typical lens is assumed.
fn zhang_start(hs: &[Homography], width: usize, height: usize, fix_pp: bool) -> Option<Intrinsics> {
    // Work in pixels scaled to about ±1 around the image centre, for conditioning.
    let (c0x, c0y) = ((width as f64 - 1.0) / 2.0, (height as f64 - 1.0) / 2.0);
    let s = 2.0 / (width + height) as f64;
    let n = Matrix3::new(s, 0.0, -s * c0x, 0.0, s, -s * c0y, 0.0, 0.0, 1.0);
    let hn: Vec<[Vector3<f64>; 3]> = hs
        .iter()
        .map(|h| columns(&Homography::from_matrix(&(n * h.matrix()))))
        .collect();
    let v = |a: &Vector3<f64>, b: &Vector3<f64>| {
        [
            a[0] * b[0],
            a[0] * b[1] + a[1] * b[0],
            a[1] * b[1],
            a[2] * b[0] + a[0] * b[2],
            a[2] * b[1] + a[1] * b[2],
            a[2] * b[2],
        ]
    };
    let mut base: Vec<[f64; 6]> = Vec::new();
    for h in &hn {
        base.push(v(&h[0], &h[1]));
        let (a, b) = (v(&h[0], &h[0]), v(&h[1], &h[1]));
        base.push(std::array::from_fn(|k| a[k] - b[k]));
    }
    let skew = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
    let centre = [
        [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
    ];
    let square = [1.0, 0.0, -1.0, 0.0, 0.0, 0.0];
    let mut attempts: Vec<Vec<[f64; 6]>> = Vec::new();
    if !fix_pp {
        if hs.len() >= 3 {
            attempts.push(vec![]);
        }
        if hs.len() >= 2 {
            attempts.push(vec![skew]);
        }
    }
    attempts.push(vec![skew, centre[0], centre[1]]);
    attempts.push(vec![skew, centre[0], centre[1], square]);
    for extra in attempts {
        let rows: Vec<[f64; 6]> = base.iter().chain(extra.iter()).copied().collect();
        // Extra constraints weigh like the data rows.
        let weight = base
            .iter()
            .map(|r| r.iter().map(|x| x * x).sum::<f64>())
            .sum::<f64>()
            .sqrt()
            .max(1e-12);
        let mut a = DMatrix::<f64>::zeros(rows.len(), 6);
        for (i, r) in rows.iter().enumerate() {
            let w = if i >= base.len() { weight } else { 1.0 };
            for c in 0..6 {
                a[(i, c)] = r[c] * w;
            }
        }
        let eig = SymmetricEigen::new(a.transpose() * &a);
        let kmin = (0..6)
            .min_by(|&p, &q| eig.eigenvalues[p].total_cmp(&eig.eigenvalues[q]))
            .unwrap_or(0);
        let b = eig.eigenvectors.column(kmin);
        if let Some(k) = intrinsics_from_b(&[b[0], b[1], b[2], b[3], b[4], b[5]]) {
            // Back from normalised to real pixels.
            let start = Intrinsics {
                fx: k.0 / s,
                fy: k.1 / s,
                cx: k.2 / s + c0x,
                cy: k.3 / s + c0y,
                k1: 0.0,
                k2: 0.0,
                k3: 0.0,
                p1: 0.0,
                p2: 0.0,
            };
            let plausible = start.fx > 0.0
                && start.fy > 0.0
                && (start.fx / start.fy - 1.0).abs() < 0.5
                && start.cx > -0.5 * width as f64
                && start.cx < 1.5 * width as f64
                && start.cy > -0.5 * height as f64
                && start.cy < 1.5 * height as f64;
            if plausible {
                return Some(start);
            }
        }
    }
    // A board facing the camera squarely fixes no focal length (only focal length over
    // distance matters then): start from a typical lens, f = the larger image side, and let the
    // refinement move along that valley; the standard error of fx says how little it is fixed.
    let f = width.max(height) as f64;
    Some(Intrinsics {
        fx: f,
        fy: f,
        cx: (width as f64 - 1.0) / 2.0,
        cy: (height as f64 - 1.0) / 2.0,
        k1: 0.0,
        k2: 0.0,
        k3: 0.0,
        p1: 0.0,
        p2: 0.0,
    })
}

/// Zhang's closed form: (fx, fy, cx, cy) from B = K⁻ᵀK⁻¹ (skew dropped).
fn intrinsics_from_b(b: &[f64; 6]) -> Option<(f64, f64, f64, f64)> {
    let sign = if b[0] < 0.0 { -1.0 } else { 1.0 };
    let [b11, b12, b22, b13, b23, b33] = b.map(|x| x * sign);
    let den = b11 * b22 - b12 * b12;
    if den <= 0.0 || b11 <= 0.0 {
        return None;
    }
    let v0 = (b12 * b13 - b11 * b23) / den;
    let lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    if lambda / b11 <= 0.0 {
        return None;
    }
    let alpha = (lambda / b11).sqrt();
    let beta = (lambda * b11 / den).sqrt();
    let gamma = -b12 * alpha * alpha * beta / lambda;
    let u0 = gamma * v0 / beta - b13 * alpha * alpha / lambda;
    [alpha, beta, u0, v0]
        .iter()
        .all(|x| x.is_finite())
        .then_some((alpha, beta, u0, v0))
}

/// The pose of a board whose homography (board mm → pixels) is `h`, for a distortion-free
/// camera with matrix K (Zhang §3.1).
fn pose_from_homography(k: &Intrinsics, h: &Homography) -> Option<Pose> {
    let kmat = Matrix3::new(k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0);
    let kinv = kmat.try_inverse()?;
    let [h1, h2, h3] = columns(h);
    let (a1, a2, a3) = (kinv * h1, kinv * h2, kinv * h3);
    let mut lambda = 1.0 / a1.norm();
    if (lambda * a3)[2] < 0.0 {
        lambda = -lambda;
    }
    let r1 = a1 * lambda;
    let r2 = a2 * lambda;
    let r3 = r1.cross(&r2);
    let approx = Matrix3::from_columns(&[r1, r2, r3]);
    let svd = approx.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut r = u * vt;
    if r.determinant() < 0.0 {
        r = -r;
    }
    let t = a3 * lambda;
    Some(Pose {
        rotation: rotation_vector(&r),
        translation: [t[0], t[1], t[2]],
    })
}

const N_INTRINSIC: usize = 9;

fn unpack(p: &[f64]) -> Intrinsics {
    Intrinsics {
        fx: p[0],
        fy: p[1],
        cx: p[2],
        cy: p[3],
        k1: p[4],
        k2: p[5],
        k3: p[6],
        p1: p[7],
        p2: p[8],
    }
}

fn pack(k: &Intrinsics) -> [f64; N_INTRINSIC] {
    [k.fx, k.fy, k.cx, k.cy, k.k1, k.k2, k.k3, k.p1, k.p2]
}

/// Reprojection residuals of all views for the packed parameter vector.
fn reprojection(views: &[View], p: &[f64], out: &mut Vec<f64>) {
    out.clear();
    let k = unpack(p);
    for (v, view) in views.iter().enumerate() {
        let o = N_INTRINSIC + 6 * v;
        let r = rotation_matrix([p[o], p[o + 1], p[o + 2]]);
        let t = [p[o + 3], p[o + 4], p[o + 5]];
        for (w, px) in view.world.iter().zip(view.pixels) {
            let q = k.project_with(&r, &t, *w);
            out.push(q[0] - px[0]);
            out.push(q[1] - px[1]);
        }
    }
}

/// Calibrates a camera from one or more views of a planar board.
///
/// A single view cannot fix the principal point, so it is held at the image centre; two views
/// fix it only weakly (see [`CameraFit::std_error`]). Returns `None` when the views are
/// degenerate (fewer than six points in a view, collinear points, no real camera fits).
pub fn calibrate(
    views: &[View],
    width: usize,
    height: usize,
    opts: CameraOptions,
) -> Option<CameraFit> {
    if views.is_empty() || views.iter().any(|v| v.world.len() < 6) {
        return None;
    }
    let hs: Vec<Homography> = views
        .iter()
        .map(|v| Homography::fit(v.world, v.pixels))
        .collect::<Option<_>>()?;
    let fix_pp = opts.fix_principal_point || views.len() == 1;
    let start = zhang_start(&hs, width, height, fix_pp)?;
    let mut params: Vec<f64> = pack(&start).to_vec();
    for h in &hs {
        let pose = pose_from_homography(&start, h)?;
        params.extend_from_slice(&pose.rotation);
        params.extend_from_slice(&pose.translation);
    }
    let mut free = vec![true; params.len()];
    free[2] = !fix_pp;
    free[3] = !fix_pp;
    free[4] = opts.radial_terms >= 1;
    free[5] = opts.radial_terms >= 2;
    free[6] = opts.radial_terms >= 3;
    free[7] = opts.tangential;
    free[8] = opts.tangential;
    let res = |p: &[f64], out: &mut Vec<f64>| reprojection(views, p, out);
    // Poses first with the distortion-free start, then everything.
    let mut pose_only = free.clone();
    pose_only[..N_INTRINSIC].iter_mut().for_each(|f| *f = false);
    let stage = minimise(res, &params, &pose_only, LmOptions::default());
    let out = minimise(res, &stage.params, &free, LmOptions::default());
    let p = out.params;
    let k = unpack(&p);
    if k.validate().is_err() {
        return None;
    }
    let poses: Vec<Pose> = (0..views.len())
        .map(|v| {
            let o = N_INTRINSIC + 6 * v;
            Pose {
                rotation: [p[o], p[o + 1], p[o + 2]],
                translation: [p[o + 3], p[o + 4], p[o + 5]],
            }
        })
        .collect();
    let mut r = Vec::new();
    reprojection(views, &p, &mut r);
    let total: usize = views.iter().map(|v| v.world.len()).sum();
    let rms_px = (r.iter().map(|x| x * x).sum::<f64>() / total as f64).sqrt();
    let mut view_rms_px = Vec::new();
    let mut at = 0;
    for v in views {
        let n = v.world.len();
        let s: f64 = r[at..at + 2 * n].iter().map(|x| x * x).sum();
        view_rms_px.push((s / n as f64).sqrt());
        at += 2 * n;
    }
    let free_parameters = free.iter().filter(|f| **f).count();
    let std_error = standard_errors(&res, &p, &free, out.cost, r.len());
    Some(CameraFit {
        intrinsics: k,
        poses,
        rms_px,
        view_rms_px,
        std_error,
        free_parameters,
    })
}

/// One-sigma errors of fx, fy, cx, cy: σ²(JᵀJ)⁻¹ with σ² the residual variance.
fn standard_errors<F>(res: &F, p: &[f64], free: &[bool], cost: f64, m: usize) -> [f64; 4]
where
    F: Fn(&[f64], &mut Vec<f64>),
{
    let n = free.iter().filter(|f| **f).count();
    if m <= n {
        return [f64::INFINITY; 4];
    }
    let j = jacobian(res, p, free);
    let sigma2 = cost / (m - n) as f64;
    let Some(cov) = (j.transpose() * &j).try_inverse() else {
        return [f64::INFINITY; 4];
    };
    let mut out = [0.0; 4];
    let mut col = 0;
    for (k, slot) in out.iter_mut().enumerate() {
        if free[k] {
            *slot = (cov[(col, col)] * sigma2).max(0.0).sqrt();
        }
        if free[k] {
            col += 1;
        }
    }
    out
}

/// The pose of a board seen by a camera of known intrinsics (perspective-n-point): the
/// homography of the undistorted corners gives a start, Levenberg–Marquardt refines the
/// reprojection error. `None` for fewer than four points or a degenerate view.
pub fn estimate_pose(k: &Intrinsics, view: View) -> Option<Pose> {
    if view.world.len() < 4 {
        return None;
    }
    let normalised: Vec<[f64; 2]> = view
        .pixels
        .iter()
        .map(|p| k.undistort([(p[0] - k.cx) / k.fx, (p[1] - k.cy) / k.fy]))
        .collect::<Option<_>>()?;
    let h = Homography::fit(view.world, &normalised)?;
    let unit = Intrinsics {
        fx: 1.0,
        fy: 1.0,
        cx: 0.0,
        cy: 0.0,
        k1: 0.0,
        k2: 0.0,
        k3: 0.0,
        p1: 0.0,
        p2: 0.0,
    };
    let start = pose_from_homography(&unit, &h)?;
    let mut params = pack(k).to_vec();
    params.extend_from_slice(&start.rotation);
    params.extend_from_slice(&start.translation);
    let mut free = vec![false; params.len()];
    free[N_INTRINSIC..].iter_mut().for_each(|f| *f = true);
    let views = [view];
    let res = |p: &[f64], out: &mut Vec<f64>| reprojection(&views, p, out);
    let out = minimise(res, &params, &free, LmOptions::default());
    let p = &out.params[N_INTRINSIC..];
    Some(Pose {
        rotation: [p[0], p[1], p[2]],
        translation: [p[3], p[4], p[5]],
    })
}

/// Root-mean-square distance between projected board points and their pixels.
pub fn reprojection_rms(k: &Intrinsics, pose: &Pose, view: View) -> f64 {
    let s: f64 = view
        .world
        .iter()
        .zip(view.pixels)
        .map(|(w, p)| {
            let q = k.project(pose, *w);
            (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)
        })
        .sum();
    (s / view.world.len().max(1) as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Intrinsics {
        Intrinsics {
            fx: 800.0,
            fy: 790.0,
            cx: 330.0,
            cy: 245.0,
            k1: -0.25,
            k2: 0.08,
            k3: 0.0,
            p1: 1e-3,
            p2: -5e-4,
        }
    }

    fn board() -> Vec<[f64; 2]> {
        (0..9)
            .flat_map(|i| (0..6).map(move |j| [i as f64 * 25.0, j as f64 * 25.0]))
            .collect()
    }

    #[test]
    fn undistort_inverts_distort() {
        let k = camera();
        for p in [[0.1, -0.2], [0.3, 0.25], [-0.4, 0.05]] {
            let q = k.undistort(k.distort(p)).unwrap();
            assert!((q[0] - p[0]).abs() < 1e-12 && (q[1] - p[1]).abs() < 1e-12);
        }
    }

    #[test]
    fn rodrigues_round_trip() {
        for r in [[0.1, -0.2, 0.3], [3.0, 0.1, -0.1], [0.0, 0.0, 1e-9]] {
            let back = rotation_vector(&rotation_matrix(r));
            for k in 0..3 {
                assert!((back[k] - r[k]).abs() < 1e-9, "{r:?} {back:?}");
            }
        }
    }

    #[test]
    fn calibrates_exact_synthetic_views() {
        let k = camera();
        let w = board();
        let poses = [
            Pose {
                rotation: [0.3, -0.2, 0.05],
                translation: [-100.0, -60.0, 450.0],
            },
            Pose {
                rotation: [-0.25, 0.35, -0.1],
                translation: [-90.0, -70.0, 500.0],
            },
            Pose {
                rotation: [0.1, 0.4, 0.2],
                translation: [-120.0, -50.0, 420.0],
            },
        ];
        let pix: Vec<Vec<[f64; 2]>> = poses
            .iter()
            .map(|p| w.iter().map(|&x| k.project(p, x)).collect())
            .collect();
        let views: Vec<View> = pix
            .iter()
            .map(|p| View {
                world: &w,
                pixels: p,
            })
            .collect();
        let fit = calibrate(&views, 640, 480, CameraOptions::default()).unwrap();
        let f = fit.intrinsics;
        assert!(fit.rms_px < 1e-6, "rms {}", fit.rms_px);
        assert!(
            (f.fx - k.fx).abs() < 1e-3 && (f.fy - k.fy).abs() < 1e-3,
            "{f:?}"
        );
        assert!(
            (f.cx - k.cx).abs() < 1e-3 && (f.cy - k.cy).abs() < 1e-3,
            "{f:?}"
        );
        assert!(
            (f.k1 - k.k1).abs() < 1e-6 && (f.p2 - k.p2).abs() < 1e-7,
            "{f:?}"
        );
        // PnP with the true camera recovers each pose.
        let pose = estimate_pose(&k, views[1]).unwrap();
        for i in 0..3 {
            assert!((pose.rotation[i] - poses[1].rotation[i]).abs() < 1e-8);
            assert!((pose.translation[i] - poses[1].translation[i]).abs() < 1e-6);
        }
        // Back-projection inverts projection.
        let q = k
            .back_project(&poses[0], k.project(&poses[0], [40.0, 70.0]))
            .unwrap();
        assert!((q[0] - 40.0).abs() < 1e-8 && (q[1] - 70.0).abs() < 1e-8);
    }

    #[test]
    fn a_board_facing_the_camera_still_gives_a_usable_model() {
        // Fronto-parallel: the focal length is not determined, the image of the plane is.
        let k = Intrinsics {
            cx: 319.5,
            cy: 239.5,
            p1: 0.0,
            p2: 0.0,
            ..camera()
        };
        let w = board();
        let pose = Pose {
            rotation: [0.0, 0.0, 0.02],
            translation: [-100.0, -60.0, 450.0],
        };
        let pix: Vec<[f64; 2]> = w.iter().map(|&x| k.project(&pose, x)).collect();
        let view = View {
            world: &w,
            pixels: &pix,
        };
        let opts = CameraOptions {
            tangential: false,
            ..CameraOptions::default()
        };
        let fit = calibrate(&[view], 640, 480, opts).unwrap();
        assert!(fit.rms_px < 0.01, "rms {}", fit.rms_px);
        // The fitted model maps the plane like the true one, also between the corners.
        let p = [37.0, 81.0];
        let (a, b) = (
            fit.intrinsics.project(&fit.poses[0], p),
            k.project(&pose, p),
        );
        assert!((a[0] - b[0]).hypot(a[1] - b[1]) < 0.02, "{a:?} {b:?}");
    }
}
