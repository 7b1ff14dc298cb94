//! Strain quantities of a 2-D displacement gradient (small-strain theory).

/// The displacement gradient at one vector, image axes (x right, y down).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gradient {
    pub du_dx: f64,
    pub du_dy: f64,
    pub dv_dx: f64,
    pub dv_dy: f64,
}

/// Everything [`Gradient::quantities`] derives; see `derivatives::compute` for the
/// conventions stored with each field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrainQuantities {
    pub exx: f64,
    pub eyy: f64,
    /// Tensor shear component ½(du/dy + dv/dx) (eq. 7).
    pub exy: f64,
    /// dv/dx − du/dy (eq. 8) in image axes: positive is clockwise on the image.
    pub omega: f64,
    /// du/dx + dv/dy (eq. 9).
    pub div: f64,
    /// Engineering maximum shear strain e1 − e2; equals |dv/dx| in simple shear.
    pub gmax: f64,
    /// Principal strains, e1 ≥ e2.
    pub e1: f64,
    pub e2: f64,
    /// Direction of e1 in degrees from +x towards +y, in (−90, 90]; 0 when e1 = e2.
    pub theta_p: f64,
    /// First invariant, the trace.
    pub i1: f64,
    /// Second invariant, the determinant of the strain tensor.
    pub i2: f64,
}

impl Gradient {
    pub fn quantities(&self) -> StrainQuantities {
        let exx = self.du_dx;
        let eyy = self.dv_dy;
        let exy = 0.5 * (self.du_dy + self.dv_dx);
        let centre = 0.5 * (exx + eyy);
        let radius = (0.5 * (exx - eyy)).hypot(exy);
        let mut theta = (0.5 * (2.0 * exy).atan2(exx - eyy)).to_degrees();
        if theta <= -90.0 {
            theta += 180.0;
        }
        StrainQuantities {
            exx,
            eyy,
            exy,
            omega: self.dv_dx - self.du_dy,
            div: exx + eyy,
            gmax: 2.0 * radius,
            e1: centre + radius,
            e2: centre - radius,
            theta_p: theta,
            i1: exx + eyy,
            i2: exx * eyy - exy * exy,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grad(du_dx: f64, du_dy: f64, dv_dx: f64, dv_dy: f64) -> StrainQuantities {
        Gradient {
            du_dx,
            du_dy,
            dv_dx,
            dv_dy,
        }
        .quantities()
    }

    #[test]
    fn simple_shear_along_y() {
        // v = γ·x: exy = γ/2, principal strains ±γ/2 at 45°, gmax = γ, ω = γ.
        let q = grad(0.0, 0.0, 0.2, 0.0);
        assert!((q.exy - 0.1).abs() < 1e-15);
        assert!((q.e1 - 0.1).abs() < 1e-15 && (q.e2 + 0.1).abs() < 1e-15);
        assert!((q.gmax - 0.2).abs() < 1e-15);
        assert!((q.theta_p - 45.0).abs() < 1e-12);
        assert!((q.omega - 0.2).abs() < 1e-15);
        assert!((q.i2 + 0.01).abs() < 1e-15);
    }

    #[test]
    fn principal_direction_is_an_eigenvector_of_e1() {
        for g in [
            [0.3, -0.1, 0.05, -0.2],
            [-0.1, 0.4, 0.2, 0.1],
            [0.0, 0.0, 0.0, 0.5],
            [0.2, 0.0, 0.0, -0.3],
        ] {
            let q = grad(g[0], g[1], g[2], g[3]);
            let t = q.theta_p.to_radians();
            let (c, s) = (t.cos(), t.sin());
            // E·n = e1·n for n = (cos θ, sin θ).
            assert!((q.exx * c + q.exy * s - q.e1 * c).abs() < 1e-12, "{g:?}");
            assert!((q.exy * c + q.eyy * s - q.e1 * s).abs() < 1e-12, "{g:?}");
            assert!(q.theta_p > -90.0 && q.theta_p <= 90.0);
            assert!((q.e1 * q.e2 - q.i2).abs() < 1e-12 && (q.e1 + q.e2 - q.i1).abs() < 1e-12);
        }
    }

    #[test]
    fn extension_along_y_points_at_90_degrees() {
        assert_eq!(grad(0.0, 0.0, 0.0, 0.5).theta_p, 90.0);
        assert_eq!(grad(0.0, 0.0, 0.0, 0.0).theta_p, 0.0);
    }
}
