//! Sampling a displacement field between its vectors, for points that do not sit on the grid
//! (tracked material points, polygon vertices, rectangle edges).
//!
//! Only usable vectors (valid or filled by replacement, finite) enter a stencil. Bilinear
//! weights of unusable corners are dropped and the rest renormalised, so one hole beside a
//! point does not stop it; bicubic (Keys, a = −½) needs its whole 4×4 stencil and falls back to
//! bilinear where it has not got it (edges, holes).

use crate::error::{Error, Result};
use crate::field::{Status, VectorField};
use crate::grid::Grid;
use serde::{Deserialize, Serialize};

/// How a field is sampled between vectors.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Interpolation {
    Bilinear,
    /// Keys' cubic convolution: exact for quadratics, third-order accurate.
    #[default]
    Bicubic,
}

/// What a field gives at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sample {
    /// Displacement (u, v) in pixels.
    Value(f64, f64),
    /// The point lies outside the rectangle spanned by the vector positions.
    Outside,
    /// No usable vector in the stencil; the status of the nearest vector says why.
    NoData(Status),
}

/// A field prepared for sampling.
pub struct Sampler<'a> {
    field: &'a VectorField,
    usable: Vec<bool>,
}

/// Whether vector `k` may enter a stencil.
pub fn usable(field: &VectorField, k: usize) -> bool {
    (field.status[k] == Status::Valid || field.interpolated[k])
        && field.u[k].is_finite()
        && field.v[k].is_finite()
}

/// Refuses a field whose arrays disagree with its grid (a corrupt per-pair file).
pub fn check_lengths(field: &VectorField) -> Result<()> {
    let n = field.grid.len();
    let lens = [
        field.u.len(),
        field.v.len(),
        field.status.len(),
        field.interpolated.len(),
    ];
    if n == 0 || lens.iter().any(|&l| l != n) {
        return Err(Error::Mismatch(format!(
            "field arrays {lens:?} do not match its {}×{} grid",
            field.grid.nx, field.grid.ny
        )));
    }
    Ok(())
}

/// Keys' cubic convolution weights for offsets −1, 0, 1, 2 at fraction t.
fn keys(t: f64) -> [f64; 4] {
    let (t2, t3) = (t * t, t * t * t);
    [
        0.5 * (-t3 + 2.0 * t2 - t),
        0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
        0.5 * (-3.0 * t3 + 4.0 * t2 + t),
        0.5 * (t3 - t2),
    ]
}

/// Cell index and fraction along one axis, for n vectors; None outside [0, n − 1].
fn cell(g: f64, n: usize) -> Option<(usize, f64)> {
    const EPS: f64 = 1e-9;
    if !(g >= -EPS && g <= (n - 1) as f64 + EPS) {
        return None;
    }
    if n == 1 {
        return Some((0, 0.0));
    }
    let i = (g.max(0.0).floor() as usize).min(n - 2);
    Some((i, (g - i as f64).clamp(0.0, 1.0)))
}

impl<'a> Sampler<'a> {
    pub fn new(field: &'a VectorField) -> Result<Self> {
        check_lengths(field)?;
        let usable = (0..field.len()).map(|k| usable(field, k)).collect();
        Ok(Sampler { field, usable })
    }

    /// Grid coordinates (fractional column, row) of pixel position (x, y).
    fn grid_coords(&self, x: f64, y: f64) -> (f64, f64) {
        let g = &self.field.grid;
        (
            (x - g.x(0)) / g.step_x as f64,
            (y - g.y(0)) / g.step_y as f64,
        )
    }

    /// The nearest point of the rectangle spanned by the vector positions.
    pub fn clamp(&self, x: f64, y: f64) -> (f64, f64) {
        let g = &self.field.grid;
        (
            x.clamp(g.x(0), g.x(g.nx - 1)),
            y.clamp(g.y(0), g.y(g.ny - 1)),
        )
    }

    /// The field at pixel position (x, y).
    pub fn sample(&self, x: f64, y: f64, interpolation: Interpolation) -> Sample {
        let g = &self.field.grid;
        let (gx, gy) = self.grid_coords(x, y);
        let (Some((ix, fx)), Some((iy, fy))) = (cell(gx, g.nx), cell(gy, g.ny)) else {
            return Sample::Outside;
        };
        if interpolation == Interpolation::Bicubic {
            if let Some(s) = self.bicubic(ix, iy, fx, fy) {
                return s;
            }
        }
        self.bilinear(ix, iy, fx, fy)
    }

    /// The bicubic value at each vector position of `grid` where [`Sampler::sample`] would
    /// interpolate bicubically (None elsewhere: outside, in the outermost cells, or anywhere
    /// when some vector is unusable), evaluated separably — along x for every row of the
    /// field, then along y — with four taps a point per axis instead of sixteen: for grids much
    /// finer than the field's.
    pub fn bicubic_on_grid(&self, grid: &Grid) -> Vec<Option<(f64, f64)>> {
        let g = &self.field.grid;
        if !self.usable.iter().all(|&u| u) {
            return vec![None; grid.len()];
        }
        let taps = |positions: Vec<f64>, first: f64, step: usize, n: usize| -> Vec<_> {
            positions
                .into_iter()
                .map(|p| {
                    let (c, t) = cell((p - first) / step as f64, n)?;
                    (c >= 1 && c + 2 < n).then(|| (c - 1, keys(t)))
                })
                .collect()
        };
        let cols = taps(
            (0..grid.nx).map(|i| grid.x(i)).collect(),
            g.x(0),
            g.step_x,
            g.nx,
        );
        let rows = taps(
            (0..grid.ny).map(|j| grid.y(j)).collect(),
            g.y(0),
            g.step_y,
            g.ny,
        );
        let along_x = |values: &[f32]| {
            let mut out = vec![0.0f64; g.ny * grid.nx];
            for (row, dst) in values.chunks_exact(g.nx).zip(out.chunks_exact_mut(grid.nx)) {
                for (d, &(c0, w)) in dst
                    .iter_mut()
                    .zip(&cols)
                    .filter_map(|(d, c)| Some((d, c.as_ref()?)))
                {
                    *d = (0..4).map(|a| w[a] * f64::from(row[c0 + a])).sum();
                }
            }
            out
        };
        let (ru, rv) = (along_x(&self.field.u), along_x(&self.field.v));
        let mut out = vec![None; grid.len()];
        for (j, &(r0, wy)) in rows
            .iter()
            .enumerate()
            .filter_map(|(j, r)| Some((j, r.as_ref()?)))
        {
            for (i, _) in cols.iter().enumerate().filter(|(_, c)| c.is_some()) {
                let at = |r: &[f64]| (0..4).map(|b| wy[b] * r[(r0 + b) * grid.nx + i]).sum();
                out[j * grid.nx + i] = Some((at(&ru), at(&rv)));
            }
        }
        out
    }

    fn bilinear(&self, ix: usize, iy: usize, fx: f64, fy: f64) -> Sample {
        let g = &self.field.grid;
        let (ix1, iy1) = ((ix + 1).min(g.nx - 1), (iy + 1).min(g.ny - 1));
        let corners = [
            (ix, iy, (1.0 - fx) * (1.0 - fy)),
            (ix1, iy, fx * (1.0 - fy)),
            (ix, iy1, (1.0 - fx) * fy),
            (ix1, iy1, fx * fy),
        ];
        let (mut su, mut sv, mut sw) = (0.0, 0.0, 0.0);
        for &(i, j, w) in &corners {
            let k = j * g.nx + i;
            if w > 0.0 && self.usable[k] {
                su += w * f64::from(self.field.u[k]);
                sv += w * f64::from(self.field.v[k]);
                sw += w;
            }
        }
        if sw > 1e-9 {
            Sample::Value(su / sw, sv / sw)
        } else {
            let (ni, nj) = (
                if fx < 0.5 { ix } else { ix1 },
                if fy < 0.5 { iy } else { iy1 },
            );
            Sample::NoData(self.field.status[nj * g.nx + ni])
        }
    }

    fn bicubic(&self, ix: usize, iy: usize, fx: f64, fy: f64) -> Option<Sample> {
        let g = &self.field.grid;
        if ix == 0 || iy == 0 || ix + 2 >= g.nx || iy + 2 >= g.ny {
            return None;
        }
        let (wx, wy) = (keys(fx), keys(fy));
        let (mut su, mut sv) = (0.0, 0.0);
        for (b, wyb) in wy.iter().enumerate() {
            let row = (iy + b - 1) * g.nx;
            for (a, wxa) in wx.iter().enumerate() {
                let k = row + ix + a - 1;
                if !self.usable[k] {
                    return None;
                }
                let w = wxa * wyb;
                su += w * f64::from(self.field.u[k]);
                sv += w * f64::from(self.field.v[k]);
            }
        }
        Some(Sample::Value(su, sv))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Grid, GridSpec};

    fn field_of(f: impl Fn(f64, f64) -> (f64, f64)) -> VectorField {
        let grid = Grid::new(&GridSpec::square(16, 8), 96, 80).unwrap();
        let mut field = VectorField::zeros(grid);
        for iy in 0..grid.ny {
            for ix in 0..grid.nx {
                let (u, v) = f(grid.x(ix), grid.y(iy));
                let k = field.index(ix, iy);
                field.u[k] = u as f32;
                field.v[k] = v as f32;
            }
        }
        field
    }

    fn value(s: Sample) -> (f64, f64) {
        match s {
            Sample::Value(u, v) => (u, v),
            other => panic!("expected a value, got {other:?}"),
        }
    }

    #[test]
    fn the_separable_bicubic_on_a_finer_grid_is_the_pointwise_one() {
        let f = field_of(|x, y| ((0.05 * x).sin() + 1e-3 * y * y, (0.07 * y).cos() * x * 1e-2));
        let s = Sampler::new(&f).unwrap();
        let fine = Grid::new(&GridSpec::square(3, 3), 96, 80).unwrap();
        let fast = s.bicubic_on_grid(&fine);
        let (mut inside, mut bicubic_points) = (0, 0);
        for (k, got) in fast.iter().enumerate() {
            let (x, y) = (fine.x(k % fine.nx), fine.y(k / fine.nx));
            let (gx, gy) = s.grid_coords(x, y);
            let bicubic = (1.0..(f.grid.nx - 2) as f64).contains(&gx)
                && (1.0..(f.grid.ny - 2) as f64).contains(&gy);
            bicubic_points += usize::from(bicubic);
            match (got, s.sample(x, y, Interpolation::Bicubic)) {
                (Some((u, v)), Sample::Value(eu, ev)) => {
                    assert!((u - eu).abs() < 1e-9 && (v - ev).abs() < 1e-9, "{x},{y}");
                    inside += 1;
                }
                (None, _) => assert!(!bicubic, "{x},{y} has a bicubic value"),
                (got, want) => panic!("{x},{y}: {got:?} vs {want:?}"),
            }
        }
        // Every point with a full 4 × 4 neighbourhood (7 × 5 of the 10 × 8 cells, about 30 %
        // of the fine grid) has its value.
        assert!(
            bicubic_points > fine.len() / 4 && inside >= bicubic_points,
            "{inside} values, {bicubic_points} bicubic points of {}",
            fine.len()
        );
    }

    #[test]
    fn bilinear_is_exact_for_linear_and_bicubic_for_quadratic_fields() {
        let lin = |x: f64, y: f64| (0.5 + 0.01 * x - 0.02 * y, -0.3 + 0.015 * y);
        let f = field_of(lin);
        let s = Sampler::new(&f).unwrap();
        for (x, y) in [(20.3, 17.9), (7.5, 7.5), (87.5, 71.5), (50.0, 40.25)] {
            let (u, v) = value(s.sample(x, y, Interpolation::Bilinear));
            let (eu, ev) = lin(x, y);
            assert!((u - eu).abs() < 1e-5 && (v - ev).abs() < 1e-5, "{x},{y}");
        }
        let quad = |x: f64, y: f64| (1e-3 * x * x, 2e-3 * x * y - 1e-3 * y * y);
        let f = field_of(quad);
        let s = Sampler::new(&f).unwrap();
        let (u, v) = value(s.sample(41.2, 37.7, Interpolation::Bicubic));
        let (eu, ev) = quad(41.2, 37.7);
        assert!((u - eu).abs() < 1e-5 && (v - ev).abs() < 1e-5);
        let (u, _) = value(s.sample(41.2, 37.7, Interpolation::Bilinear));
        assert!(
            (u - eu).abs() > 1e-3,
            "bilinear cannot follow the curvature"
        );
    }

    #[test]
    fn outside_and_holes() {
        let mut f = field_of(|_, _| (1.0, 2.0));
        let s = Sampler::new(&f).unwrap();
        assert_eq!(
            s.sample(7.4, 30.0, Interpolation::Bilinear),
            Sample::Outside
        );
        assert_eq!(
            s.sample(30.0, 71.6, Interpolation::Bicubic),
            Sample::Outside
        );
        // One unusable corner: the others carry the value; all four: no data.
        let x = f.grid.x(3) + 2.0;
        let y = f.grid.y(2) + 2.0;
        let hole = f.index(3, 2);
        f.status[hole] = Status::Median;
        let s = Sampler::new(&f).unwrap();
        assert_eq!(value(s.sample(x, y, Interpolation::Bicubic)), (1.0, 2.0));
        for (i, j) in [(4, 2), (3, 3), (4, 3)] {
            let k = f.index(i, j);
            f.status[k] = Status::Median;
        }
        let s = Sampler::new(&f).unwrap();
        assert_eq!(
            s.sample(x, y, Interpolation::Bilinear),
            Sample::NoData(Status::Median)
        );
    }
}
