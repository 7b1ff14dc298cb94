//! The part of the image where a board-fitted calibration was measured: the convex hull of the
//! detected corners. Outside it a polynomial (or any fitted map) extrapolates, and its error
//! is unknown, so vectors there are counted and reported.

use super::Calibration;
use crate::field::VectorField;

/// Convex hull of `points` (image px), counter-clockwise in image axes, by the monotone chain.
pub fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in [p.clone(), p.iter().rev().copied().collect()] {
        let start = hull.len();
        for q in pass {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// Whether `p` lies inside or on the edge of the convex polygon `hull` (from [`convex_hull`]).
pub fn contains(hull: &[[f64; 2]], p: [f64; 2]) -> bool {
    if hull.len() < 3 {
        return false;
    }
    (0..hull.len()).all(|i| {
        let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
        (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= 0.0
    })
}

impl Calibration {
    /// How many vectors of the physical `field` sit, mapped back to the source image, outside
    /// the board area; `None` when the calibration records no area (a reference distance, or
    /// a file written before the area was stored).
    pub fn vectors_outside_board(&self, field: &VectorField) -> Option<usize> {
        let hull = self.board_area_px.as_ref()?;
        let (nx, ny) = (field.grid.nx, field.grid.ny);
        let outside = (0..ny)
            .flat_map(|iy| (0..nx).map(move |ix| (ix, iy)))
            .filter(|&(ix, iy)| {
                let (x, y) = field.position(ix, iy);
                !contains(hull, self.model.to_image([x, y]))
            })
            .count();
        Some(outside)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_a_grid_is_its_corners_and_contains_its_inside() {
        let pts: Vec<[f64; 2]> = (0..5)
            .flat_map(|j| (0..4).map(move |i| [10.0 + 7.5 * i as f64, 3.0 + 4.0 * j as f64]))
            .collect();
        let hull = convex_hull(&pts);
        assert_eq!(hull.len(), 4, "{hull:?}");
        for c in [[10.0, 3.0], [32.5, 3.0], [32.5, 19.0], [10.0, 19.0]] {
            assert!(hull.contains(&c), "{c:?} in {hull:?}");
        }
        assert!(contains(&hull, [20.0, 10.0]));
        assert!(contains(&hull, [10.0, 10.0]));
        assert!(!contains(&hull, [9.9, 10.0]));
        assert!(!contains(&hull, [20.0, 19.1]));
    }
}
