//! Displacement arrows over the figure: every k-th vector in each direction (k chosen so the
//! arrows stay legible at the figure's size), scaled so that a typical long arrow spans most of
//! the distance between arrows, and a reference arrow that says what a length means.
//!
//! Valid vectors are black arrows whose tail sits at the vector's position; vectors filled by
//! replacement are magenta arrows; rejected and uncorrelated vectors are magenta crosses (their
//! displacement is not drawn); masked vectors are left out.

use super::canvas::{Canvas, Rgb, BLACK};
use super::sample::usable;
use crate::field::{Status, VectorField};

/// Colour of interpolated arrows and of the crosses of rejected vectors.
pub const FLAGGED: Rgb = [220, 0, 220];

/// Which vectors are drawn and how long they are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VectorPlan {
    /// Every `stride.0`-th column and `stride.1`-th row of vectors, starting at `offset`.
    pub stride: (usize, usize),
    pub offset: (usize, usize),
    /// Figure pixels per pixel of displacement.
    pub scale: f64,
    /// Figure pixels between neighbouring drawn arrows along x.
    pub spacing: f64,
}

/// Quantile of the drawn magnitudes that sets the arrow scale.
pub const LENGTH_QUANTILE: f64 = 0.95;

impl VectorPlan {
    /// About `across` arrows across the plot; `fig_per_px` figure pixels per image pixel.
    /// The scale makes the [`LENGTH_QUANTILE`] magnitude 90 % of the spacing.
    pub fn new(field: &VectorField, across: usize, fig_per_px: f64) -> VectorPlan {
        let g = &field.grid;
        let sx = g.nx.div_ceil(across.max(1)).max(1);
        let sy = ((sx * g.step_x) as f64 / g.step_y as f64).round().max(1.0) as usize;
        let offset = (((g.nx - 1) % sx) / 2, ((g.ny - 1) % sy) / 2);
        let spacing = (sx * g.step_x) as f64 * fig_per_px;
        let mut plan = VectorPlan {
            stride: (sx, sy),
            offset,
            scale: 1.0,
            spacing,
        };
        let typical = plan.typical_magnitude(field);
        plan.scale = if typical > 0.0 {
            0.9 * spacing / typical
        } else {
            spacing
        };
        plan
    }

    /// Indices of the vectors drawn.
    pub fn indices<'a>(&'a self, field: &'a VectorField) -> impl Iterator<Item = usize> + 'a {
        let g = &field.grid;
        (self.offset.1..g.ny)
            .step_by(self.stride.1)
            .flat_map(move |iy| {
                (self.offset.0..g.nx)
                    .step_by(self.stride.0)
                    .map(move |ix| iy * g.nx + ix)
            })
    }

    /// The [`LENGTH_QUANTILE`] of the magnitudes of the usable drawn vectors (0 if none).
    pub fn typical_magnitude(&self, field: &VectorField) -> f64 {
        let mut m: Vec<f64> = self
            .indices(field)
            .filter(|&k| usable(field, k))
            .map(|k| f64::from(field.u[k]).hypot(f64::from(field.v[k])))
            .collect();
        if m.is_empty() {
            return 0.0;
        }
        m.sort_unstable_by(f64::total_cmp);
        let rank = ((LENGTH_QUANTILE * m.len() as f64).ceil() as usize).clamp(1, m.len()) - 1;
        m[rank]
    }
}

/// The 1, 2 or 5 × 10^k nearest (in ratio) to `x` > 0.
pub fn round_125(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    let m = x / p;
    let nice = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .min_by(|a, b| (m / a).ln().abs().total_cmp(&(m / b).ln().abs()))
        .unwrap_or(1.0);
    nice * p
}

/// An arrow from (x, y) by (dx, dy) figure pixels with a filled head.
pub fn arrow(canvas: &mut Canvas, x: f32, y: f32, dx: f32, dy: f32, width: f32, c: Rgb) {
    let len = dx.hypot(dy);
    if len < 0.5 {
        canvas.fill_rect(x - width / 2.0, y - width / 2.0, width, width, c);
        return;
    }
    let (ux, uy) = (dx / len, dy / len);
    let head = (0.35 * len).min(4.0 * width + 3.0);
    let half = 0.45 * head;
    let (bx, by) = (x + dx - ux * head, y + dy - uy * head);
    canvas.polyline(&[(x, y), (bx + ux * 0.5, by + uy * 0.5)], width, c);
    canvas.polygon(
        &[
            (x + dx, y + dy),
            (bx - uy * half, by + ux * half),
            (bx + uy * half, by - ux * half),
        ],
        c,
    );
}

/// Draws the planned vectors; `to_fig` maps image coordinates to figure coordinates.
pub fn draw(
    canvas: &mut Canvas,
    field: &VectorField,
    plan: &VectorPlan,
    to_fig: impl Fn(f64, f64) -> (f32, f32),
    width: f32,
) {
    let g = &field.grid;
    let cross = (0.2 * plan.spacing).clamp(2.0, 6.0) as f32;
    for k in plan.indices(field) {
        let (x, y) = to_fig(g.x(k % g.nx), g.y(k / g.nx));
        if usable(field, k) {
            let colour = if field.status[k] == Status::Valid {
                BLACK
            } else {
                FLAGGED
            };
            let s = plan.scale as f32;
            arrow(canvas, x, y, field.u[k] * s, field.v[k] * s, width, colour);
        } else if field.status[k] != Status::Masked {
            canvas.polyline(
                &[(x - cross, y - cross), (x + cross, y + cross)],
                width,
                FLAGGED,
            );
            canvas.polyline(
                &[(x - cross, y + cross), (x + cross, y - cross)],
                width,
                FLAGGED,
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Grid, GridSpec};

    #[test]
    fn subsampling_and_scale() {
        let grid = Grid::new(&GridSpec::square(128, 32), 8688, 5792).unwrap();
        assert_eq!(grid.len(), 47_704);
        let mut f = VectorField::zeros(grid);
        for (k, u) in f.u.iter_mut().enumerate() {
            *u = (k % 100) as f32 / 10.0; // magnitudes 0 … 9.9
        }
        // 2000 px wide figure of an 8688 px image, 60 arrows across.
        let plan = VectorPlan::new(&f, 60, 2000.0 / 8688.0);
        assert_eq!(plan.stride, (5, 5));
        assert!(plan.indices(&f).count() <= 54 * 36);
        let typical = plan.typical_magnitude(&f);
        assert!((plan.scale * typical - 0.9 * plan.spacing).abs() < 1e-9);
        assert_eq!(round_125(0.0031), 0.002);
        assert_eq!(round_125(3.9), 5.0);
        assert_eq!(round_125(6.5), 5.0);
        assert_eq!(round_125(8.0), 10.0);
    }
}
