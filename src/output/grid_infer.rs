//! A [`Grid`] rebuilt from vector coordinates alone, for files that do not carry tecpiv's grid
//! attributes (a CSV without its sidecar, a NetCDF file written by another tool). The step and
//! the first centre are exact; the window size is a guess: the step, or the step + 1 when the
//! parity of the first centre needs it (x = c0 + (w − 1)/2 with integer c0), never reaching past
//! the image edge. The image is assumed to have equal margins on both sides.

use crate::error::{Error, Result};
use crate::grid::Grid;
use std::path::Path;

/// Tolerance on coordinates read back from text (they are written with full precision).
const TOL: f64 = 1e-6;

/// Rebuilds the grid from ascending vector coordinates along x and y.
pub fn infer_grid(path: &Path, xs: &[f64], ys: &[f64]) -> Result<Grid> {
    let (window_x, step_x, origin_x, width) = infer_axis(path, "x", xs)?;
    let (window_y, step_y, origin_y, height) = infer_axis(path, "y", ys)?;
    Ok(Grid {
        nx: xs.len(),
        ny: ys.len(),
        window_x,
        window_y,
        step_x,
        step_y,
        origin_x,
        origin_y,
        image_width: width,
        image_height: height,
    })
}

/// (window, step, origin, image size) along one axis.
fn infer_axis(path: &Path, axis: &str, c: &[f64]) -> Result<(usize, usize, usize, usize)> {
    let bad = |reason: String| Error::bad_image(path, format!("{axis} coordinates: {reason}"));
    if c.is_empty() {
        return Err(bad("no vectors".into()));
    }
    if c.iter().any(|v| !v.is_finite()) {
        return Err(bad("not all finite".into()));
    }
    let step = if c.len() > 1 { c[1] - c[0] } else { 1.0 };
    if step < 1.0 - TOL || (step - step.round()).abs() > TOL {
        return Err(bad(format!(
            "spacing {step} is not a whole number of pixels ≥ 1"
        )));
    }
    for (k, pair) in c.windows(2).enumerate() {
        if ((pair[1] - pair[0]) - step).abs() > TOL {
            return Err(bad(format!(
                "not evenly spaced (between vectors {k} and {})",
                k + 1
            )));
        }
    }
    let step = step.round() as usize;
    let first = c[0];
    let twice = 2.0 * first;
    if (twice - twice.round()).abs() > TOL || first < -TOL {
        return Err(bad(format!(
            "first centre {first} is not on a pixel centre or pixel edge"
        )));
    }
    // Odd windows centre on pixels, even windows between two pixels.
    let odd = (first - first.round()).abs() < TOL;
    let mut window = if (step % 2 == 1) == odd {
        step
    } else {
        step + 1
    };
    while (window as f64 - 1.0) / 2.0 > first + TOL && window > 2 {
        window -= 2;
    }
    let origin = first - (window as f64 - 1.0) / 2.0;
    if origin < -TOL {
        return Err(bad(format!("first centre {first} lies outside the image")));
    }
    let origin = origin.round() as usize;
    let used = (c.len() - 1) * step + window;
    Ok((window, step, origin, used + 2 * origin))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridSpec;

    #[test]
    fn recovers_a_grid_whose_window_equals_its_step() {
        let g = Grid::new(&GridSpec::square(16, 16), 100, 70).unwrap();
        let r = infer_grid(Path::new("f"), &g.xs(), &g.ys()).unwrap();
        assert_eq!((r.nx, r.ny, r.step_x, r.step_y), (g.nx, g.ny, 16, 16));
        assert_eq!(r.xs(), g.xs());
        assert_eq!(r.ys(), g.ys());
        assert_eq!((r.window_x, r.origin_x), (16, g.origin_x));
    }

    #[test]
    fn coordinates_match_even_when_the_window_is_a_guess() {
        let g = Grid::new(&GridSpec::square(32, 8), 120, 90).unwrap();
        let r = infer_grid(Path::new("f"), &g.xs(), &g.ys()).unwrap();
        assert_eq!(r.xs(), g.xs());
        assert_eq!(r.ys(), g.ys());
    }

    #[test]
    fn irregular_coordinates_are_an_error() {
        let e = infer_grid(Path::new("f.csv"), &[1.0, 3.0, 6.0], &[1.0]).unwrap_err();
        assert!(
            e.to_string()
                .contains("f.csv: x coordinates: not evenly spaced"),
            "{e}"
        );
        let e = infer_grid(Path::new("f.csv"), &[1.0, 2.5], &[1.0]).unwrap_err();
        assert!(e.to_string().contains("whole number"), "{e}");
    }
}
