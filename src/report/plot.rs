//! Figures of the report: curves against one abscissa ([`crate::render::lineplot`]), one
//! stacked panel per quantity.

use crate::error::Result;
use crate::render::canvas::Canvas;
use crate::render::lineplot::{self, Series};

/// Figure width in pixels: large enough to read, small enough for the report's 5 MB.
const WIDTH: usize = 900;

/// A curve: its label, values and whether it is drawn dashed (exact values are).
pub struct Curve {
    pub label: String,
    pub values: Vec<f64>,
    pub dashed: bool,
}

impl Curve {
    pub fn solid(label: impl Into<String>, values: Vec<f64>) -> Self {
        Curve {
            label: label.into(),
            values,
            dashed: false,
        }
    }

    pub fn dashed(label: impl Into<String>, values: Vec<f64>) -> Self {
        Curve {
            dashed: true,
            ..Curve::solid(label, values)
        }
    }
}

/// Panels (title, curves) over the abscissa `x`.
pub fn lines(
    x: &[f64],
    x_title: &str,
    panels: Vec<(&str, Vec<Curve>)>,
    title: &str,
) -> Result<Canvas> {
    let panels: Vec<(String, Vec<Series>)> = panels
        .iter()
        .map(|(t, curves)| {
            let series = curves
                .iter()
                .map(|c| Series {
                    label: c.label.clone(),
                    values: &c.values,
                    dashed: c.dashed,
                })
                .collect();
            (t.to_string(), series)
        })
        .collect();
    lineplot::plot(x, x_title, &panels, title, WIDTH)
}

/// Counts of `values` in `bins` equal bins of [lo, hi) (values outside are not counted).
pub fn histogram(values: impl Iterator<Item = f64>, lo: f64, hi: f64, bins: usize) -> Vec<f64> {
    let mut counts = vec![0.0; bins];
    for v in values {
        let b = ((v - lo) / (hi - lo) * bins as f64).floor();
        if b >= 0.0 && (b as usize) < bins {
            counts[b as usize] += 1.0;
        }
    }
    counts
}

/// Centres of `bins` equal bins of [lo, hi).
pub fn bin_centres(lo: f64, hi: f64, bins: usize) -> Vec<f64> {
    (0..bins)
        .map(|b| lo + (b as f64 + 0.5) * (hi - lo) / bins as f64)
        .collect()
}
