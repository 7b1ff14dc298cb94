//! Finite differences on the vector grid that skip unusable vectors.

use super::Axis;
use serde::{Deserialize, Serialize};

/// Order of the central difference in the interior of the usable vectors.
///
/// The second-order central difference (f₊₁ − f₋₁)/2h underestimates a curved profile by
/// h²·f‴/6: at the peak of a Gaussian strain of width σ that is h²/(6σ²) of the peak, which
/// for a cumulative field on a coarse grid is as large as the PIV error. The fourth-order
/// stencil (f₋₂ − 8f₋₁ + 8f₊₁ − f₊₂)/12h leaves h⁴·f⁽⁵⁾/30 and is exact for quartics, at the
/// price of a wider reach (two vectors each side) and about a third more noise
/// (√130/12 against √2/2 per unit of 1/h for uncorrelated errors).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scheme {
    /// Central differences, second-order one-sided ones at edges and beside holes.
    #[default]
    SecondOrder,
    /// The fourth-order central difference where two usable vectors lie on each side;
    /// elsewhere the stencils of `SecondOrder`.
    FourthOrder,
}

/// Derivative of `values` along `axis` for spacing `h` with second-order stencils (the rules
/// of the module documentation); `usable[k]` says whether vector k may enter a stencil.
pub fn gradient(
    values: &[f64],
    usable: &[bool],
    nx: usize,
    ny: usize,
    axis: Axis,
    h: f64,
) -> Vec<f64> {
    gradient_with(values, usable, nx, ny, axis, h, Scheme::SecondOrder)
}

/// [`gradient`] with the interior stencil of `scheme`.
pub fn gradient_with(
    values: &[f64],
    usable: &[bool],
    nx: usize,
    ny: usize,
    axis: Axis,
    h: f64,
    scheme: Scheme,
) -> Vec<f64> {
    let (len, stride) = match axis {
        Axis::X => (nx, 1),
        Axis::Y => (ny, nx),
    };
    (0..nx * ny)
        .map(|k| {
            if !usable[k] {
                return f64::NAN;
            }
            let pos = match axis {
                Axis::X => k % nx,
                Axis::Y => k / nx,
            };
            // Usable neighbour at signed offset `o` (in vectors) along the axis.
            let at = |o: isize| -> Option<f64> {
                let p = pos as isize + o;
                if p < 0 || p >= len as isize {
                    return None;
                }
                let j = (k as isize + o * stride as isize) as usize;
                usable[j].then(|| values[j])
            };
            let f0 = values[k];
            match (at(-1), at(1)) {
                (Some(l), Some(r)) => match (scheme, at(-2), at(2)) {
                    (Scheme::FourthOrder, Some(l2), Some(r2)) => {
                        (l2 - 8.0 * l + 8.0 * r - r2) / (12.0 * h)
                    }
                    _ => (r - l) / (2.0 * h),
                },
                (None, Some(r)) => match at(2) {
                    Some(r2) => (-3.0 * f0 + 4.0 * r - r2) / (2.0 * h),
                    None => (r - f0) / h,
                },
                (Some(l), None) => match at(-2) {
                    Some(l2) => (3.0 * f0 - 4.0 * l + l2) / (2.0 * h),
                    None => (f0 - l) / h,
                },
                (None, None) => f64::NAN,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadratic_is_exact_with_second_order_stencils() {
        // f = x² on x = 0, 2, 4, …, 12: derivative 2x, exact for central and 3-point one-sided.
        let x: Vec<f64> = (0..7).map(|i| 2.0 * i as f64).collect();
        let f: Vec<f64> = x.iter().map(|x| x * x).collect();
        let g = gradient(&f, &[true; 7], 7, 1, Axis::X, 2.0);
        for (gi, xi) in g.iter().zip(&x) {
            assert!((gi - 2.0 * xi).abs() < 1e-12, "{gi} vs {}", 2.0 * xi);
        }
    }

    #[test]
    fn falls_back_to_two_point_and_nan() {
        let f = [1.0, 3.0, 100.0, 7.0, 8.0];
        let usable = [true, true, false, true, false];
        let g = gradient(&f, &usable, 5, 1, Axis::X, 1.0);
        assert_eq!(g[0], 2.0);
        assert_eq!(g[1], 2.0);
        assert!(g[2].is_nan() && g[4].is_nan());
        assert!(g[3].is_nan());
    }

    #[test]
    fn y_axis_uses_rows() {
        let f = [0.0, 0.0, 1.0, 10.0, 2.0, 20.0];
        let g = gradient(&f, &[true; 6], 2, 3, Axis::Y, 0.5);
        assert_eq!(g[2], 2.0);
        assert_eq!(g[3], 20.0);
    }

    /// f(x) = 2 − x + 0.3x² − 0.05x³ + 0.01x⁴ and its derivative.
    fn quartic(x: f64) -> (f64, f64) {
        let f = 2.0 - x + 0.3 * x * x - 0.05 * x.powi(3) + 0.01 * x.powi(4);
        let d = -1.0 + 0.6 * x - 0.15 * x * x + 0.04 * x.powi(3);
        (f, d)
    }

    #[test]
    fn fourth_order_is_exact_for_a_quartic_inside_and_second_order_at_the_edges() {
        let (n, h) = (9, 0.5);
        let x: Vec<f64> = (0..n).map(|i| -2.0 + h * i as f64).collect();
        let f: Vec<f64> = x.iter().map(|&x| quartic(x).0).collect();
        let usable = vec![true; n];
        let g4 = gradient_with(&f, &usable, n, 1, Axis::X, h, Scheme::FourthOrder);
        let g2 = gradient(&f, &usable, n, 1, Axis::X, h);
        for i in 0..n {
            let want = quartic(x[i]).1;
            if (2..n - 2).contains(&i) {
                assert!((g4[i] - want).abs() < 1e-12, "{i}: {} vs {want}", g4[i]);
                // The second-order stencil is not exact for a quartic: h²f‴/6 off.
                assert!((g2[i] - want).abs() > 1e-3, "{i}");
            } else {
                assert_eq!(g4[i], g2[i], "edge {i}");
            }
        }
    }

    #[test]
    fn fourth_order_converges_as_h_to_the_fourth_on_a_sine() {
        // Error at x = 1 of d/dx sin(x), for h and h/2.
        let err = |h: f64, scheme| {
            let f: Vec<f64> = (-2..=2).map(|i| (1.0 + h * i as f64).sin()).collect();
            let g = gradient_with(&f, &[true; 5], 1, 5, Axis::Y, h, scheme);
            (g[2] - 1f64.cos()).abs()
        };
        let h = 0.2;
        let ratio4 = err(h, Scheme::FourthOrder) / err(h / 2.0, Scheme::FourthOrder);
        let ratio2 = err(h, Scheme::SecondOrder) / err(h / 2.0, Scheme::SecondOrder);
        assert!((ratio4 - 16.0).abs() < 0.5, "fourth order: {ratio4}");
        assert!((ratio2 - 4.0).abs() < 0.1, "second order: {ratio2}");
        // Leading terms: h⁴·cos(1)/30 and h²·cos(1)/6.
        let c = 1f64.cos();
        assert!((err(h, Scheme::FourthOrder) / (h.powi(4) * c / 30.0) - 1.0).abs() < 0.02);
        assert!((err(h, Scheme::SecondOrder) / (h * h * c / 6.0) - 1.0).abs() < 0.01);
    }

    #[test]
    fn fourth_order_falls_back_beside_holes() {
        // A hole at 4: 3 and 5 lose a first neighbour (one-sided), 2 and 6 a second one
        // (central), 0, 1, 9, 10 are within two vectors of an edge; only 7 and 8 have two
        // usable vectors on each side and get the wide stencil, exact for the quartic.
        let n = 11;
        let f: Vec<f64> = (0..n).map(|i| quartic(i as f64 * 0.3).0).collect();
        let mut usable = vec![true; n];
        usable[4] = false;
        let g4 = gradient_with(&f, &usable, n, 1, Axis::X, 0.3, Scheme::FourthOrder);
        let g2 = gradient(&f, &usable, n, 1, Axis::X, 0.3);
        for i in [0, 1, 2, 3, 5, 6, 9, 10] {
            assert_eq!(g4[i], g2[i], "{i}");
        }
        assert!(g4[4].is_nan());
        for i in [7, 8] {
            let want = quartic(i as f64 * 0.3).1;
            assert!((g4[i] - want).abs() < 1e-12, "{i}");
        }
    }
}
