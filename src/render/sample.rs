//! The quantities a figure can show, and their bilinear interpolation between vectors: the one
//! sampler behind colour maps, profiles and their CSV, so that a figure and its numbers agree.

use crate::error::{Error, Result};
use crate::field::{Status, VectorField};
use crate::grid::Grid;

/// Smallest share of the bilinear weight that usable corners must carry for a sample to exist.
pub const MIN_WEIGHT: f64 = 0.5;

/// One scalar per vector, NaN where the vector is not usable.
#[derive(Clone, Debug, PartialEq)]
pub struct Quantity {
    pub name: String,
    pub units: String,
    pub long_name: String,
    pub values: Vec<f32>,
}

/// Valid or filled by replacement, with finite components: the vectors a figure trusts.
pub fn usable(field: &VectorField, k: usize) -> bool {
    (field.status[k] == Status::Valid || field.interpolated[k])
        && field.u[k].is_finite()
        && field.v[k].is_finite()
}

/// Names [`quantity`] accepts for `field`: u, v, mag, snr, peak_ratio and every extra.
pub fn available(field: &VectorField) -> Vec<String> {
    let mut names: Vec<String> = ["u", "v", "mag", "snr", "peak_ratio"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for e in &field.extra {
        if !names.contains(&e.name) {
            names.push(e.name.clone());
        }
    }
    names
}

/// The quantity `name` of `field`, masked to usable vectors (a series' cumulative fields keep
/// their own values, NaN where undefined).
///
/// `u`, `v` are the displacement in pixels; `mag` is the extra of that name when derivatives
/// were computed (it may be in mm or a rate) and |(u, v)| in pixels otherwise.
pub fn quantity(field: &VectorField, name: &str) -> Result<Quantity> {
    let masked = |values: &[f32]| -> Vec<f32> {
        (0..field.len())
            .map(|k| {
                if usable(field, k) {
                    values[k]
                } else {
                    f32::NAN
                }
            })
            .collect()
    };
    let own = |units: &str, long_name: &str, values: Vec<f32>| Quantity {
        name: name.to_string(),
        units: units.to_string(),
        long_name: long_name.to_string(),
        values,
    };
    if let Some(e) = field.extra(name) {
        if e.values.len() != field.len() {
            return Err(Error::Mismatch(format!(
                "'{name}' has {} values for {} vectors",
                e.values.len(),
                field.len()
            )));
        }
        // A series' cumulative fields carry their own NaN; the pair's status is not theirs.
        let values = if super::series::is_cumulative(name) {
            e.values.clone()
        } else {
            masked(&e.values)
        };
        return Ok(own(&e.units, &e.long_name, values));
    }
    Ok(match name {
        "u" => own("px", "displacement along x (right)", masked(&field.u)),
        "v" => own("px", "displacement along y (down)", masked(&field.v)),
        "mag" => {
            let m: Vec<f32> = field
                .u
                .iter()
                .zip(&field.v)
                .map(|(u, v)| u.hypot(*v))
                .collect();
            own("px", "displacement magnitude", masked(&m))
        }
        "snr" => own("", "correlation signal-to-noise ratio", masked(&field.snr)),
        "peak_ratio" => own(
            "",
            "first to second correlation peak",
            masked(&field.peak_ratio),
        ),
        _ => {
            let hint = if field.extra.is_empty() {
                " (derivatives such as exy or omega need `--derivatives` when the field is made)"
            } else {
                ""
            };
            return Err(Error::Settings(format!(
                "no quantity '{name}' in the field; available: {}{hint}",
                available(field).join(", ")
            )));
        }
    })
}

/// Bilinear interpolation of per-vector values at image coordinates (pixels).
///
/// Inside the rectangle spanned by the vector positions, a sample is the bilinear mix of the
/// four surrounding vectors. Where some of them are unusable (NaN), the usable ones are mixed
/// with their weights renormalised, provided they carry at least [`MIN_WEIGHT`] of the weight;
/// otherwise, and outside the rectangle, there is no sample. With all four usable this is
/// exact for any field linear in x and y.
#[derive(Clone, Copy, Debug)]
pub struct Sampler<'a> {
    grid: &'a Grid,
    values: &'a [f32],
}

impl<'a> Sampler<'a> {
    pub fn new(grid: &'a Grid, values: &'a [f32]) -> Self {
        assert_eq!(values.len(), grid.len());
        Sampler { grid, values }
    }

    /// Fractional cell coordinate along one axis: (lower index, weight of the upper one).
    fn axis(pos: f64, first: f64, step: f64, n: usize) -> Option<(usize, f64)> {
        let f = (pos - first) / step;
        let last = (n - 1) as f64;
        const EDGE: f64 = 1e-9;
        if !(f >= -EDGE && f <= last + EDGE) {
            return None;
        }
        if n == 1 {
            return Some((0, 0.0));
        }
        let f = f.clamp(0.0, last);
        let i = (f.floor() as usize).min(n - 2);
        Some((i, f - i as f64))
    }

    /// The interpolated value at (x, y), or `None` (see the type's documentation).
    pub fn at(&self, x: f64, y: f64) -> Option<f64> {
        let g = self.grid;
        let (ix, tx) = Self::axis(x, g.x(0), g.step_x as f64, g.nx)?;
        let (iy, ty) = Self::axis(y, g.y(0), g.step_y as f64, g.ny)?;
        let ix1 = (ix + 1).min(g.nx - 1);
        let iy1 = (iy + 1).min(g.ny - 1);
        let corners = [
            (ix, iy, (1.0 - tx) * (1.0 - ty)),
            (ix1, iy, tx * (1.0 - ty)),
            (ix, iy1, (1.0 - tx) * ty),
            (ix1, iy1, tx * ty),
        ];
        let (mut sum, mut weight) = (0.0, 0.0);
        for (cx, cy, w) in corners {
            if w == 0.0 {
                continue;
            }
            let q = self.values[cy * g.nx + cx];
            if q.is_finite() {
                sum += w * f64::from(q);
                weight += w;
            }
        }
        (weight >= MIN_WEIGHT).then(|| sum / weight)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridSpec;

    fn linear_field() -> (Grid, Vec<f32>) {
        let grid = Grid::new(&GridSpec::square(16, 8), 80, 64).unwrap();
        let values = (0..grid.len())
            .map(|k| {
                let (x, y) = (grid.x(k % grid.nx), grid.y(k / grid.nx));
                (0.5 + 0.25 * x - 0.125 * y) as f32
            })
            .collect();
        (grid, values)
    }

    #[test]
    fn bilinear_is_exact_for_a_linear_field_and_absent_outside() {
        let (grid, values) = linear_field();
        let s = Sampler::new(&grid, &values);
        for (x, y) in [(7.5, 7.5), (20.3, 11.9), (71.5, 55.5), (33.0, 40.25)] {
            let got = s.at(x, y).unwrap();
            assert!(
                (got - (0.5 + 0.25 * x - 0.125 * y)).abs() < 1e-5,
                "{x},{y}: {got}"
            );
        }
        assert!(s.at(7.0, 20.0).is_none());
        assert!(s.at(20.0, 56.0).is_none());
    }

    #[test]
    fn holes_renormalise_or_vanish() {
        let (grid, mut values) = linear_field();
        values[grid.nx + 1] = f32::NAN; // vector (1, 1) at x = 15.5, y = 15.5
        let s = Sampler::new(&grid, &values);
        assert!(s.at(15.5, 15.5).is_none());
        // A quarter of the weight on the hole: the rest is mixed with renormalised weights.
        let got = s.at(19.5, 19.5).unwrap();
        let (w, q) = (
            [0.25, 0.25, 0.25],
            [
                values[grid.nx + 2],
                values[2 * grid.nx + 1],
                values[2 * grid.nx + 2],
            ],
        );
        let want: f64 = w.iter().zip(q).map(|(w, q)| w * f64::from(q)).sum::<f64>() / 0.75;
        assert!((got - want).abs() < 1e-6);
    }

    #[test]
    fn unknown_quantity_names_the_choices() {
        let (grid, _) = linear_field();
        let f = VectorField::zeros(grid);
        let e = quantity(&f, "exy").unwrap_err().to_string();
        assert!(
            e.contains("no quantity 'exy'") && e.contains("u, v, mag"),
            "{e}"
        );
        let mut f = f;
        f.status[3] = Status::Median;
        let q = quantity(&f, "u").unwrap();
        assert!(q.values[3].is_nan() && q.values[2] == 0.0);
    }
}
