//! Finite strain of a cumulative displacement field on its starting grid: the deformation
//! gradient F = I + ∇u (reference coordinates), its polar decomposition F = R·U, and the
//! quantities a structural geologist reads off the strain ellipse.
//!
//! In two dimensions the decomposition has a closed form: R turns by
//! θ = atan2(F_yx − F_xy, F_xx + F_yy), U = Rᵀ·F is symmetric and positive definite whenever
//! det F > 0. Angles are in image axes (x right, y down): positive turns +x towards +y, which
//! is clockwise as seen on the image, the sign of the vorticity of [`crate::derivatives`].
//! Where det F ≤ 0 (material folded over itself: a measurement error) every quantity is NaN.

use super::sample::check_lengths;
use crate::derivatives::{gradient_with, Axis, Scheme};
use crate::error::Result;
use crate::field::{Status, VectorField};

/// A 2×2 matrix, `m[row][column]`.
pub type Mat2 = [[f64; 2]; 2];

/// The polar decomposition F = R·U and what follows from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Polar {
    /// Rotation angle of R, radians, positive from +x towards +y.
    pub rotation: f64,
    /// Right stretch tensor U (symmetric).
    pub stretch: Mat2,
    /// Principal stretches s1 ≥ s2 > 0 (lengths after over lengths before).
    pub s1: f64,
    pub s2: f64,
    /// Azimuth of the long axis of the strain ellipse in the deformed state (the s1 eigenvector
    /// of V = F·Rᵀ), radians from +x towards +y, in (−π/2, π/2].
    pub axis_deformed: f64,
    /// The same axis in the reference state (the s1 eigenvector of U).
    pub axis_reference: f64,
    /// det F: area after over area before.
    pub area_ratio: f64,
}

impl Polar {
    /// Ramsay's maximum finite shear strain γ_max = (s1² − s2²) / (2·s1·s2), the tangent of
    /// the largest angular shear; equal to γ for an infinitesimal simple shear γ.
    pub fn gamma_max(&self) -> f64 {
        (self.s1 * self.s1 - self.s2 * self.s2) / (2.0 * self.s1 * self.s2)
    }
}

/// Azimuth in (−π/2, π/2] of the eigenvector of the larger eigenvalue of symmetric m.
fn major_axis(m: &Mat2) -> f64 {
    let a = 0.5 * (2.0 * m[0][1]).atan2(m[0][0] - m[1][1]);
    if a <= -std::f64::consts::FRAC_PI_2 {
        a + std::f64::consts::PI
    } else {
        a
    }
}

/// Decomposes F = R·U; None unless det F > 0 and F is finite.
pub fn polar(f: &Mat2) -> Option<Polar> {
    let det = f[0][0] * f[1][1] - f[0][1] * f[1][0];
    if !(det > 0.0 && det.is_finite()) {
        return None;
    }
    let rotation = (f[1][0] - f[0][1]).atan2(f[0][0] + f[1][1]);
    let (s, c) = rotation.sin_cos();
    // U = Rᵀ·F with R = [[c, −s], [s, c]].
    let u = [
        [c * f[0][0] + s * f[1][0], c * f[0][1] + s * f[1][1]],
        [-s * f[0][0] + c * f[1][0], -s * f[0][1] + c * f[1][1]],
    ];
    let sym = 0.5 * (u[0][1] + u[1][0]);
    let stretch = [[u[0][0], sym], [sym, u[1][1]]];
    // Eigenvalues of U: its trace and determinant (= det F).
    let half_tr = 0.5 * (stretch[0][0] + stretch[1][1]);
    let disc = (half_tr * half_tr - det).max(0.0).sqrt();
    let (s1, s2) = (half_tr + disc, det / (half_tr + disc));
    // V = R·U·Rᵀ has U's eigenvectors turned by the rotation.
    let axis_reference = major_axis(&stretch);
    let mut axis_deformed = axis_reference + rotation;
    let half_turn = std::f64::consts::PI;
    while axis_deformed > half_turn / 2.0 {
        axis_deformed -= half_turn;
    }
    while axis_deformed <= -half_turn / 2.0 {
        axis_deformed += half_turn;
    }
    Some(Polar {
        rotation,
        stretch,
        s1,
        s2,
        axis_deformed,
        axis_reference,
        area_ratio: det,
    })
}

/// Names of the extra fields [`add_finite_strain`] adds, in order.
pub const NAMES: [&str; 15] = [
    "f_xx",
    "f_xy",
    "f_yx",
    "f_yy",
    "rotation",
    "u_xx",
    "u_xy",
    "u_yy",
    "s1",
    "s2",
    "s1_azimuth",
    "s1_azimuth_ref",
    "gamma_max",
    "ellipticity",
    "area_change",
];

/// The deformation gradient at every vector of a cumulative displacement field on its starting
/// grid, with the finite-difference stencils of [`crate::derivatives`] of order `scheme`;
/// None where the displacement or a derivative is not usable.
pub fn deformation_gradients(field: &VectorField, scheme: Scheme) -> Result<Vec<Option<Mat2>>> {
    check_lengths(field)?;
    let (nx, ny) = (field.grid.nx, field.grid.ny);
    let usable: Vec<bool> = (0..field.len())
        .map(|k| super::sample::usable(field, k))
        .collect();
    let u: Vec<f64> = field.u.iter().map(|&x| f64::from(x)).collect();
    let v: Vec<f64> = field.v.iter().map(|&x| f64::from(x)).collect();
    let (hx, hy) = (field.grid.step_x as f64, field.grid.step_y as f64);
    let d = |values: &[f64], axis, h| gradient_with(values, &usable, nx, ny, axis, h, scheme);
    let (dudx, dudy) = (d(&u, Axis::X, hx), d(&u, Axis::Y, hy));
    let (dvdx, dvdy) = (d(&v, Axis::X, hx), d(&v, Axis::Y, hy));
    Ok((0..field.len())
        .map(|k| {
            let f = [[1.0 + dudx[k], dudy[k]], [dvdx[k], 1.0 + dvdy[k]]];
            f.iter().flatten().all(|x| x.is_finite()).then_some(f)
        })
        .collect())
}

/// Adds the finite-strain fields of [`NAMES`] to a cumulative displacement field on its
/// starting grid (the Lagrangian one: F needs reference coordinates), with second-order
/// differences.
pub fn add_finite_strain(field: &mut VectorField) -> Result<()> {
    add_finite_strain_with(field, Scheme::SecondOrder)
}

/// [`add_finite_strain`] with the finite-difference stencils of `scheme`.
pub fn add_finite_strain_with(field: &mut VectorField, scheme: Scheme) -> Result<()> {
    let grads = deformation_gradients(field, scheme)?;
    set_finite_strain(field, &grads);
    Ok(())
}

/// The deformation gradient in board axes (y up) of a cumulative displacement field in
/// physical units on its starting positions (which a perspective map bends): F = I + ∂u/∂X
/// by the chain rule of [`crate::calibration::physical::board_gradients`], exact for a
/// deformation that is homogeneous on the board whatever the camera's map.
pub fn board_deformation_gradients(
    field: &VectorField,
    scheme: Scheme,
) -> Result<Vec<Option<Mat2>>> {
    check_lengths(field)?;
    let grads = crate::calibration::physical::board_gradients(field, scheme)?;
    Ok(grads
        .iter()
        .map(|g| {
            let f = [[1.0 + g.du_dx, g.du_dy], [g.dv_dx, 1.0 + g.dv_dy]];
            f.iter().flatten().all(|x| x.is_finite()).then_some(f)
        })
        .collect())
}

/// Adds the fields of [`NAMES`] from the deformation gradients `grads` (one per vector).
/// Long names speak of image axes (x right, y down).
pub fn set_finite_strain(field: &mut VectorField, grads: &[Option<Mat2>]) {
    let mut cols: Vec<Vec<f32>> = vec![Vec::with_capacity(field.len()); NAMES.len()];
    for (k, g) in grads.iter().enumerate() {
        let p = if field.status[k] == Status::Valid || field.interpolated[k] {
            g.as_ref().and_then(polar)
        } else {
            None
        };
        let row: [f64; 15] = match (g, p) {
            (Some(f), Some(p)) => [
                f[0][0],
                f[0][1],
                f[1][0],
                f[1][1],
                p.rotation.to_degrees(),
                p.stretch[0][0],
                p.stretch[0][1],
                p.stretch[1][1],
                p.s1,
                p.s2,
                p.axis_deformed.to_degrees(),
                p.axis_reference.to_degrees(),
                p.gamma_max(),
                p.s1 / p.s2,
                p.area_ratio - 1.0,
            ],
            _ => [f64::NAN; 15],
        };
        for (c, x) in cols.iter_mut().zip(row) {
            c.push(x as f32);
        }
    }
    let describe: [(&str, &str); 15] = [
        ("1", "deformation gradient F_xx = 1 + du/dX"),
        ("1", "deformation gradient F_xy = du/dY"),
        ("1", "deformation gradient F_yx = dv/dX"),
        ("1", "deformation gradient F_yy = 1 + dv/dY"),
        ("degree", "finite rotation (clockwise on image)"),
        ("1", "right stretch tensor U_xx"),
        ("1", "right stretch tensor U_xy = U_yx"),
        ("1", "right stretch tensor U_yy"),
        ("1", "largest principal stretch s1"),
        ("1", "smallest principal stretch s2"),
        ("degree", "s1 azimuth (clockwise on image)"),
        ("degree", "s1 azimuth at start (clockwise on image)"),
        ("1", "maximum finite shear strain"),
        ("1", "strain ellipse axial ratio s1 / s2"),
        ("1", "area change det F - 1"),
    ];
    for ((name, values), (units, long_name)) in NAMES.iter().zip(cols).zip(describe) {
        field.set_extra(name, units, long_name, values);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pure_rotation_and_pure_stretch() {
        let a: f64 = 0.7;
        let f = [[a.cos(), -a.sin()], [a.sin(), a.cos()]];
        let p = polar(&f).unwrap();
        assert!((p.rotation - a).abs() < 1e-12);
        assert!((p.s1 - 1.0).abs() < 1e-12 && (p.s2 - 1.0).abs() < 1e-12);
        let p = polar(&[[1.2, 0.0], [0.0, 0.5]]).unwrap();
        assert!(p.rotation.abs() < 1e-15);
        assert!((p.s1 - 1.2).abs() < 1e-12 && (p.s2 - 0.5).abs() < 1e-12);
        assert!(p.axis_deformed.abs() < 1e-12);
        let p = polar(&[[0.5, 0.0], [0.0, 1.2]]).unwrap();
        assert!((p.axis_deformed - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!(polar(&[[1.0, 0.0], [0.0, -1.0]]).is_none());
    }
}
