//! Validation of a raw displacement field: an ordered list of filters, each of which may reject
//! vectors that are still valid by setting their [`Status`] (DESIGN §2: 2 min/max, 3 global std,
//! 4 normalised median, 5 SNR or peak ratio).
//!
//! Only valid vectors are tested and only valid vectors serve as neighbours or enter statistics:
//! masked, already rejected and uncorrelated vectors never do. A vector marked valid whose u or
//! v is not finite is first demoted to [`Status::NoCorrelation`], because nothing was measured.

mod global_std;
mod median;
mod minmax;
mod snr;

pub(crate) use median::median_in_place;
pub use median::{noise_level, scatter_level, MedianCombine};

use crate::error::{Error, Result};
use crate::field::{Status, VectorField};
use serde::{Deserialize, Serialize};
use std::fmt;

/// One filter and its parameters. Filters run in the order of [`ValidationSettings::filters`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "filter", rename_all = "snake_case", deny_unknown_fields)]
pub enum Filter {
    /// Rejects vectors outside umin ≤ u ≤ umax, vmin ≤ v ≤ vmax (pixels; TecPIV eq. 4).
    MinMax {
        umin: f64,
        umax: f64,
        vmin: f64,
        vmax: f64,
    },
    /// Rejects vectors with |u − ū| > k·σu or |v − v̄| > k·σv over the valid vectors (eq. 5).
    GlobalStd {
        #[serde(default = "default_std_k")]
        k: f64,
    },
    /// Normalised median test (Westerweel & Scarano 2005, eq. 6) on a (2·radius+1)² neighbourhood.
    NormalisedMedian {
        /// 1, 2 or 3: 3×3, 5×5 or 7×7 neighbourhoods.
        #[serde(default = "default_radius")]
        radius: usize,
        /// Acceptable fluctuation level in pixels (ε), which keeps the test from rejecting
        /// vectors in perfectly uniform regions where the median residual is zero; a floor,
        /// raised to the field's measured residual noise ([`noise_level`]) where that is higher.
        #[serde(default = "default_epsilon")]
        epsilon: f64,
        #[serde(default = "default_threshold")]
        threshold: f64,
        /// Maximum passes; each tests the survivors of the previous one and rejects the worst
        /// failing vector of each neighbourhood. Stops early when a pass rejects nothing.
        #[serde(default = "default_iterations")]
        iterations: usize,
        #[serde(default)]
        combine: MedianCombine,
    },
    /// Rejects vectors whose correlation SNR (TecPIV eq. 2) is below `min` (or not finite).
    Snr { min: f64 },
    /// Rejects vectors whose first-to-second peak ratio is below `min` (or not finite).
    PeakRatio { min: f64 },
}

fn default_std_k() -> f64 {
    2.0
}
fn default_radius() -> usize {
    1
}
fn default_epsilon() -> f64 {
    0.1
}
fn default_threshold() -> f64 {
    2.0
}
fn default_iterations() -> usize {
    10
}

impl Filter {
    /// The normalised median test with the defaults of the literature: 3×3, ε = 0.1, threshold 2.
    pub fn median_default() -> Self {
        Filter::NormalisedMedian {
            radius: default_radius(),
            epsilon: default_epsilon(),
            threshold: default_threshold(),
            iterations: default_iterations(),
            combine: MedianCombine::default(),
        }
    }

    /// Short name used in reports and on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            Filter::MinMax { .. } => "minmax",
            Filter::GlobalStd { .. } => "std",
            Filter::NormalisedMedian { .. } => "median",
            Filter::Snr { .. } => "snr",
            Filter::PeakRatio { .. } => "peak",
        }
    }

    /// The status a vector rejected by this filter gets.
    pub fn status(&self) -> Status {
        match self {
            Filter::MinMax { .. } => Status::MinMax,
            Filter::GlobalStd { .. } => Status::GlobalStd,
            Filter::NormalisedMedian { .. } => Status::Median,
            Filter::Snr { .. } | Filter::PeakRatio { .. } => Status::Snr,
        }
    }

    /// Rejects parameters that cannot work, naming the filter and the parameter.
    pub fn check(&self) -> Result<()> {
        let bad = |what: String| Err(Error::Settings(format!("{} filter: {what}", self.name())));
        match *self {
            Filter::MinMax {
                umin,
                umax,
                vmin,
                vmax,
            } => {
                if [umin, umax, vmin, vmax].iter().any(|x| x.is_nan()) {
                    return bad("limits must be numbers".into());
                }
                if umin > umax || vmin > vmax {
                    return bad(format!(
                        "umin {umin} > umax {umax} or vmin {vmin} > vmax {vmax}"
                    ));
                }
            }
            Filter::GlobalStd { k } => {
                if !(k.is_finite() && k > 0.0) {
                    return bad(format!("k = {k} must be a positive number"));
                }
            }
            Filter::NormalisedMedian {
                radius,
                epsilon,
                threshold,
                iterations,
                ..
            } => {
                if !(1..=3).contains(&radius) {
                    return bad(format!(
                        "radius {radius} must be 1, 2 or 3 (3×3, 5×5 or 7×7 neighbourhood)"
                    ));
                }
                if !(epsilon.is_finite() && epsilon >= 0.0) {
                    return bad(format!("epsilon {epsilon} must be ≥ 0"));
                }
                if !(threshold.is_finite() && threshold > 0.0) {
                    return bad(format!("threshold {threshold} must be > 0"));
                }
                if iterations == 0 {
                    return bad("iterations must be at least 1".into());
                }
            }
            Filter::Snr { min } | Filter::PeakRatio { min } => {
                if !min.is_finite() {
                    return bad(format!("minimum {min} must be a finite number"));
                }
            }
        }
        Ok(())
    }
}

/// The validation stage: filters applied in this order. Empty means no validation.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValidationSettings {
    #[serde(default)]
    pub filters: Vec<Filter>,
}

impl ValidationSettings {
    pub fn check(&self) -> Result<()> {
        self.filters.iter().try_for_each(Filter::check)
    }
}

/// What one filter did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FilterOutcome {
    pub filter: &'static str,
    pub rejected: usize,
    /// Passes run (1 except for the iterated median test).
    pub passes: usize,
    /// The median test's ε (px): the one given, or the field's residual noise where higher.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub epsilon: Option<f64>,
}

/// What validation did to a field.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ValidationReport {
    pub total: usize,
    pub valid_before: usize,
    /// Vectors marked valid whose u or v was not finite, demoted to no correlation.
    pub non_finite: usize,
    pub filters: Vec<FilterOutcome>,
    pub valid_after: usize,
}

impl fmt::Display for ValidationReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "validation: {} of {} vectors valid (was {})",
            self.valid_after, self.total, self.valid_before
        )?;
        if self.non_finite > 0 {
            write!(f, "; {} non-finite demoted", self.non_finite)?;
        }
        for o in &self.filters {
            write!(f, "; {} rejected {}", o.filter, o.rejected)?;
            if o.passes > 1 {
                write!(f, " in {} passes", o.passes)?;
            }
            if let Some(eps) = o.epsilon {
                write!(f, " (ε {eps:.3} px)")?;
            }
        }
        Ok(())
    }
}

/// Runs the filters of `settings` in order, setting the status of the vectors they reject.
/// Fails only on unusable settings; a field with no valid vector simply rejects nothing.
pub fn validate(
    field: &mut VectorField,
    settings: &ValidationSettings,
) -> Result<ValidationReport> {
    settings.check()?;
    let valid_before = field.valid_count();
    let non_finite = demote_non_finite(field);
    let mut outcomes = Vec::with_capacity(settings.filters.len());
    for filter in &settings.filters {
        let mut epsilon_used = None;
        let (rejected, passes) = match *filter {
            Filter::MinMax {
                umin,
                umax,
                vmin,
                vmax,
            } => (minmax::apply(field, umin, umax, vmin, vmax), 1),
            Filter::GlobalStd { k } => (global_std::apply(field, k), 1),
            Filter::NormalisedMedian {
                radius,
                epsilon,
                threshold,
                iterations,
                combine,
            } => {
                let test = median::MedianTest {
                    radius,
                    epsilon,
                    threshold,
                    combine,
                };
                let (rejected, passes, used) = median::apply_above_noise(field, &test, iterations);
                epsilon_used = Some(used);
                (rejected, passes)
            }
            Filter::Snr { min } => (snr::apply(field, |f, k| f.snr[k], min), 1),
            Filter::PeakRatio { min } => (snr::apply(field, |f, k| f.peak_ratio[k], min), 1),
        };
        outcomes.push(FilterOutcome {
            filter: filter.name(),
            rejected,
            passes,
            epsilon: epsilon_used,
        });
    }
    Ok(ValidationReport {
        total: field.len(),
        valid_before,
        non_finite,
        filters: outcomes,
        valid_after: field.valid_count(),
    })
}

/// Demotes valid vectors with a non-finite component to [`Status::NoCorrelation`] and returns
/// how many there were. Every stage calls it so that NaN never enters a statistic or a solve.
pub fn demote_non_finite(field: &mut VectorField) -> usize {
    let mut count = 0;
    for k in 0..field.len() {
        if field.status[k] == Status::Valid && !(field.u[k].is_finite() && field.v[k].is_finite()) {
            field.status[k] = Status::NoCorrelation;
            count += 1;
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Grid, GridSpec};

    fn field(nx: usize, ny: usize) -> VectorField {
        let grid = Grid::new(&GridSpec::square(16, 16), 16 * nx, 16 * ny).unwrap();
        VectorField::zeros(grid)
    }

    #[test]
    fn settings_parse_from_toml_with_defaults_and_reject_unknown_keys() {
        let text = r#"
            [[filters]]
            filter = "min_max"
            umin = -5.0
            umax = 5.0
            vmin = -1.0
            vmax = 1.0

            [[filters]]
            filter = "normalised_median"
            threshold = 3.0
        "#;
        let s: ValidationSettings = toml::from_str(text).unwrap();
        assert_eq!(s.filters.len(), 2);
        assert_eq!(
            s.filters[1],
            Filter::NormalisedMedian {
                radius: 1,
                epsilon: 0.1,
                threshold: 3.0,
                iterations: 10,
                combine: MedianCombine::Either
            }
        );
        let bad = "[[filters]]\nfilter = \"global_std\"\nkk = 2.0\n";
        assert!(toml::from_str::<ValidationSettings>(bad).is_err());
        let round = toml::to_string(&s).unwrap();
        assert_eq!(toml::from_str::<ValidationSettings>(&round).unwrap(), s);
    }

    #[test]
    fn bad_parameters_are_named() {
        let mut f = field(3, 3);
        let s = ValidationSettings {
            filters: vec![Filter::NormalisedMedian {
                radius: 5,
                epsilon: 0.1,
                threshold: 2.0,
                iterations: 1,
                combine: MedianCombine::Either,
            }],
        };
        let e = validate(&mut f, &s).unwrap_err().to_string();
        assert!(e.contains("median filter: radius 5"), "{e}");
    }

    #[test]
    fn non_finite_valid_vectors_are_demoted_and_never_neighbours() {
        let mut f = field(5, 5);
        f.u[12] = f32::NAN;
        f.v[3] = f32::INFINITY;
        let r = validate(
            &mut f,
            &ValidationSettings {
                filters: vec![Filter::median_default(), Filter::GlobalStd { k: 2.0 }],
            },
        )
        .unwrap();
        assert_eq!(r.non_finite, 2);
        assert_eq!(f.status[12], Status::NoCorrelation);
        assert_eq!(f.status[3], Status::NoCorrelation);
        assert_eq!(r.valid_after, 23);
        assert!(r.to_string().contains("23 of 25"), "{r}");
    }
}
