//! Spatial derivatives of a displacement field and the strain quantities built from them
//! (TecPIV §3.5, eqs. 7–9), stored as extra fields of the [`VectorField`].
//!
//! Derivatives are taken on the vector grid in image axes (x right, y down): central
//! differences where both neighbours are usable (valid or interpolated), second-order
//! one-sided differences at the edges and beside unusable vectors, first-order one-sided
//! where only one neighbour is usable, NaN where the vector itself is unusable or it has no
//! usable neighbour along that axis. [`Scheme::FourthOrder`] replaces the central difference
//! by the fourth-order one where two usable vectors lie on each side. Gradients of a displacement in pixels over a spacing in
//! pixels are the same numbers in any length unit, so the pixel scale changes only the
//! magnitude; a time step turns strains per image pair into strain rates.

mod gradient;
mod tensor;

pub use gradient::{gradient, gradient_with, Scheme};
pub use tensor::{Gradient, StrainQuantities};

use crate::error::{Error, Result};
use crate::field::{Status, VectorField};

/// Names of the extra fields [`compute`] adds, in order.
pub const NAMES: [&str; 17] = [
    "du_dx", "du_dy", "dv_dx", "dv_dy", "exx", "eyy", "exy", "omega", "div", "gmax", "e1", "e2",
    "theta_p", "i1", "i2", "mag", "azimuth",
];

/// Axis along which a derivative is taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    X,
    Y,
}

/// Computes the derivative fields of `field` and stores them with units and descriptions.
///
/// `scale_px_per_mm` puts the magnitude in mm; `dt` (seconds) turns every quantity into a rate
/// per second. Without `dt`, `field.delta_t` is used when set; without either, strains are per
/// image pair. Second-order stencils; see [`compute_with`].
pub fn compute(
    field: &mut VectorField,
    scale_px_per_mm: Option<f64>,
    dt: Option<f64>,
) -> Result<()> {
    compute_with(field, scale_px_per_mm, dt, Scheme::SecondOrder)
}

/// [`compute`] with the finite-difference stencils of `scheme`.
pub fn compute_with(
    field: &mut VectorField,
    scale_px_per_mm: Option<f64>,
    dt: Option<f64>,
    scheme: Scheme,
) -> Result<()> {
    for (name, value) in [("scale", scale_px_per_mm), ("dt", dt)] {
        if let Some(x) = value {
            if !(x.is_finite() && x > 0.0) {
                return Err(Error::Settings(format!(
                    "derivatives: {name} = {x} must be a positive number"
                )));
            }
        }
    }
    let dt = dt.or(field.delta_t.filter(|t| t.is_finite() && *t > 0.0));
    let n = field.len();
    let (nx, ny) = (field.grid.nx, field.grid.ny);
    let usable: Vec<bool> = (0..n)
        .map(|k| {
            (field.status[k] == Status::Valid || field.interpolated[k])
                && field.u[k].is_finite()
                && field.v[k].is_finite()
        })
        .collect();
    let u: Vec<f64> = field.u.iter().map(|&x| f64::from(x)).collect();
    let v: Vec<f64> = field.v.iter().map(|&x| f64::from(x)).collect();
    let (hx, hy) = (field.grid.step_x as f64, field.grid.step_y as f64);
    let rate = dt.map_or(1.0, |t| 1.0 / t);
    let d = |values: &[f64], axis, h| -> Vec<f64> {
        gradient_with(values, &usable, nx, ny, axis, h, scheme)
            .into_iter()
            .map(|g| g * rate)
            .collect()
    };
    let (dudx, dudy) = (d(&u, Axis::X, hx), d(&u, Axis::Y, hy));
    let (dvdx, dvdy) = (d(&v, Axis::X, hx), d(&v, Axis::Y, hy));

    let length_scale = scale_px_per_mm.map_or(1.0, |s| 1.0 / s);
    let mut columns: Vec<Vec<f32>> = vec![Vec::with_capacity(n); NAMES.len()];
    for k in 0..n {
        let q = Gradient {
            du_dx: dudx[k],
            du_dy: dudy[k],
            dv_dx: dvdx[k],
            dv_dy: dvdy[k],
        }
        .quantities();
        let (mag, azimuth) = if usable[k] {
            (
                u[k].hypot(v[k]) * length_scale * rate,
                v[k].atan2(u[k]).to_degrees(),
            )
        } else {
            (f64::NAN, f64::NAN)
        };
        let row = [
            dudx[k], dudy[k], dvdx[k], dvdy[k], q.exx, q.eyy, q.exy, q.omega, q.div, q.gmax, q.e1,
            q.e2, q.theta_p, q.i1, q.i2, mag, azimuth,
        ];
        for (col, x) in columns.iter_mut().zip(row) {
            col.push(x as f32);
        }
    }

    let length = if scale_px_per_mm.is_some() {
        "mm"
    } else {
        crate::field::PIXEL_UNIT
    };
    let described = descriptions(dt.is_some(), length, false);
    for ((name, values), (units, long_name)) in NAMES.iter().zip(columns).zip(described) {
        field.set_extra(name, &units, &long_name, values);
    }
    Ok(())
}

/// Units and long names of [`NAMES`], per pair or per second (`rate`), lengths in `length`;
/// long names are short enough for a plot's axis label (units go beside them), and in `board`
/// axes (y up) angles turn the other way.
pub fn descriptions(rate: bool, length: &str, board: bool) -> Vec<(String, String)> {
    let (per, per2, strain) = if rate {
        ("1/s", "1/s^2", "strain rate")
    } else {
        ("1/pair", "1/pair^2", "strain")
    };
    let mag = if rate {
        format!("{length}/s")
    } else {
        length.to_string()
    };
    let turn = if board {
        "(counterclockwise)"
    } else {
        "(clockwise on image)"
    };
    let axes = if board { "(board, y up)" } else { "(y down)" };
    let long: [String; 17] = [
        "gradient du/dx".into(),
        format!("gradient du/dy {axes}"),
        format!("gradient dv/dx {axes}"),
        "gradient dv/dy".into(),
        format!("normal {strain} exx"),
        format!("normal {strain} eyy"),
        format!("shear {strain} exy"),
        format!("vorticity {turn}"),
        "divergence du/dx + dv/dy".into(),
        format!("maximum shear {strain} e1 - e2"),
        format!("largest principal {strain} e1"),
        format!("smallest principal {strain} e2"),
        format!("e1 azimuth {turn}"),
        "first strain invariant".into(),
        "second strain invariant".into(),
        "displacement magnitude".into(),
        format!("azimuth of (u, v) {turn}"),
    ];
    NAMES
        .iter()
        .zip(long)
        .map(|(name, long)| {
            let units = match *name {
                "theta_p" | "azimuth" => "degree".to_string(),
                "i2" => per2.to_string(),
                "mag" => mag.clone(),
                _ => per.to_string(),
            };
            (units, long)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Grid, GridSpec};

    /// A linear field u = a + b·x + c·y, v = d + e·x + f·y in pixel coordinates.
    fn linear(grad: [f64; 4], nx: usize, ny: usize, step: usize) -> VectorField {
        let grid = Grid::new(
            &GridSpec::square(32, step),
            32 + step * (nx - 1),
            32 + step * (ny - 1),
        )
        .unwrap();
        let mut f = VectorField::zeros(grid);
        for iy in 0..ny {
            for ix in 0..nx {
                let (x, y) = (grid.x(ix), grid.y(iy));
                let k = f.index(ix, iy);
                f.u[k] = (0.3 + grad[0] * x + grad[1] * y) as f32;
                f.v[k] = (-0.2 + grad[2] * x + grad[3] * y) as f32;
            }
        }
        f
    }

    fn extra(f: &VectorField, name: &str) -> Vec<f32> {
        f.extra(name).unwrap().values.clone()
    }

    #[test]
    fn linear_field_gives_exact_gradients_everywhere_including_edges_and_holes() {
        let g = [0.004, -0.002, 0.003, 0.001];
        let mut f = linear(g, 9, 7, 16);
        // Unusable vectors force one-sided differences beside them.
        let (h1, h2) = (f.index(4, 3), f.index(0, 3));
        f.status[h1] = Status::Median;
        f.status[h2] = Status::NoCorrelation;
        compute(&mut f, None, None).unwrap();
        for k in 0..f.len() {
            let hole = k == h1 || k == h2;
            for (name, want) in ["du_dx", "du_dy", "dv_dx", "dv_dy"].iter().zip(g) {
                let got = extra(&f, name)[k];
                if hole {
                    assert!(got.is_nan());
                } else {
                    assert!((f64::from(got) - want).abs() < 2e-6, "{name} at {k}: {got}");
                }
            }
        }
        let e = f.extra("omega").unwrap();
        assert!(e.units == "1/pair" && e.long_name.contains("clockwise"));
        let k = f.index(8, 6);
        assert!((extra(&f, "omega")[k] - 0.005).abs() < 2e-6);
        assert!((extra(&f, "div")[k] - 0.005).abs() < 2e-6);
        assert!((extra(&f, "exy")[k] - 0.0005).abs() < 2e-6);
    }

    #[test]
    fn dt_scales_rates_and_scale_changes_only_magnitude_units() {
        let mut f = linear([0.01, 0.0, 0.0, 0.0], 4, 4, 8);
        compute(&mut f, Some(10.0), Some(2.0)).unwrap();
        assert!((extra(&f, "exx")[5] - 0.005).abs() < 1e-7);
        assert_eq!(f.extra("exx").unwrap().units, "1/s");
        assert_eq!(f.extra("i2").unwrap().units, "1/s^2");
        let mag = f.extra("mag").unwrap();
        assert_eq!(mag.units, "mm/s");
        let want = f64::from(f.u[5]).hypot(f64::from(f.v[5])) / 10.0 / 2.0;
        assert!((f64::from(mag.values[5]) - want).abs() < 1e-6);
        assert!(compute(&mut f, Some(0.0), None).is_err());
        assert!(compute(&mut f, None, Some(-1.0)).is_err());
    }

    #[test]
    fn isolated_and_single_vectors_give_nan_derivatives_but_a_magnitude() {
        let mut f = linear([0.01, 0.0, 0.0, 0.0], 1, 1, 8);
        compute(&mut f, None, None).unwrap();
        assert!(extra(&f, "du_dx")[0].is_nan() && extra(&f, "exx")[0].is_nan());
        assert!(extra(&f, "mag")[0].is_finite());
        assert_eq!(f.extra.len(), NAMES.len());
    }

    #[test]
    fn all_invalid_field_gives_all_nan() {
        let mut f = linear([0.01, 0.0, 0.0, 0.0], 3, 3, 8);
        f.status.iter_mut().for_each(|s| *s = Status::Median);
        compute(&mut f, None, None).unwrap();
        assert!(f.extra.iter().all(|e| e.values.iter().all(|x| x.is_nan())));
    }

    #[test]
    fn fourth_order_is_exact_for_a_quartic_profile_in_the_interior() {
        // v(x) = a·x⁴ (x from the first vector): dv/dx = 4a·x³, exy half of it.
        let (nx, ny, step) = (9, 5, 8);
        let mut f = linear([0.0; 4], nx, ny, step);
        let a = 1e-8;
        let x0 = f.grid.x(0);
        for k in 0..f.len() {
            f.v[k] = (a * (f.grid.x(k % nx) - x0).powi(4)) as f32;
        }
        let mut second = f.clone();
        compute_with(&mut f, None, None, Scheme::FourthOrder).unwrap();
        compute(&mut second, None, None).unwrap();
        for k in 0..f.len() {
            let ix = k % nx;
            let x = f.grid.x(ix) - x0;
            let (got, want) = (f64::from(extra(&f, "dv_dx")[k]), 4.0 * a * x.powi(3));
            if (2..nx - 2).contains(&ix) {
                assert!((got - want).abs() < 1e-8, "{k}: {got} vs {want}");
                assert!(
                    (f64::from(extra(&f, "exy")[k]) - want / 2.0).abs() < 1e-6,
                    "{k}"
                );
            } else {
                assert_eq!(
                    extra(&f, "dv_dx")[k],
                    extra(&second, "dv_dx")[k],
                    "edge {k}"
                );
            }
        }
        assert!(compute_with(&mut f, Some(0.0), None, Scheme::FourthOrder).is_err());
    }

    #[test]
    fn interpolated_vectors_are_usable() {
        let mut f = linear([0.0, 0.0, 0.02, 0.0], 3, 1, 8);
        f.status[1] = Status::Median;
        f.interpolated[1] = true;
        compute(&mut f, None, None).unwrap();
        assert!((extra(&f, "dv_dx")[1] - 0.02).abs() < 1e-6);
    }
}
