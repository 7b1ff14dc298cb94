//! Maps between the image and the board plane: projective (homography), polynomial of degree
//! 2–4, projective followed by a polynomial correction, and the camera model. Each keeps both
//! directions, because rectification asks "which pixel sees this board point" and physical
//! units ask "which board point does this pixel see".

use super::camera::{CameraFit, Intrinsics, Pose};
use super::detection::Detection;
use super::homography::Homography;
use super::polynomial::{n_terms, Polynomial};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// How the image is mapped onto the board plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Projective transformation (8 parameters): exact for a distortion-free lens.
    Homography,
    /// Polynomial of total degree 2 in x and y.
    Poly2,
    /// Polynomial of total degree 3.
    Poly3,
    /// Polynomial of total degree 4.
    Poly4,
    /// Homography, then a degree-2 polynomial correction of what it leaves.
    HomographyPoly2,
    /// Homography, then a degree-3 polynomial correction.
    HomographyPoly3,
    /// Homography, then a degree-4 polynomial correction.
    HomographyPoly4,
    /// Pinhole camera with radial and tangential distortion (Zhang), valid over the whole image.
    Camera,
}

impl Method {
    /// Every method, in the order `best` tries them.
    pub const ALL: [Method; 8] = [
        Method::Homography,
        Method::Poly2,
        Method::Poly3,
        Method::Poly4,
        Method::HomographyPoly2,
        Method::HomographyPoly3,
        Method::HomographyPoly4,
        Method::Camera,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Method::Homography => "homography",
            Method::Poly2 => "poly2",
            Method::Poly3 => "poly3",
            Method::Poly4 => "poly4",
            Method::HomographyPoly2 => "homography-poly2",
            Method::HomographyPoly3 => "homography-poly3",
            Method::HomographyPoly4 => "homography-poly4",
            Method::Camera => "camera",
        }
    }

    fn degree(self) -> Option<u32> {
        match self {
            Method::Poly2 | Method::HomographyPoly2 => Some(2),
            Method::Poly3 | Method::HomographyPoly3 => Some(3),
            Method::Poly4 | Method::HomographyPoly4 => Some(4),
            Method::Homography | Method::Camera => None,
        }
    }

    /// Whether the map may be trusted outside the board (polynomials extrapolate badly).
    pub fn extrapolates(self) -> bool {
        matches!(self, Method::Homography | Method::Camera)
    }
}

/// The fitted coefficients of one method.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Model {
    Homography {
        image_to_world: Homography,
        world_to_image: Homography,
    },
    Polynomial {
        image_to_world: Polynomial,
        world_to_image: Polynomial,
    },
    /// image → plane by the homography, plane → world by the polynomial (and back).
    HomographyPolynomial {
        image_to_plane: Homography,
        plane_to_world: Polynomial,
        world_to_plane: Polynomial,
    },
    /// The board plane is the one seen in the calibration's first image, at `pose`.
    Camera { intrinsics: Intrinsics, pose: Pose },
}

impl Model {
    /// Fits `method` to the corners of one view. [`Method::Camera`] takes its parameters from
    /// `camera` (calibrated from all views; its first pose is this view's).
    pub fn fit(
        method: Method,
        det: &Detection,
        camera: Option<&CameraFit>,
        path: &Path,
    ) -> Result<Model> {
        let px = det.pixels();
        let world = det.world();
        let degenerate = |what: &str| Error::bad_image(path, format!("{}: {what}", method.name()));
        // A polynomial from `from` to `world` and its inverse, each fitted to the corners.
        let fit_both = |from: &[[f64; 2]], d: u32| -> Result<(Polynomial, Polynomial)> {
            let fit = |a: &[[f64; 2]], b: &[[f64; 2]]| {
                Polynomial::fit(a, b, d).map_err(|e| degenerate(&e.to_string()))
            };
            Ok((fit(from, &world)?, fit(&world, from)?))
        };
        match method {
            Method::Homography => {
                let h = Homography::fit(&px, &world)
                    .ok_or_else(|| degenerate("the corners do not determine a homography"))?;
                let inv = h
                    .inverse()
                    .ok_or_else(|| degenerate("the homography is singular"))?;
                Ok(Model::Homography {
                    image_to_world: h,
                    world_to_image: inv,
                })
            }
            Method::Poly2 | Method::Poly3 | Method::Poly4 => {
                let (fwd, inv) = fit_both(&px, method.degree().unwrap_or(2))?;
                Ok(Model::Polynomial {
                    image_to_world: fwd,
                    world_to_image: inv,
                })
            }
            Method::HomographyPoly2 | Method::HomographyPoly3 | Method::HomographyPoly4 => {
                let h = Homography::fit(&px, &world)
                    .ok_or_else(|| degenerate("the corners do not determine a homography"))?;
                let plane: Vec<[f64; 2]> = px.iter().map(|&p| h.apply(p)).collect();
                let (fwd, inv) = fit_both(&plane, method.degree().unwrap_or(2))?;
                Ok(Model::HomographyPolynomial {
                    image_to_plane: h,
                    plane_to_world: fwd,
                    world_to_plane: inv,
                })
            }
            Method::Camera => {
                let cam = camera.ok_or_else(|| degenerate("no camera model could be fitted"))?;
                Ok(Model::Camera {
                    intrinsics: cam.intrinsics,
                    pose: cam.poses[0],
                })
            }
        }
    }

    pub fn method(&self) -> Method {
        match self {
            Model::Homography { .. } => Method::Homography,
            Model::Polynomial { image_to_world, .. } => match image_to_world.degree {
                2 => Method::Poly2,
                3 => Method::Poly3,
                _ => Method::Poly4,
            },
            Model::HomographyPolynomial { plane_to_world, .. } => match plane_to_world.degree {
                2 => Method::HomographyPoly2,
                3 => Method::HomographyPoly3,
                _ => Method::HomographyPoly4,
            },
            Model::Camera { .. } => Method::Camera,
        }
    }

    /// The board point (mm) a pixel sees; `None` where the map has no answer (a camera ray
    /// that misses the plane, a pixel beyond the lens's valid radius).
    #[inline]
    pub fn to_world(&self, p: [f64; 2]) -> Option<[f64; 2]> {
        let w = match self {
            Model::Homography { image_to_world, .. } => image_to_world.apply(p),
            Model::Polynomial { image_to_world, .. } => image_to_world.apply(p),
            Model::HomographyPolynomial {
                image_to_plane,
                plane_to_world,
                ..
            } => plane_to_world.apply(image_to_plane.apply(p)),
            Model::Camera { intrinsics, pose } => intrinsics.back_project(pose, p)?,
        };
        (w[0].is_finite() && w[1].is_finite()).then_some(w)
    }

    /// The pixel that sees a board point (mm).
    #[inline]
    pub fn to_image(&self, w: [f64; 2]) -> [f64; 2] {
        match self {
            Model::Homography { world_to_image, .. } => world_to_image.apply(w),
            Model::Polynomial { world_to_image, .. } => world_to_image.apply(w),
            Model::HomographyPolynomial {
                image_to_plane,
                world_to_plane,
                ..
            } => {
                let q = world_to_plane.apply(w);
                // image_to_plane is invertible (checked when fitted and loaded).
                match image_to_plane.inverse() {
                    Some(inv) => inv.apply(q),
                    None => [f64::NAN; 2],
                }
            }
            Model::Camera { intrinsics, pose } => intrinsics.project(pose, w),
        }
    }

    /// A fast evaluator of [`Model::to_image`] (inverses and rotations computed once).
    pub fn image_mapper(&self) -> impl Fn([f64; 2]) -> [f64; 2] + Sync + '_ {
        let inv = match self {
            Model::HomographyPolynomial { image_to_plane, .. } => image_to_plane.inverse(),
            _ => None,
        };
        let rot = match self {
            Model::Camera { pose, .. } => Some(super::camera::rotation_matrix(pose.rotation)),
            _ => None,
        };
        move |w| match (self, &inv, &rot) {
            (Model::HomographyPolynomial { world_to_plane, .. }, Some(inv), _) => {
                inv.apply(world_to_plane.apply(w))
            }
            (
                Model::Camera {
                    intrinsics: k,
                    pose,
                },
                _,
                Some(r),
            ) => {
                let t = &pose.translation;
                let xc = r[(0, 0)] * w[0] + r[(0, 1)] * w[1] + t[0];
                let yc = r[(1, 0)] * w[0] + r[(1, 1)] * w[1] + t[1];
                let zc = r[(2, 0)] * w[0] + r[(2, 1)] * w[1] + t[2];
                let d = k.distort([xc / zc, yc / zc]);
                [k.fx * d[0] + k.cx, k.fy * d[1] + k.cy]
            }
            _ => self.to_image(w),
        }
    }

    /// Parameters per axis, for the degrees of freedom of the error estimate.
    fn parameters_per_axis(&self, camera_free: usize, views: usize) -> usize {
        match self {
            Model::Homography { .. } => 4,
            Model::Polynomial { image_to_world, .. } => n_terms(image_to_world.degree),
            Model::HomographyPolynomial { plane_to_world, .. } => {
                4 + n_terms(plane_to_world.degree)
            }
            Model::Camera { .. } => {
                let intrinsic = camera_free.saturating_sub(6 * views);
                (intrinsic.div_ceil(views.max(1)) + 6).div_ceil(2)
            }
        }
    }

    /// Checks a model read from a file.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let finite = |h: &Homography| h.0.iter().all(|x| x.is_finite());
        match self {
            Model::Homography {
                image_to_world,
                world_to_image,
            } => (finite(image_to_world) && finite(world_to_image))
                .then_some(())
                .ok_or_else(|| "homography coefficients must be finite".to_string()),
            Model::Polynomial {
                image_to_world,
                world_to_image,
            } => {
                image_to_world.validate()?;
                world_to_image.validate()
            }
            Model::HomographyPolynomial {
                image_to_plane,
                plane_to_world,
                world_to_plane,
            } => {
                if !finite(image_to_plane) || image_to_plane.inverse().is_none() {
                    return Err("the homography must be finite and invertible".into());
                }
                plane_to_world.validate()?;
                world_to_plane.validate()
            }
            Model::Camera { intrinsics, pose } => {
                intrinsics.validate()?;
                if pose
                    .rotation
                    .iter()
                    .chain(&pose.translation)
                    .any(|v| !v.is_finite())
                {
                    return Err("camera pose must be finite".into());
                }
                Ok(())
            }
        }
    }
}

/// Fit quality of a model on the corners it was fitted to. Errors per axis are 1.96·σ (the
/// half-width of 95 % of the residuals, as in TecPIV), σ with the model's degrees of freedom
/// removed: σ² = Σr² / (n − p).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitErrors {
    /// From board → image residuals, px.
    pub x_px: f64,
    pub y_px: f64,
    /// From image → board residuals, mm.
    pub x_mm: f64,
    pub y_mm: f64,
    /// Root-mean-square distance (no degrees-of-freedom correction), px.
    pub rms_px: f64,
    /// Largest distance, px.
    pub max_px: f64,
    pub points: usize,
}

impl FitErrors {
    /// The number `best` compares: the mean of the two pixel errors.
    pub fn score(&self) -> f64 {
        0.5 * (self.x_px + self.y_px)
    }
}

/// Board → image residuals (model minus detected), px, one per corner.
pub fn residuals_px(model: &Model, det: &Detection) -> Vec<[f64; 2]> {
    det.corners
        .iter()
        .map(|c| {
            let q = model.to_image(c.world);
            [q[0] - c.pixel[0], q[1] - c.pixel[1]]
        })
        .collect()
}

/// Errors of `model` on the corners of `det`. `camera_free` and `views` describe the camera
/// fit, for its degrees of freedom (ignored for the other models).
pub fn fit_errors(model: &Model, det: &Detection, camera_free: usize, views: usize) -> FitErrors {
    let n = det.corners.len();
    let p = model.parameters_per_axis(camera_free, views);
    let dof = n.saturating_sub(p);
    let rpx = residuals_px(model, det);
    let (mut sx, mut sy, mut sr, mut max) = (0.0, 0.0, 0.0, 0.0f64);
    for r in &rpx {
        sx += r[0] * r[0];
        sy += r[1] * r[1];
        let d2 = r[0] * r[0] + r[1] * r[1];
        sr += d2;
        max = max.max(d2.sqrt());
    }
    let (mut mx, mut my) = (0.0, 0.0);
    for c in &det.corners {
        match model.to_world(c.pixel) {
            Some(w) => {
                mx += (w[0] - c.world[0]).powi(2);
                my += (w[1] - c.world[1]).powi(2);
            }
            None => {
                mx = f64::INFINITY;
                my = f64::INFINITY;
            }
        }
    }
    let err = |s: f64| {
        if dof == 0 {
            f64::INFINITY
        } else {
            1.96 * (s / dof as f64).sqrt()
        }
    };
    FitErrors {
        x_px: err(sx),
        y_px: err(sy),
        x_mm: err(mx),
        y_mm: err(my),
        rms_px: (sr / n.max(1) as f64).sqrt(),
        max_px: max,
        points: n,
    }
}

/// Image scale at a board point, px per mm: the mean of the lengths of the image steps for
/// one mm along the board's x and y.
pub fn px_per_mm(model: &Model, at: [f64; 2]) -> f64 {
    let h = 0.05;
    let f = |w: [f64; 2]| model.to_image(w);
    let dx = {
        let (a, b) = (f([at[0] + h, at[1]]), f([at[0] - h, at[1]]));
        ((a[0] - b[0]).hypot(a[1] - b[1])) / (2.0 * h)
    };
    let dy = {
        let (a, b) = (f([at[0], at[1] + h]), f([at[0], at[1] - h]));
        ((a[0] - b[0]).hypot(a[1] - b[1])) / (2.0 * h)
    };
    0.5 * (dx + dy)
}
