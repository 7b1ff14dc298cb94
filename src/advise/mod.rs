//! The settings advisor: the user's own frame (its texture, contrast and quantisation) moved by
//! known fields, correlated with candidate settings, and each candidate's error against the
//! exact field measured, so that window, passes, pre-processing and sub-pixel fit are chosen
//! on the images they will measure rather than guessed (docs/advise.md).
//!
//! Frame B of each test pair is the frame warped by [`crate::synth::warp`]; the crops are at
//! most [`CROP_SIDE`] px square, so a 50-Mpixel frame is advised in seconds, and the seconds
//! per pair are extrapolated to the frame's (or region's) area.

pub mod candidates;

pub use candidates::{candidates, Candidate};

use crate::correlate::Engine;
use crate::error::{Error, Result};
use crate::field::{Status, VectorField};
use crate::grid::Roi;
use crate::image::Image;
use crate::pipeline::{PairSettings, Pipeline};
use crate::synth::warp;
use std::time::Instant;

/// Largest side of a crop (px).
pub const CROP_SIDE: usize = 512;

/// A candidate whose valid vectors are fewer than this fraction of those compared fails.
pub const MIN_VALID_FRACTION: f64 = 0.97;

/// What the advice is for.
#[derive(Clone, Debug, PartialEq)]
pub struct AdviseOptions {
    /// The region the PIV will measure (pixels of the frame); the whole frame when `None`.
    pub roi: Option<Roi>,
    /// The largest displacement expected between the frames of a pair (px).
    pub max_displacement: f64,
    /// The largest vector spacing acceptable (px); any when `None`.
    pub resolution: Option<f64>,
}

impl Default for AdviseOptions {
    fn default() -> Self {
        AdviseOptions {
            roi: None,
            max_displacement: 4.0,
            resolution: None,
        }
    }
}

impl AdviseOptions {
    pub fn check(&self) -> Result<()> {
        let m = self.max_displacement;
        if !(m.is_finite() && m > 0.0 && m <= 64.0) {
            return Err(Error::Settings(format!(
                "--max-displacement {m}: expected a number of pixels above 0 and at most 64"
            )));
        }
        if let Some(r) = self.resolution.filter(|r| !(r.is_finite() && *r >= 1.0)) {
            return Err(Error::Settings(format!(
                "--resolution {r}: expected a vector spacing of at least 1 px"
            )));
        }
        Ok(())
    }
}

/// One candidate's result over every test pair.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    pub candidate: Candidate,
    /// RMS length of the error vector over the valid vectors compared (px).
    pub rms_px: f64,
    /// RMS over the test pairs of each pair's mean error vector's length (px): the part of the
    /// error that averaging over vectors does not remove.
    pub bias_px: f64,
    /// Valid vectors among those compared.
    pub valid_fraction: f64,
    /// Vector spacing (px).
    pub step_px: usize,
    /// Seconds per pair at the size of the frame's region (measured on the crops, scaled by
    /// the area).
    pub seconds: f64,
}

impl Measured {
    /// Whether the candidate measured (nearly) every vector.
    pub fn usable(&self) -> bool {
        self.valid_fraction >= MIN_VALID_FRACTION && self.rms_px.is_finite()
    }
}

/// Every candidate's result and the recommendation.
#[derive(Clone, Debug, PartialEq)]
pub struct Advice {
    pub measured: Vec<Measured>,
    /// Index into `measured` of the most accurate usable candidate.
    pub recommended: Option<usize>,
    /// The crops of the frame the test pairs were made from.
    pub crops: Vec<Roi>,
    /// Test pairs per candidate.
    pub pairs: usize,
}

impl Advice {
    pub fn recommended(&self) -> Option<&Measured> {
        self.recommended.map(|k| &self.measured[k])
    }
}

/// A known displacement field in the frame's pixel coordinates.
pub type Flow = Box<dyn Fn(f64, f64) -> (f64, f64) + Sync>;

/// The advisor's fields over `region` for displacements up to `max` px: a translation with a
/// shear across the crop (every fractional displacement between 0.1 and 0.8 of `max` in u,
/// −0.55 to −0.05 of it in v, so the peak fit's locking is averaged over), a translation near
/// the largest displacement, and a small one.
pub fn flows(max: f64, region: Roi) -> Vec<Flow> {
    let xc = 0.5 * (region.x0 + region.x1) as f64;
    let yc = 0.5 * (region.y0 + region.y1) as f64;
    let hx = 0.5 * (region.x1 - region.x0) as f64;
    let hy = 0.5 * (region.y1 - region.y0) as f64;
    vec![
        Box::new(move |x, y| {
            (
                max * (0.45 + 0.35 * (y - yc) / hy),
                max * (-0.3 + 0.25 * (x - xc) / hx),
            )
        }),
        Box::new(move |_, _| (0.83 * max, -0.47 * max)),
        Box::new(move |_, _| (0.137 * max + 0.05, 0.291 * max - 0.03)),
    ]
}

/// Crops of at most [`CROP_SIDE`] px inside `roi` (the whole `width × height` frame when
/// `None`): one at its centre, or two at a third and two thirds of its diagonal when it holds
/// two side by side.
pub fn crops(width: usize, height: usize, roi: Option<Roi>) -> Result<Vec<Roi>> {
    let r = roi.unwrap_or(Roi {
        x0: 0,
        y0: 0,
        x1: width,
        y1: height,
    });
    if r.x1 > width || r.y1 > height || r.x0 >= r.x1 || r.y0 >= r.y1 {
        return Err(Error::Settings(format!(
            "--roi {},{},{},{} does not lie inside the {width}×{height} frame",
            r.x0, r.y0, r.x1, r.y1
        )));
    }
    let (rw, rh) = (r.x1 - r.x0, r.y1 - r.y0);
    let (cw, ch) = (rw.min(CROP_SIDE), rh.min(CROP_SIDE));
    let at = |fx: f64, fy: f64| {
        let x0 = r.x0 + ((fx * rw as f64 - 0.5 * cw as f64).max(0.0) as usize).min(rw - cw);
        let y0 = r.y0 + ((fy * rh as f64 - 0.5 * ch as f64).max(0.0) as usize).min(rh - ch);
        Roi {
            x0,
            y0,
            x1: x0 + cw,
            y1: y0 + ch,
        }
    };
    Ok(if rw >= 2 * cw || rh >= 2 * ch {
        vec![at(1.0 / 3.0, 1.0 / 3.0), at(2.0 / 3.0, 2.0 / 3.0)]
    } else {
        vec![at(0.5, 0.5)]
    })
}

/// A test pair: a crop of the frame, the crop warped by a known field, and that field.
struct TestPair {
    a: Image,
    b: Image,
    region: Roi,
    flow: Flow,
}

/// Frame A's crop `region`, and frame B warped by `flow` and quantised as the frame is.
fn test_pair(frame: &Image, region: Roi, flow: Flow) -> TestPair {
    let (w, h) = (region.x1 - region.x0, region.y1 - region.y0);
    let mut a = Image::zeros(w, h);
    for y in 0..h {
        a.data[y * w..(y + 1) * w].copy_from_slice(&frame.row(region.y0 + y)[region.x0..region.x1]);
    }
    let whole_levels = a.data.iter().all(|v| v.fract() == 0.0);
    let max = whole_levels.then(|| f64::from(frame.min_max().1));
    let b = warp::to_image(w, h, &warp::warp_region(frame, region, &flow), max);
    TestPair { a, b, region, flow }
}

/// Error sums of one field against its pair's flow, over the vectors at least `margin` px
/// from the crop's edges.
#[derive(Default)]
struct ErrorSums {
    compared: usize,
    valid: usize,
    sum: (f64, f64),
    sum_sq: f64,
}

fn errors(field: &VectorField, pair: &TestPair, margin: f64) -> ErrorSums {
    let g = &field.grid;
    let (w, h) = (pair.a.width as f64, pair.a.height as f64);
    let mut s = ErrorSums::default();
    for iy in 0..g.ny {
        for ix in 0..g.nx {
            let (x, y) = field.position(ix, iy);
            if x < margin || y < margin || x > w - 1.0 - margin || y > h - 1.0 - margin {
                continue;
            }
            s.compared += 1;
            let k = field.index(ix, iy);
            if field.status[k] != Status::Valid {
                continue;
            }
            let (u, v) = (pair.flow)(x + pair.region.x0 as f64, y + pair.region.y0 as f64);
            let (du, dv) = (f64::from(field.u[k]) - u, f64::from(field.v[k]) - v);
            if !(du.is_finite() && dv.is_finite()) {
                continue;
            }
            s.valid += 1;
            s.sum.0 += du;
            s.sum.1 += dv;
            s.sum_sq += du * du + dv * dv;
        }
    }
    s
}

/// Runs every candidate on test pairs made from `frame` and recommends the most accurate one
/// whose spacing meets the resolution. `settings_of` turns a candidate into the settings the
/// PIV command would run (the command line parses the candidate's own arguments), so what is
/// measured is what the recommended arguments run.
pub fn advise(
    engine: &dyn Engine,
    frame: &Image,
    options: &AdviseOptions,
    settings_of: &dyn Fn(&Candidate) -> Result<PairSettings>,
) -> Result<Advice> {
    options.check()?;
    let crops = crops(frame.width, frame.height, options.roi)?;
    let side = crops[0].x1 - crops[0].x0;
    let side = side.min(crops[0].y1 - crops[0].y0);
    let all = candidates(
        options.max_displacement,
        options.resolution,
        side / 3,
        options.roi,
    );
    if all.is_empty() {
        return Err(Error::Settings(format!(
            "no candidate settings: windows of at least {:.0} px (four times --max-displacement) \
             with a spacing of at most {} px do not fit a {side}-px crop of the region",
            4.0 * options.max_displacement,
            options.resolution.map_or("any".into(), |r| r.to_string())
        )));
    }
    let margin = all.iter().map(Candidate::largest_window).max().unwrap_or(0) as f64 / 2.0;
    let pairs: Vec<TestPair> = crops
        .iter()
        .flat_map(|&region| {
            flows(options.max_displacement, region)
                .into_iter()
                .map(move |flow| test_pair(frame, region, flow))
        })
        .collect();
    let region = options.roi.unwrap_or(Roi {
        x0: 0,
        y0: 0,
        x1: frame.width,
        y1: frame.height,
    });
    let area_ratio = ((region.x1 - region.x0) * (region.y1 - region.y0)) as f64
        / ((crops[0].x1 - crops[0].x0) * (crops[0].y1 - crops[0].y0)) as f64;
    let mut measured = Vec::with_capacity(all.len());
    for candidate in all {
        let on_crops = Candidate {
            roi: None,
            ..candidate.clone()
        };
        let pipeline = Pipeline::new(settings_of(&on_crops)?)?;
        let (mut total, mut bias_sq, mut seconds) = (ErrorSums::default(), 0.0, 0.0);
        for pair in &pairs {
            let start = Instant::now();
            let (field, _) = pipeline.process(engine, (&pair.a, &pair.b))?;
            seconds += start.elapsed().as_secs_f64();
            let e = errors(&field, pair, margin);
            if e.valid > 0 {
                let n = e.valid as f64;
                bias_sq += (e.sum.0 / n).powi(2) + (e.sum.1 / n).powi(2);
            }
            total.compared += e.compared;
            total.valid += e.valid;
            total.sum_sq += e.sum_sq;
        }
        let n = pairs.len() as f64;
        measured.push(Measured {
            step_px: candidate.step,
            rms_px: if total.valid > 0 {
                (total.sum_sq / total.valid as f64).sqrt()
            } else {
                f64::INFINITY
            },
            bias_px: (bias_sq / n).sqrt(),
            valid_fraction: total.valid as f64 / total.compared.max(1) as f64,
            seconds: seconds / n * area_ratio,
            candidate,
        });
    }
    let recommended = measured
        .iter()
        .enumerate()
        .filter(|(_, m)| m.usable())
        .min_by(|a, b| a.1.rms_px.total_cmp(&b.1.rms_px))
        .map(|(k, _)| k);
    Ok(Advice {
        measured,
        recommended,
        crops,
        pairs: pairs.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crops_lie_inside_the_region() {
        let one = crops(640, 360, None).unwrap();
        assert_eq!(one.len(), 1);
        assert_eq!((one[0].x1 - one[0].x0, one[0].y1 - one[0].y0), (512, 360));
        assert_eq!(one[0].x0, 64);
        let roi = Roi {
            x0: 100,
            y0: 50,
            x1: 3000,
            y1: 2000,
        };
        for c in crops(4000, 3000, Some(roi)).unwrap() {
            assert_eq!((c.x1 - c.x0, c.y1 - c.y0), (512, 512));
            assert!(c.x0 >= roi.x0 && c.x1 <= roi.x1 && c.y0 >= roi.y0 && c.y1 <= roi.y1);
        }
        assert!(crops(
            100,
            100,
            Some(Roi {
                x0: 0,
                y0: 0,
                x1: 120,
                y1: 50
            })
        )
        .is_err());
    }

    #[test]
    fn flows_stay_within_the_largest_displacement() {
        let region = Roi {
            x0: 10,
            y0: 20,
            x1: 522,
            y1: 400,
        };
        for flow in flows(5.0, region) {
            for (x, y) in [(10.0, 20.0), (521.0, 399.0), (10.0, 399.0), (266.0, 210.0)] {
                let (u, v) = flow(x, y);
                assert!(u.hypot(v) <= 5.0 && u != v, "{u} {v}");
            }
        }
    }
}
