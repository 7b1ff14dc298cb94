//! Polygons in pixel coordinates: the outline of a model, of a mask, of a region to follow.

use crate::error::{Error, Result};

/// A simple polygon; vertices (x, y) in pixels, in either orientation, not repeated at the end.
#[derive(Clone, Debug, PartialEq)]
pub struct Polygon {
    vertices: Vec<(f64, f64)>,
}

impl Polygon {
    /// At least three finite vertices.
    pub fn new(vertices: Vec<(f64, f64)>) -> Result<Self> {
        if vertices.len() < 3 {
            return Err(Error::Settings(format!(
                "a polygon needs at least 3 vertices, not {}",
                vertices.len()
            )));
        }
        if let Some((i, p)) = vertices
            .iter()
            .enumerate()
            .find(|(_, p)| !(p.0.is_finite() && p.1.is_finite()))
        {
            return Err(Error::Settings(format!(
                "polygon vertex {i} ({}, {}) is not finite",
                p.0, p.1
            )));
        }
        Ok(Polygon { vertices })
    }

    /// Parses `x0,y0;x1,y1;…` (pixels).
    pub fn parse(text: &str) -> Result<Self> {
        let bad = || {
            Error::Settings(format!(
                "polygon '{text}': expected x0,y0;x1,y1;x2,y2;… in pixels"
            ))
        };
        let vertices = text
            .split(';')
            .filter(|p| !p.trim().is_empty())
            .map(|p| {
                let mut it = p.split(',').map(|s| s.trim().parse::<f64>());
                match (it.next(), it.next(), it.next()) {
                    (Some(Ok(x)), Some(Ok(y)), None) => Ok((x, y)),
                    _ => Err(bad()),
                }
            })
            .collect::<Result<Vec<_>>>()?;
        Polygon::new(vertices)
    }

    pub fn vertices(&self) -> &[(f64, f64)] {
        &self.vertices
    }

    /// Enclosed area (shoelace), square pixels.
    pub fn area(&self) -> f64 {
        let n = self.vertices.len();
        let twice: f64 = (0..n)
            .map(|i| {
                let (a, b) = (self.vertices[i], self.vertices[(i + 1) % n]);
                a.0 * b.1 - b.0 * a.1
            })
            .sum();
        0.5 * twice.abs()
    }

    /// Whether (x, y) lies inside (even–odd rule; points on an edge may go either way).
    pub fn contains(&self, x: f64, y: f64) -> bool {
        let n = self.vertices.len();
        let mut inside = false;
        for i in 0..n {
            let (a, b) = (self.vertices[i], self.vertices[(i + n - 1) % n]);
            if (a.1 > y) != (b.1 > y) && x < a.0 + (y - a.1) * (b.0 - a.0) / (b.1 - a.1) {
                inside = !inside;
            }
        }
        inside
    }

    /// The same outline with vertices inserted so that no edge is longer than `max_edge` px:
    /// an advected polygon can then bend along its edges.
    pub fn densified(&self, max_edge: f64) -> Result<Polygon> {
        if !(max_edge.is_finite() && max_edge > 0.0) {
            return Err(Error::Settings(format!(
                "polygon edge length {max_edge} must be a positive number of pixels"
            )));
        }
        let n = self.vertices.len();
        let mut out = Vec::new();
        for i in 0..n {
            let (a, b) = (self.vertices[i], self.vertices[(i + 1) % n]);
            let pieces = ((b.0 - a.0).hypot(b.1 - a.1) / max_edge).ceil().max(1.0) as usize;
            out.extend((0..pieces).map(|k| {
                let t = k as f64 / pieces as f64;
                (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
            }));
        }
        Polygon::new(out)
    }

    /// (x0, y0, x1, y1) of the bounding box.
    pub fn bounds(&self) -> (f64, f64, f64, f64) {
        self.vertices.iter().fold(
            (
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ),
            |b, p| (b.0.min(p.0), b.1.min(p.1), b.2.max(p.0), b.3.max(p.1)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn area_and_inside_of_a_concave_polygon() {
        // An L: the unit square [0,4]² without [2,4]×[2,4].
        let p = Polygon::parse("0,0; 4,0; 4,2; 2,2; 2,4; 0,4").unwrap();
        assert_eq!(p.area(), 12.0);
        assert!(p.contains(1.0, 3.0) && p.contains(3.0, 1.0));
        assert!(!p.contains(3.0, 3.0) && !p.contains(-0.5, 1.0));
        assert_eq!(p.bounds(), (0.0, 0.0, 4.0, 4.0));
        assert!(Polygon::parse("0,0;1,1").is_err());
        assert!(Polygon::parse("0,0;1,x;2,2").is_err());
    }
}
