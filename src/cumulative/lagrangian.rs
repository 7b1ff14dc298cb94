//! Lagrangian tracking of material points: each increment is sampled at the points' current
//! positions (where the material is now, not where it started) and moves them on, so the
//! cumulative displacement follows the material through gradients, as the finite strain needs.
//!
//! A point that leaves the rectangle spanned by the vectors, or meets an increment with no
//! usable vector around it, stops where it was last known and is flagged with the pair at which
//! that happened; it is never dropped, so point k is always the k-th point given.

use super::sample::{check_lengths, Interpolation, Sample, Sampler};
use crate::error::{Error, Result};
use crate::field::{Status, VectorField};
use crate::grid::Grid;

/// Where a point's track stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Track {
    /// Followed through every increment so far.
    Tracking,
    /// Left the field at increment `pair` (0-based); not moved since.
    Left { pair: usize },
    /// Increment `pair` had no usable vector around the point, for the reason `status`.
    NoData { pair: usize, status: Status },
}

/// Material points advanced by one increment at a time.
#[derive(Clone, Debug)]
pub struct Lagrangian {
    /// The grid the points started on, when they did.
    grid: Option<Grid>,
    start: Vec<(f64, f64)>,
    pos: Vec<(f64, f64)>,
    path: Vec<f64>,
    track: Vec<Track>,
    increments: usize,
    interpolation: Interpolation,
    delta_t: Option<f64>,
}

impl Lagrangian {
    /// One point at every vector position of `grid`.
    pub fn on_grid(grid: &Grid) -> Self {
        let points = (0..grid.ny)
            .flat_map(|iy| (0..grid.nx).map(move |ix| (grid.x(ix), grid.y(iy))))
            .collect();
        let mut l = Lagrangian::from_points(points);
        l.grid = Some(*grid);
        l
    }

    /// Points at the given pixel positions (x, y).
    pub fn from_points(points: Vec<(f64, f64)>) -> Self {
        let n = points.len();
        Lagrangian {
            grid: None,
            start: points.clone(),
            pos: points,
            path: vec![0.0; n],
            track: vec![Track::Tracking; n],
            increments: 0,
            interpolation: Interpolation::default(),
            delta_t: Some(0.0),
        }
    }

    /// How increments are sampled between vectors (default bicubic).
    pub fn with_interpolation(mut self, interpolation: Interpolation) -> Self {
        self.interpolation = interpolation;
        self
    }

    /// Moves every tracked point by the increment sampled at its current position.
    pub fn advance(&mut self, increment: &VectorField) -> Result<()> {
        self.advance_measured(increment, &[])
    }

    /// As [`Lagrangian::advance`], with the displacements measured at the points' current
    /// positions ([`crate::correlate::points::measure_at_points`]) where `measured[k]` has one:
    /// interpolation between the increment's vectors misses a kink of the profile by about
    /// the slope's jump × step / 4 in every pair, which a point followed next to it sums up.
    /// `measured` is empty or has one entry per point; points without one sample the increment.
    pub fn advance_measured(
        &mut self,
        increment: &VectorField,
        measured: &[Option<(f64, f64)>],
    ) -> Result<()> {
        check_lengths(increment)?;
        if !measured.is_empty() && measured.len() != self.pos.len() {
            return Err(Error::Mismatch(format!(
                "{} displacements measured for {} material points",
                measured.len(),
                self.pos.len()
            )));
        }
        let sampler = Sampler::new(increment)?;
        let pair = self.increments;
        for (k, ((p, len), track)) in self
            .pos
            .iter_mut()
            .zip(&mut self.path)
            .zip(&mut self.track)
            .enumerate()
        {
            if *track != Track::Tracking {
                continue;
            }
            let sample = match measured.get(k).copied().flatten() {
                Some((u, v)) => Sample::Value(u, v),
                None => sampler.sample(p.0, p.1, self.interpolation),
            };
            match sample {
                Sample::Value(u, v) => {
                    p.0 += u;
                    p.1 += v;
                    *len += u.hypot(v);
                }
                Sample::Outside => *track = Track::Left { pair },
                Sample::NoData(status) => *track = Track::NoData { pair, status },
            }
        }
        self.delta_t = super::summed_time(self.delta_t, increment.delta_t);
        self.increments += 1;
        Ok(())
    }

    /// Number of increments applied.
    pub fn increments(&self) -> usize {
        self.increments
    }

    /// Starting positions (x, y), pixels.
    pub fn start(&self) -> &[(f64, f64)] {
        &self.start
    }

    /// Current positions (x, y), pixels.
    pub fn positions(&self) -> &[(f64, f64)] {
        &self.pos
    }

    /// Length of each point's path so far (sum of its step lengths), pixels.
    pub fn path_lengths(&self) -> &[f64] {
        &self.path
    }

    pub fn tracks(&self) -> &[Track] {
        &self.track
    }

    /// Cumulative displacement of each point, current minus starting position.
    pub fn displacements(&self) -> Vec<(f64, f64)> {
        self.pos
            .iter()
            .zip(&self.start)
            .map(|(p, s)| (p.0 - s.0, p.1 - s.1))
            .collect()
    }

    /// The cumulative displacement on the starting grid, with extra fields `path_length` and
    /// `tracked_pairs`. Points that left the field are `Masked` (outside the region measured);
    /// points that met no data carry that vector's status. Only for points made by
    /// [`Lagrangian::on_grid`].
    pub fn displacement_field(&self) -> Result<VectorField> {
        let grid = self.grid.ok_or_else(|| {
            Error::Settings(
                "a Lagrangian displacement field needs points that started on a grid".into(),
            )
        })?;
        let mut f = VectorField::zeros(grid);
        let mut tracked = Vec::with_capacity(grid.len());
        for (k, (d, track)) in self.displacements().iter().zip(&self.track).enumerate() {
            f.u[k] = d.0 as f32;
            f.v[k] = d.1 as f32;
            let (status, pairs) = match *track {
                Track::Tracking => (Status::Valid, self.increments),
                Track::Left { pair } => (Status::Masked, pair),
                Track::NoData { pair, status } => (status, pair),
            };
            f.status[k] = status;
            tracked.push(pairs as f32);
        }
        f.set_extra(
            "path_length",
            "px",
            "length of the material point's path",
            self.path.iter().map(|&x| x as f32).collect(),
        );
        f.set_extra(
            "tracked_pairs",
            "1",
            "pairs the point was followed through",
            tracked,
        );
        f.delta_t = self.delta_t.filter(|_| self.increments > 0);
        f.provenance.tool_version = crate::VERSION.to_string();
        f.provenance.engine = "cumulative".into();
        f.provenance.adapter = format!(
            "Lagrangian tracking of material points over {} increments ({:?} sampling)",
            self.increments, self.interpolation
        );
        Ok(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridSpec;

    fn uniform(grid: Grid, u: f32, v: f32) -> VectorField {
        let mut f = VectorField::zeros(grid);
        f.u.iter_mut().for_each(|x| *x = u);
        f.v.iter_mut().for_each(|x| *x = v);
        f
    }

    #[test]
    fn uniform_steps_add_and_leaving_points_are_flagged() {
        let grid = Grid::new(&GridSpec::square(16, 16), 96, 64).unwrap();
        let mut l = Lagrangian::on_grid(&grid);
        let inc = uniform(grid, 3.0, 4.0);
        for _ in 0..5 {
            l.advance(&inc).unwrap();
        }
        let f = l.displacement_field().unwrap();
        // The first point moves 5 × (3, 4) without leaving; the last row leaves at once.
        assert_eq!((f.u[0], f.v[0], f.status[0]), (15.0, 20.0, Status::Valid));
        assert_eq!(f.extra("path_length").unwrap().values[0], 25.0);
        let last = grid.len() - 1;
        assert_eq!(l.tracks()[last], Track::Left { pair: 1 });
        assert_eq!((f.u[last], f.status[last]), (3.0, Status::Masked));
        assert_eq!(f.extra("tracked_pairs").unwrap().values[last], 1.0);
        assert_eq!(l.positions().len(), grid.len());
    }

    #[test]
    fn no_data_stops_a_point_and_given_points_have_no_grid_field() {
        let grid = Grid::new(&GridSpec::square(16, 16), 64, 64).unwrap();
        let mut inc = uniform(grid, 1.0, 0.0);
        inc.status.iter_mut().for_each(|s| *s = Status::Median);
        let mut l = Lagrangian::from_points(vec![(20.0, 20.0)]);
        l.advance(&inc).unwrap();
        assert_eq!(
            l.tracks()[0],
            Track::NoData {
                pair: 0,
                status: Status::Median
            }
        );
        assert_eq!(l.positions()[0], (20.0, 20.0));
        assert!(l.displacement_field().is_err());
    }
}
