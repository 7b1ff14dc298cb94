//! A rectangular region of interest that follows the model (TecPIV §3.3): each edge moves
//! with the mean displacement normal to it, sampled along the edge, so a box drawn around a
//! sand wedge shortens and thickens with it while staying a rectangle.

use crate::cumulative::{Interpolation, Sample, Sampler};
use crate::error::{Error, Result};
use crate::field::VectorField;
use crate::grid::{Grid, Roi};

/// An axis-aligned rectangle [x0, x1] × [y0, y1] in pixel coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct AdvectedRect {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
    interpolation: Interpolation,
    /// Edge moves skipped because no usable vector lay along the edge.
    stalled: usize,
}

impl AdvectedRect {
    pub fn new(x0: f64, y0: f64, x1: f64, y1: f64) -> Result<Self> {
        if !([x0, y0, x1, y1].iter().all(|v| v.is_finite()) && x0 < x1 && y0 < y1) {
            return Err(Error::Settings(format!(
                "rectangle [{x0}, {x1}] × [{y0}, {y1}] must be finite with x0 < x1 and y0 < y1"
            )));
        }
        Ok(AdvectedRect {
            x0,
            y0,
            x1,
            y1,
            interpolation: Interpolation::default(),
            stalled: 0,
        })
    }

    /// The rectangle covering the pixels of `roi` (pixel edges at ±½ around centres).
    pub fn from_roi(roi: &Roi) -> Result<Self> {
        AdvectedRect::new(
            roi.x0 as f64 - 0.5,
            roi.y0 as f64 - 0.5,
            roi.x1 as f64 - 0.5,
            roi.y1 as f64 - 0.5,
        )
    }

    pub fn with_interpolation(mut self, interpolation: Interpolation) -> Self {
        self.interpolation = interpolation;
        self
    }

    /// How many edge moves were skipped for want of data.
    pub fn stalled(&self) -> usize {
        self.stalled
    }

    /// Moves every edge by the mean normal displacement of `increment` along it. Edges outside
    /// the vector grid use the nearest vectors.
    pub fn advance(&mut self, increment: &VectorField) -> Result<()> {
        let s = Sampler::new(increment)?;
        let g = &increment.grid;
        let spacing = g.step_x.min(g.step_y) as f64;
        let (x0, y0, x1, y1) = (self.x0, self.y0, self.x1, self.y1);
        // (start, end, use u?) for left, right, top, bottom.
        let edges = [
            ((x0, y0), (x0, y1), true),
            ((x1, y0), (x1, y1), true),
            ((x0, y0), (x1, y0), false),
            ((x0, y1), (x1, y1), false),
        ];
        let mut moves = [None; 4];
        for (m, &(a, b, along_x)) in moves.iter_mut().zip(&edges) {
            *m = mean_normal(&s, a, b, along_x, spacing, self.interpolation);
        }
        let mut apply = |edge: &mut f64, m: Option<f64>| match m {
            Some(d) => *edge += d,
            None => self.stalled += 1,
        };
        let (mut nx0, mut nx1, mut ny0, mut ny1) = (x0, x1, y0, y1);
        apply(&mut nx0, moves[0]);
        apply(&mut nx1, moves[1]);
        apply(&mut ny0, moves[2]);
        apply(&mut ny1, moves[3]);
        if !(nx0 < nx1 && ny0 < ny1) {
            return Err(Error::Mismatch(format!(
                "advected rectangle collapsed to [{nx0}, {nx1}] × [{ny0}, {ny1}]"
            )));
        }
        (self.x0, self.x1, self.y0, self.y1) = (nx0, nx1, ny0, ny1);
        Ok(())
    }

    /// Whether (x, y) lies inside.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        (self.x0..=self.x1).contains(&x) && (self.y0..=self.y1).contains(&y)
    }

    /// Per vector of `grid`, true where it lies outside (to be masked).
    pub fn outside(&self, grid: &Grid) -> Vec<bool> {
        (0..grid.ny)
            .flat_map(|iy| (0..grid.nx).map(move |ix| (grid.x(ix), grid.y(iy))))
            .map(|(x, y)| !self.contains(x, y))
            .collect()
    }

    /// Masks the vectors of `field` outside the rectangle; returns how many.
    pub fn apply(&self, field: &mut VectorField) -> Result<usize> {
        let which = self.outside(&field.grid);
        super::apply_mask(field, &which)
    }

    /// The pixels whose centres lie inside, clipped to a `width × height` image: the region of
    /// interest for the next pair.
    pub fn to_roi(&self, width: usize, height: usize) -> Result<Roi> {
        let lo = |v: f64| v.ceil().max(0.0) as usize;
        let hi = |v: f64, n: usize| ((v.floor() + 1.0).max(0.0) as usize).min(n);
        let roi = Roi {
            x0: lo(self.x0),
            y0: lo(self.y0),
            x1: hi(self.x1, width),
            y1: hi(self.y1, height),
        };
        if roi.x0 >= roi.x1 || roi.y0 >= roi.y1 {
            return Err(Error::Settings(format!(
                "advected rectangle [{}, {}] × [{}, {}] holds no pixel of the {width}×{height} image",
                self.x0, self.x1, self.y0, self.y1
            )));
        }
        Ok(roi)
    }
}

/// Mean of u (`along_x`) or v along segment a–b (midpoint rule, two samples per grid step),
/// samples clamped to the grid.
fn mean_normal(
    s: &Sampler,
    a: (f64, f64),
    b: (f64, f64),
    along_x: bool,
    spacing: f64,
    interpolation: Interpolation,
) -> Option<f64> {
    let len = (b.0 - a.0).hypot(b.1 - a.1);
    let n = ((2.0 * len / spacing).ceil() as usize).max(1);
    let (mut sum, mut count) = (0.0, 0usize);
    for i in 0..n {
        let t = (i as f64 + 0.5) / n as f64;
        let (x, y) = s.clamp(a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
        if let Sample::Value(u, v) = s.sample(x, y, interpolation) {
            sum += if along_x { u } else { v };
            count += 1;
        }
    }
    (count > 0).then(|| sum / count as f64)
}
