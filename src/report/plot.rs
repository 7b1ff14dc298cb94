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
    let panels: Vec<(String, Vec<Curve>)> = panels
        .into_iter()
        .map(|(t, curves)| (t.to_string(), curves))
        .collect();
    draw(x, x_title, &panels, title)
}

fn draw(x: &[f64], x_title: &str, panels: &[(String, Vec<Curve>)], title: &str) -> Result<Canvas> {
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
            (t.clone(), series)
        })
        .collect();
    lineplot::plot(x, x_title, &panels, title, WIDTH)
}

/// A figure assembled a panel at a time, so that a section states each curve on one line.
pub struct Plot {
    title: String,
    x: Vec<f64>,
    x_title: String,
    panels: Vec<(String, Vec<Curve>)>,
}

impl Plot {
    pub fn new(title: &str, x: Vec<f64>, x_title: &str) -> Self {
        Plot {
            title: title.into(),
            x,
            x_title: x_title.into(),
            panels: Vec::new(),
        }
    }

    /// Starts a panel: the curves added next are drawn in it.
    pub fn panel(&mut self, y_title: &str) {
        self.panels.push((y_title.into(), Vec::new()));
    }

    /// Adds a panel of `curves`.
    pub fn curves(&mut self, y_title: &str, curves: Vec<Curve>) {
        self.panels.push((y_title.into(), curves));
    }

    /// Adds `curve` to the last panel (a first one, untitled, where none was started).
    pub fn add(&mut self, curve: Curve) {
        if self.panels.is_empty() {
            self.panel("");
        }
        if let Some((_, curves)) = self.panels.last_mut() {
            curves.push(curve);
        }
    }

    pub fn canvas(&self) -> Result<Canvas> {
        draw(&self.x, &self.x_title, &self.panels, &self.title)
    }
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
