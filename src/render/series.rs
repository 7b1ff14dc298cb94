//! Figures of a series' frames: the cumulative displacement as arrows, Lagrangian quantities
//! drawn where the material points started or where they are now, and the pair a frame was
//! measured on.
//!
//! A series file stores Lagrangian quantities (u_lag, the finite strain, …) at the material
//! points' start positions, the grid points. Drawn at their start they belong over the first
//! frame; drawn where the points are now (start + (u_lag, v_lag)) they belong over the current
//! frame, the pair's second one.

use crate::cumulative::{strain, EULERIAN_NAMES, LAGRANGIAN_NAMES};
use crate::error::{Error, Result};
use crate::field::{Space, Status, VectorField};
use crate::output::Series;
use std::borrow::Cow;

/// Which displacement the arrows of a figure show.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VectorsOf {
    /// The pair's own displacement (u, v).
    #[default]
    Increment,
    /// The Eulerian cumulative displacement (u_eul, v_eul) at the fixed grid points.
    Eulerian,
    /// The Lagrangian cumulative displacement (u_lag, v_lag), tails at the points' start.
    Lagrangian,
}

impl VectorsOf {
    /// What the arrows are, for the reference arrow's label and the title.
    pub fn describe(self) -> &'static str {
        match self {
            VectorsOf::Increment => "displacement of the pair",
            VectorsOf::Eulerian => "Eulerian cumulative displacement",
            VectorsOf::Lagrangian => "Lagrangian cumulative displacement",
        }
    }

    fn components(self) -> Option<(&'static str, &'static str)> {
        match self {
            VectorsOf::Increment => None,
            VectorsOf::Eulerian => Some(("u_eul", "v_eul")),
            VectorsOf::Lagrangian => Some(("u_lag", "v_lag")),
        }
    }
}

/// Where a figure draws a Lagrangian quantity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Placement {
    /// At the material points' start positions (the grid), over the first frame.
    #[default]
    Start,
    /// Where the material points are now, over the current frame.
    Current,
}

impl Placement {
    /// The title's words for it.
    pub fn describe(self) -> &'static str {
        match self {
            Placement::Start => "at the material points' start (first frame)",
            Placement::Current => "where the material points are now (current frame)",
        }
    }
}

/// A quantity of material points (stored at their start positions).
pub fn is_lagrangian(name: &str) -> bool {
    LAGRANGIAN_NAMES.contains(&name) || strain::NAMES.contains(&name)
}

/// A cumulative quantity of a series: it carries its own NaN where it is undefined, and the
/// status of the pair's vector at that grid point says nothing about it.
pub fn is_cumulative(name: &str) -> bool {
    is_lagrangian(name) || EULERIAN_NAMES.contains(&name)
}

/// Names each field of `series` by its own pair for the titles — its frames (the file's
/// record, or none for a series that does not record them rather than the first pair's) — and
/// returns each frame's caption: which pair of how many, and the times of its two frames; no
/// captions for a single field (a one-frame file that records no start time).
pub fn name_pairs(series: &mut Series) -> Vec<String> {
    let n = series.fields.len();
    for (k, field) in series.fields.iter_mut().enumerate() {
        match series.pair_files.get(k) {
            Some(files) => field.provenance.input_files = files.to_vec(),
            None if n > 1 => field.provenance.input_files.clear(),
            None => {}
        }
    }
    let starts = |k: usize| series.start_times.get(k).copied().unwrap_or(f64::NAN);
    if n == 1 && !starts(0).is_finite() {
        return Vec::new();
    }
    let units = &series.time_units;
    (0..n)
        .map(|k| {
            let (t_a, t_b) = (starts(k), series.times[k]);
            if t_a.is_finite() {
                format!("pair {} of {n}, t = {t_a} → {t_b} {units}", k + 1)
            } else {
                format!("pair {} of {n}, t = {t_b} {units}", k + 1)
            }
        })
        .collect()
}

/// The field whose arrows a figure draws: `field` itself, or a copy whose u, v are a
/// cumulative displacement — valid where it is finite (and, Eulerian, no increment is missing
/// from the sum: those points are drawn as rejected), masked (not drawn) elsewhere.
pub fn arrow_field(field: &VectorField, of: VectorsOf) -> Result<Cow<'_, VectorField>> {
    let Some((u_name, v_name)) = of.components() else {
        return Ok(Cow::Borrowed(field));
    };
    let get = |name: &str| {
        field.extra(name).map(|e| e.values.clone()).ok_or_else(|| {
            Error::Settings(format!(
                "arrows of the {} need '{name}': a series file with cumulative fields \
                 ([output] cumulative = true)",
                of.describe()
            ))
        })
    };
    let (u, v) = (get(u_name)?, get(v_name)?);
    let missing = field
        .extra("eul_missing")
        .filter(|_| of == VectorsOf::Eulerian);
    let status = (0..field.len())
        .map(|k| {
            if !(u[k].is_finite() && v[k].is_finite()) {
                Status::Masked
            } else if missing.is_some_and(|m| m.values[k] != 0.0) {
                Status::NoCorrelation
            } else {
                Status::Valid
            }
        })
        .collect();
    Ok(Cow::Owned(VectorField {
        grid: field.grid,
        u,
        v,
        status,
        interpolated: vec![false; field.len()],
        snr: field.snr.clone(),
        peak_ratio: field.peak_ratio.clone(),
        extra: Vec::new(),
        delta_t: field.delta_t,
        provenance: field.provenance.clone(),
        space: field.space.clone(),
        stages: field.stages.clone(),
    }))
}

/// Values of material points drawn where the points are now, on the plot's pixels.
///
/// Each cell of the start grid whose four points are usable (finite value and displacement)
/// moves with its corners; it is split along its diagonal from the top-left point into two
/// triangles, and a plot pixel whose centre lies in a moved triangle gets the linear
/// interpolation of the triangle's three values there (exact for a quantity linear in the
/// start position and a motion linear in it). Pixels no moved cell covers have no sample.
pub struct MovedRaster {
    width: usize,
    values: Vec<f32>,
}

impl MovedRaster {
    /// The raster of `values` (one per grid point) over a plot `pw × ph` of the field's image.
    pub fn new(field: &VectorField, values: &[f32], pw: usize, ph: usize) -> Result<MovedRaster> {
        if field.space != Space::Pixels {
            return Err(Error::Settings(
                "drawing material points where they are now needs a series in pixels".into(),
            ));
        }
        let get = |name: &str| {
            field.extra(name).map(|e| &e.values[..]).ok_or_else(|| {
                Error::Settings(format!(
                    "'{name}' is missing: material points can only be drawn where they are \
                     now from a series file with cumulative fields"
                ))
            })
        };
        let (ul, vl) = (get("u_lag")?, get("v_lag")?);
        let g = &field.grid;
        let (sx, sy) = (
            g.image_width as f64 / pw as f64,
            g.image_height as f64 / ph as f64,
        );
        // Plot pixel coordinates (centre of pixel c at c) of point k where it is now.
        let now = |k: usize| -> Option<(f64, f64, f64)> {
            let (u, v, q) = (ul[k], vl[k], values[k]);
            (u.is_finite() && v.is_finite() && q.is_finite()).then(|| {
                let (ix, iy) = (k % g.nx, k / g.nx);
                let x = g.x(ix) + f64::from(u);
                let y = g.y(iy) + f64::from(v);
                ((x + 0.5) / sx - 0.5, (y + 0.5) / sy - 0.5, f64::from(q))
            })
        };
        let mut raster = MovedRaster {
            width: pw,
            values: vec![f32::NAN; pw * ph],
        };
        for iy in 0..g.ny.saturating_sub(1) {
            for ix in 0..g.nx.saturating_sub(1) {
                let k = iy * g.nx + ix;
                let corners = [now(k), now(k + 1), now(k + g.nx + 1), now(k + g.nx)];
                let [Some(a), Some(b), Some(c), Some(d)] = corners else {
                    continue;
                };
                raster.fill(a, b, c, ph);
                raster.fill(a, c, d, ph);
            }
        }
        Ok(raster)
    }

    /// Sets the pixels whose centres lie in triangle (a, b, c) to its linear interpolation.
    fn fill(&mut self, a: (f64, f64, f64), b: (f64, f64, f64), c: (f64, f64, f64), ph: usize) {
        let det = (b.0 - a.0) * (c.1 - a.1) - (c.0 - a.0) * (b.1 - a.1);
        if det.abs() < 1e-12 {
            return;
        }
        let lo = |p: f64, q: f64, r: f64| p.min(q).min(r).ceil().max(0.0) as usize;
        let hi = |p: f64, q: f64, r: f64, n: usize| {
            (p.max(q).max(r).floor()).min(n as f64 - 1.0).max(-1.0) as i64
        };
        let (c0, c1) = (lo(a.0, b.0, c.0), hi(a.0, b.0, c.0, self.width));
        let (r0, r1) = (lo(a.1, b.1, c.1), hi(a.1, b.1, c.1, ph));
        // A centre on a shared edge belongs to either triangle: both give the same value.
        let eps = 1e-9;
        for row in r0 as i64..=r1 {
            for col in c0 as i64..=c1 {
                let (x, y) = (col as f64, row as f64);
                let wb = ((x - a.0) * (c.1 - a.1) - (c.0 - a.0) * (y - a.1)) / det;
                let wc = ((b.0 - a.0) * (y - a.1) - (x - a.0) * (b.1 - a.1)) / det;
                let wa = 1.0 - wb - wc;
                if wa >= -eps && wb >= -eps && wc >= -eps {
                    let q = wa * a.2 + wb * b.2 + wc * c.2;
                    self.values[row as usize * self.width + col as usize] = q as f32;
                }
            }
        }
    }

    /// The value at plot pixel (col, row), if a moved cell covers it.
    pub fn at(&self, col: usize, row: usize) -> Option<f64> {
        let q = self.values[row * self.width + col];
        q.is_finite().then_some(f64::from(q))
    }
}
