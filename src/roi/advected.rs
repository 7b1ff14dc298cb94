//! A polygon that follows the model point by point: its vertices are material points tracked
//! through the increments (see [`crate::cumulative::Lagrangian`]), so it can outline a
//! deforming body of any shape, beyond the rectangle of TecPIV.

use super::polygon::Polygon;
use crate::cumulative::{Interpolation, Lagrangian, Track};
use crate::error::Result;
use crate::field::VectorField;

/// A polygon whose vertices move with the material.
#[derive(Clone, Debug)]
pub struct AdvectedPolygon {
    points: Lagrangian,
}

impl AdvectedPolygon {
    /// Follows `polygon`'s vertices; densify it first (see [`Polygon::densified`]) where its
    /// edges are long compared with the flow's variation.
    pub fn new(polygon: &Polygon) -> Self {
        AdvectedPolygon {
            points: Lagrangian::from_points(polygon.vertices().to_vec()),
        }
    }

    pub fn with_interpolation(mut self, interpolation: Interpolation) -> Self {
        self.points = self.points.with_interpolation(interpolation);
        self
    }

    /// Moves every vertex by the increment at its current position.
    pub fn advance(&mut self, increment: &VectorField) -> Result<()> {
        self.points.advance(increment)
    }

    /// The polygon now. Vertices that left the field stay where they were last seen.
    pub fn polygon(&self) -> Result<Polygon> {
        Polygon::new(self.points.positions().to_vec())
    }

    /// Per vertex, whether it is still followed.
    pub fn tracks(&self) -> &[Track] {
        self.points.tracks()
    }

    /// Per vector of the field's grid, true where it lies outside the polygon (to be masked).
    pub fn outside(&self, grid: &crate::grid::Grid) -> Result<Vec<bool>> {
        let p = self.polygon()?;
        Ok((0..grid.ny)
            .flat_map(|iy| (0..grid.nx).map(move |ix| (grid.x(ix), grid.y(iy))))
            .map(|(x, y)| !p.contains(x, y))
            .collect())
    }

    /// Masks the vectors of `field` outside the polygon; returns how many.
    pub fn apply(&self, field: &mut VectorField) -> Result<usize> {
        let which = self.outside(&field.grid)?;
        super::apply_mask(field, &which)
    }
}
