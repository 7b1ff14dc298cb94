//! Finite differences on the vector grid that skip unusable vectors.

use super::Axis;

/// Derivative of `values` along `axis` for spacing `h`, with the stencil rules of the module
/// documentation; `usable[k]` says whether vector k may enter a stencil.
pub fn gradient(
    values: &[f64],
    usable: &[bool],
    nx: usize,
    ny: usize,
    axis: Axis,
    h: f64,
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
                (Some(l), Some(r)) => (r - l) / (2.0 * h),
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
}
