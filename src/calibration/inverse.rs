//! The exact inverse of a model's image → board map, and its Jacobian.
//!
//! [`Model::to_image`] is a second fit for the polynomial maps (board → image fitted on its
//! own), so going back through it does not return the pixel that [`Model::to_world`] came
//! from. Work that converts a displacement to mm and back (a series accumulated in pixels)
//! needs the round trip to close: [`Model::to_image_exact`] solves to_world(p) = w by Newton's
//! iteration, started from `to_image`.

use super::models::Model;

/// Newton's iteration stops once a step is shorter than this, px: far below any PIV error
/// (≈ 0.01 px), far above the rounding of one map evaluation (≈ 1e-13 px on a 50-Mpixel
/// image).
pub const INVERSE_TOLERANCE_PX: f64 = 1e-9;

/// Steps of Newton's iteration before giving up (it converges quadratically: 2–4 steps from
/// `to_image`'s guess).
const MAX_STEPS: usize = 30;

/// Central-difference step of the Jacobian, px: the maps vary on the scale of the image, so
/// the truncation error (h² relative to that scale squared) and the rounding error
/// (1e-16 · |w| / h) are both below 1e-9 of the Jacobian.
const JACOBIAN_STEP_PX: f64 = 1e-3;

/// A 2×2 matrix, `m[row][column]`.
pub type Jacobian = [[f64; 2]; 2];

impl Model {
    /// ∂(X, Y)/∂(x, y) of [`Model::to_world`] at pixel `p` (board mm per pixel, board y up,
    /// image y down), by central differences; None where the map has no answer nearby.
    pub fn world_jacobian(&self, p: [f64; 2]) -> Option<Jacobian> {
        let h = JACOBIAN_STEP_PX;
        let xp = self.to_world([p[0] + h, p[1]])?;
        let xm = self.to_world([p[0] - h, p[1]])?;
        let yp = self.to_world([p[0], p[1] + h])?;
        let ym = self.to_world([p[0], p[1] - h])?;
        Some([
            [(xp[0] - xm[0]) / (2.0 * h), (yp[0] - ym[0]) / (2.0 * h)],
            [(xp[1] - xm[1]) / (2.0 * h), (yp[1] - ym[1]) / (2.0 * h)],
        ])
    }

    /// The pixel p with `to_world(p) = w`, to within [`INVERSE_TOLERANCE_PX`]: Newton's
    /// iteration from `seed`, or from [`Model::to_image`] without one. None where it does not
    /// converge (a board point the camera does not see, a polynomial far off the board).
    pub fn to_image_exact(&self, w: [f64; 2], seed: Option<[f64; 2]>) -> Option<[f64; 2]> {
        let mut p = seed.unwrap_or_else(|| self.to_image(w));
        if !(p[0].is_finite() && p[1].is_finite()) {
            return None;
        }
        for _ in 0..MAX_STEPS {
            let at = self.to_world(p)?;
            let r = [w[0] - at[0], w[1] - at[1]];
            let j = self.world_jacobian(p)?;
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if !(det.is_finite() && det != 0.0) {
                return None;
            }
            let step = [
                (j[1][1] * r[0] - j[0][1] * r[1]) / det,
                (j[0][0] * r[1] - j[1][0] * r[0]) / det,
            ];
            p = [p[0] + step[0], p[1] + step[1]];
            if !(p[0].is_finite() && p[1].is_finite()) {
                return None;
            }
            if step[0].hypot(step[1]) < INVERSE_TOLERANCE_PX {
                return Some(p);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::homography::Homography;
    use crate::calibration::polynomial::Polynomial;

    /// A strong perspective, board mm (y up) → pixels.
    fn view() -> Homography {
        Homography([1.3, 0.15, 60.0, 0.08, -1.25, 300.0, 8e-4, -5e-4, 1.0])
    }

    fn points(f: impl Fn([f64; 2]) -> [f64; 2]) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
        let mut src = Vec::new();
        let mut dst = Vec::new();
        for i in 0..12 {
            for j in 0..9 {
                let w = [i as f64 * 25.0, j as f64 * 25.0];
                src.push(f(w));
                dst.push(w);
            }
        }
        (src, dst)
    }

    #[test]
    fn exact_inverse_closes_the_round_trip_and_matches_the_homography() {
        let to_image = view();
        let to_world = to_image.inverse().unwrap();
        let model = Model::Homography {
            image_to_world: to_world,
            world_to_image: to_image,
        };
        for (x, y) in [(100.0, 80.0), (350.5, 260.25), (20.0, 300.0)] {
            let w = model.to_world([x, y]).unwrap();
            // A board displacement of a few mm, then back to pixels.
            let moved = [w[0] + 1.37, w[1] - 2.11];
            let p = model.to_image_exact(moved, Some([x, y])).unwrap();
            let want = to_image.apply(moved);
            assert!(
                (p[0] - want[0]).hypot(p[1] - want[1]) < 1e-8,
                "{p:?} {want:?}"
            );
            let back = model.to_world(p).unwrap();
            assert!((back[0] - moved[0]).hypot(back[1] - moved[1]) < 1e-9);
            // The Jacobian is the inverse of the board → image one, within 1e-7.
            let j = model.world_jacobian([x, y]).unwrap();
            let h = 1e-4;
            let q = |dw: [f64; 2]| to_image.apply([w[0] + dw[0], w[1] + dw[1]]);
            let (a, b) = (q([h, 0.0]), q([-h, 0.0]));
            let dx = [(a[0] - b[0]) / (2.0 * h), (a[1] - b[1]) / (2.0 * h)];
            // J · (dp/dX) = (1, 0).
            let e = [
                j[0][0] * dx[0] + j[0][1] * dx[1] - 1.0,
                j[1][0] * dx[0] + j[1][1] * dx[1],
            ];
            assert!(e[0].abs() < 1e-6 && e[1].abs() < 1e-6, "{e:?}");
        }
    }

    /// For a polynomial model the stored board → image fit is not the inverse of the image →
    /// board one; the exact inverse is.
    #[test]
    fn exact_inverse_of_a_polynomial_model_beats_its_second_fit() {
        let h = view();
        // A barrel-like bend on top of the perspective.
        let bend = |w: [f64; 2]| {
            let p = h.apply(w);
            let (dx, dy) = (p[0] - 200.0, p[1] - 150.0);
            let r2 = (dx * dx + dy * dy) / 250.0f64.powi(2);
            [
                200.0 + dx * (1.0 - 0.04 * r2),
                150.0 + dy * (1.0 - 0.04 * r2),
            ]
        };
        let (px, world) = points(bend);
        let model = Model::Polynomial {
            image_to_world: Polynomial::fit(&px, &world, 3).unwrap(),
            world_to_image: Polynomial::fit(&world, &px, 3).unwrap(),
        };
        let mut second_fit: f64 = 0.0;
        for &p in px.iter().step_by(7) {
            let w = model.to_world(p).unwrap();
            let q = model.to_image_exact(w, None).unwrap();
            assert!((q[0] - p[0]).hypot(q[1] - p[1]) < 1e-8, "{q:?} {p:?}");
            let r = model.to_image(w);
            second_fit = second_fit.max((r[0] - p[0]).hypot(r[1] - p[1]));
        }
        assert!(second_fit > 1e-4, "second fit {second_fit} px");
    }
}
