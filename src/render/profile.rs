//! Profiles along a segment (as in the TecPIV paper's figures): quantities sampled at evenly
//! spaced points with the figure's bilinear [`Sampler`], written as CSV and plotted, with the
//! exact field of a synthetic case beside them when one is given.
//!
//! CSV: one header line `s,x,y,<q>…[,<q>_exact…]`, one line per sample; s is the distance from
//! the start in pixels, x and y the image coordinates in pixels; values in the quantity's units
//! (see the field), `NaN` where there is no sample.

use super::exact::{exact_value, field_dt, unit_factor};
use super::figure::scale_from_provenance;
use super::lineplot::{self, Series};
use super::sample::{quantity, Sampler};
use crate::error::{Error, Result};
use crate::field::VectorField;
use crate::image_io::atomic::write_atomically;
use crate::synth::Flow;
use std::io::Write;
use std::path::Path;

/// Where to sample and what.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfileSettings {
    /// Start and end of the segment, image pixels (x right, y down).
    pub from: (f64, f64),
    pub to: (f64, f64),
    /// Quantities, one panel each.
    pub show: Vec<String>,
    /// Number of samples, both ends included (≥ 2).
    pub samples: usize,
    /// A synthetic flow whose exact values are added.
    pub exact: Option<Flow>,
    /// Plot width in pixels.
    pub width: usize,
}

impl Default for ProfileSettings {
    fn default() -> Self {
        ProfileSettings {
            from: (0.0, 0.0),
            to: (1.0, 0.0),
            show: vec!["v".into()],
            samples: 200,
            exact: None,
            width: 1200,
        }
    }
}

/// One sampled quantity.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfileColumn {
    pub name: String,
    pub units: String,
    pub values: Vec<f64>,
    /// Exact values when a flow was given and the quantity has an exact counterpart in the
    /// field's units.
    pub exact: Option<Vec<f64>>,
}

/// Samples along the segment.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    pub s: Vec<f64>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub columns: Vec<ProfileColumn>,
    pub from: (f64, f64),
    pub to: (f64, f64),
}

/// Samples `settings.show` along the segment.
pub fn profile(field: &VectorField, settings: &ProfileSettings) -> Result<Profile> {
    let (a, b) = (settings.from, settings.to);
    if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) || a == b {
        return Err(Error::Settings(format!(
            "profile from {},{} to {},{}: need two different finite points",
            a.0, a.1, b.0, b.1
        )));
    }
    if !(2..=1_000_000).contains(&settings.samples) {
        return Err(Error::Settings(format!(
            "{} samples: need 2 to 1000000",
            settings.samples
        )));
    }
    if settings.show.is_empty() {
        return Err(Error::Settings("no quantity to profile".into()));
    }
    let n = settings.samples;
    let length = (b.0 - a.0).hypot(b.1 - a.1);
    let t: Vec<f64> = (0..n).map(|i| i as f64 / (n - 1) as f64).collect();
    let x: Vec<f64> = t.iter().map(|t| a.0 + t * (b.0 - a.0)).collect();
    let y: Vec<f64> = t.iter().map(|t| a.1 + t * (b.1 - a.1)).collect();
    let s: Vec<f64> = t.iter().map(|t| t * length).collect();
    let (dt, mm) = (field_dt(field), scale_from_provenance(field));
    let mut columns = Vec::new();
    for name in &settings.show {
        let q = quantity(field, name)?;
        let sampler = Sampler::new(&field.grid, &q.values);
        let values = x
            .iter()
            .zip(&y)
            .map(|(&x, &y)| sampler.at(x, y).unwrap_or(f64::NAN))
            .collect();
        let exact = settings.exact.as_ref().and_then(|flow| {
            let factor = unit_factor(&q.units, dt, mm)?;
            x.iter()
                .zip(&y)
                .map(|(&x, &y)| exact_value(flow, name, x, y).map(|v| v * factor))
                .collect::<Option<Vec<f64>>>()
        });
        columns.push(ProfileColumn {
            name: q.name,
            units: q.units,
            values,
            exact,
        });
    }
    if columns.iter().all(|c| c.values.iter().all(|v| v.is_nan())) {
        return Err(Error::Settings(format!(
            "profile from {},{} to {},{}: no sample falls on the field (the line lies outside \
             its vectors, or on none that has a value); positions are in the field's \
             coordinates ({})",
            a.0,
            a.1,
            b.0,
            b.1,
            field.length_unit()
        )));
    }
    Ok(Profile {
        s,
        x,
        y,
        columns,
        from: a,
        to: b,
    })
}

/// Writes the samples as CSV (atomically).
pub fn write_csv(profile: &Profile, path: &Path) -> Result<()> {
    write_atomically(path, |w| {
        let io = |e| Error::io(path, e);
        let mut header = vec!["s".to_string(), "x".into(), "y".into()];
        header.extend(profile.columns.iter().map(|c| c.name.clone()));
        header.extend(
            profile
                .columns
                .iter()
                .filter(|c| c.exact.is_some())
                .map(|c| format!("{}_exact", c.name)),
        );
        writeln!(w, "{}", header.join(",")).map_err(io)?;
        for i in 0..profile.s.len() {
            let mut row = vec![num(profile.s[i]), num(profile.x[i]), num(profile.y[i])];
            row.extend(profile.columns.iter().map(|c| num(c.values[i])));
            row.extend(
                profile
                    .columns
                    .iter()
                    .filter_map(|c| c.exact.as_ref().map(|e| num(e[i]))),
            );
            writeln!(w, "{}", row.join(",")).map_err(io)?;
        }
        Ok(())
    })
}

/// Shortest text that reads back as the same f64; `NaN` for no value.
fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        "NaN".into()
    }
}

/// Samples, writes the CSV and the PNG plot (one panel per quantity).
pub fn write_profile(
    field: &VectorField,
    settings: &ProfileSettings,
    csv: &Path,
    png: &Path,
) -> Result<Profile> {
    let p = profile(field, settings)?;
    write_csv(&p, csv)?;
    let panels: Vec<(String, Vec<Series>)> = p
        .columns
        .iter()
        .map(|c| {
            let mut series = vec![Series {
                label: "measured".into(),
                values: &c.values,
                dashed: false,
            }];
            if let Some(e) = &c.exact {
                series.push(Series {
                    label: "exact".into(),
                    values: e,
                    dashed: true,
                });
            }
            let title = if c.units.is_empty() {
                c.name.clone()
            } else {
                format!("{} [{}]", c.name, c.units)
            };
            (title, series)
        })
        .collect();
    let title = format!(
        "profile from ({}, {}) to ({}, {}) px, {} samples",
        p.from.0,
        p.from.1,
        p.to.0,
        p.to.1,
        p.s.len()
    );
    let canvas = lineplot::plot(
        &p.s,
        "distance along the profile s [px]",
        &panels,
        &title,
        settings.width,
    )?;
    canvas.write_png(png, &title)?;
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Grid, GridSpec};

    #[test]
    fn samples_follow_the_segment() {
        let grid = Grid::new(&GridSpec::square(16, 8), 96, 64).unwrap();
        let mut f = VectorField::zeros(grid);
        for k in 0..f.len() {
            f.v[k] = (grid.x(k % grid.nx) * 0.5) as f32;
        }
        let settings = ProfileSettings {
            from: (10.0, 20.0),
            to: (80.0, 20.0),
            samples: 8,
            ..ProfileSettings::default()
        };
        let p = profile(&f, &settings).unwrap();
        assert_eq!(p.s.len(), 8);
        assert_eq!(p.s[7], 70.0);
        for (x, v) in p.x.iter().zip(&p.columns[0].values) {
            assert!((v - 0.5 * x).abs() < 1e-5);
        }
        let bad = ProfileSettings {
            to: (10.0, 20.0),
            ..settings
        };
        assert!(profile(&f, &bad).is_err());
    }
}
