//! Post-processing options of `tecpiv piv` (TecPIV §3.4–3.5): validation, replacement,
//! smoothing and derivatives, applied in that order to each correlated field.
//!
//! Without `--validate`, the filters whose options are given run in the order
//! minmax, snr, peak, std, median (absolute bounds first, statistics of the survivors last);
//! with it, exactly the listed filters run in the listed order with defaults for options not
//! given. Nothing runs unless asked for: the raw field is the default output.

use crate::derivatives::Scheme;
use crate::error::{Error, Result};
use crate::field::VectorField;
pub use crate::postprocess::{DerivativeSettings, PostReport, PostSettings, SmoothSettings};
use crate::replace::Replacement;
use crate::validate::{Filter, MedianCombine, ValidationSettings};

/// A filter named on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FilterName {
    /// Bounds on u and v (--minmax).
    Minmax,
    /// Global standard deviation (--std-k).
    Std,
    /// Normalised median test (--median-*).
    Median,
    /// Minimum correlation SNR (--min-snr).
    Snr,
    /// Minimum first-to-second peak ratio (--min-peak-ratio).
    Peak,
    /// No validation.
    None,
}

/// A replacement method named on the command line.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum ReplaceName {
    /// Leave rejected vectors as they are.
    #[default]
    None,
    /// Least-squares second differences (linear fields exact, extrapolates at borders).
    Laplacian,
    /// Springs between neighbours (harmonic, flat at borders).
    Springs,
    /// Local median, from the edge of each hole inwards (--replace-radius).
    Median,
}

/// `--smooth` value: automatic (GCV) or a given parameter s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SmoothArg {
    Auto,
    Given(f64),
}

fn parse_scheme(text: &str) -> std::result::Result<Scheme, String> {
    match text {
        "second_order" => Ok(Scheme::SecondOrder),
        "fourth_order" => Ok(Scheme::FourthOrder),
        _ => Err(format!(
            "'{text}': expected 'second_order' or 'fourth_order'"
        )),
    }
}

fn parse_smooth(text: &str) -> std::result::Result<SmoothArg, String> {
    if text.eq_ignore_ascii_case("auto") {
        return Ok(SmoothArg::Auto);
    }
    match text.parse::<f64>() {
        Ok(s) if s.is_finite() && s >= 0.0 => Ok(SmoothArg::Given(s)),
        _ => Err(format!("'{text}': expected 'auto' or a number ≥ 0")),
    }
}

/// Post-processing of each vector field.
#[derive(clap::Args, Debug, Clone, Default, PartialEq)]
#[command(next_help_heading = "Post-processing")]
pub struct PostArgs {
    /// Filters to run, in order, comma-separated (e.g. `minmax,median`). Default: the filters
    /// whose options are given, in the order minmax, snr, peak, std, median; none otherwise.
    #[arg(long, value_enum, value_delimiter = ',', value_name = "LIST")]
    pub validate: Option<Vec<FilterName>>,
    /// Min/max filter bounds in pixels: UMIN,UMAX,VMIN,VMAX (use `--minmax=-5,5,-5,5`).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "UMIN,UMAX,VMIN,VMAX"
    )]
    pub minmax: Option<Vec<f64>>,
    /// Global std filter: reject |D − mean| > K·σ per component [default: 2].
    #[arg(long, value_name = "K")]
    pub std_k: Option<f64>,
    /// Normalised median test threshold [default: 2].
    #[arg(long, value_name = "T")]
    pub median_threshold: Option<f64>,
    /// Normalised median test ε in pixels [default: 0.1].
    #[arg(long, value_name = "EPS")]
    pub median_eps: Option<f64>,
    /// Normalised median neighbourhood radius: 1, 2 or 3 for 3×3, 5×5, 7×7 [default: 1].
    #[arg(long, value_name = "R")]
    pub median_radius: Option<usize>,
    /// Maximum passes of the normalised median test; stops when a pass rejects nothing
    /// [default: 10].
    #[arg(long, value_name = "N")]
    pub median_iterations: Option<usize>,
    /// Reject when either component fails, or when the norm of both residuals does
    /// [default: either].
    #[arg(long, value_enum)]
    pub median_combine: Option<MedianCombine>,
    /// Reject vectors whose correlation SNR is below this.
    #[arg(long, value_name = "SNR")]
    pub min_snr: Option<f64>,
    /// Reject vectors whose first-to-second peak ratio is below this.
    #[arg(long, value_name = "RATIO")]
    pub min_peak_ratio: Option<f64>,
    /// Fill rejected and uncorrelated vectors (masked ones stay empty).
    #[arg(long, value_enum, default_value = "none")]
    pub replace: ReplaceName,
    /// Neighbourhood radius of `--replace median`: 1, 2 or 3.
    #[arg(long, default_value_t = 1, value_name = "R")]
    pub replace_radius: usize,
    /// Smooth by penalised least squares: `auto` (GCV, also when given without a value) or
    /// the parameter s.
    #[arg(long, value_name = "auto|S", num_args = 0..=1, default_missing_value = "auto", value_parser = parse_smooth)]
    pub smooth: Option<SmoothArg>,
    /// Compute gradients, strains, vorticity, divergence, principal strains, invariants,
    /// magnitude and azimuth.
    #[arg(long)]
    pub derivatives: bool,
    /// Finite differences of `--derivatives`: `second_order` (default) or `fourth_order`
    /// (fourth-order central differences where two usable vectors lie on each side).
    #[arg(long, value_name = "SCHEME", value_parser = parse_scheme)]
    pub derivative_scheme: Option<Scheme>,
    /// Time between the two frames of a pair in seconds: strains become rates per second.
    #[arg(long, value_name = "SECONDS")]
    pub dt: Option<f64>,
    /// Pixels per millimetre, or a calibration file from `tecpiv calibrate --distance`: u, v,
    /// the positions and every derivative in mm, on the image's axes turned y up (origin at the
    /// bottom-left pixel), as with `--calib`.
    #[arg(long, value_name = "PX_PER_MM|FILE", value_parser = Scale::parse)]
    pub scale: Option<Scale>,
}

/// The value of `--scale`.
#[derive(Clone, Debug, PartialEq)]
pub enum Scale {
    PxPerMm(f64),
    File(std::path::PathBuf),
}

impl Scale {
    /// A number is pixels per mm; anything else names a calibration file.
    fn parse(text: &str) -> std::result::Result<Scale, String> {
        Ok(match text.trim().parse::<f64>() {
            Ok(s) if s.is_finite() && s > 0.0 => Scale::PxPerMm(s),
            Ok(_) => return Err(format!("'{text}': pixels per mm must be a positive number")),
            Err(_) => Scale::File(text.into()),
        })
    }

    /// Pixels per mm, when given as a number.
    pub fn px_per_mm(&self) -> Option<f64> {
        match self {
            Scale::PxPerMm(s) => Some(*s),
            Scale::File(_) => None,
        }
    }
}

impl PostArgs {
    /// Turns the flags into settings, rejecting contradictions (an option for a filter that
    /// `--validate` leaves out, a filter listed twice or without its required bound).
    pub fn settings(&self) -> Result<PostSettings> {
        let settings = PostSettings {
            validation: ValidationSettings {
                filters: self.filters()?,
            },
            replacement: match self.replace {
                ReplaceName::None => None,
                ReplaceName::Laplacian => Some(Replacement::Laplacian),
                ReplaceName::Springs => Some(Replacement::Springs),
                ReplaceName::Median => Some(Replacement::LocalMedian {
                    radius: self.replace_radius,
                }),
            },
            smoothing: self.smooth.map(|s| SmoothSettings {
                s: match s {
                    SmoothArg::Auto => None,
                    SmoothArg::Given(s) => Some(s),
                },
            }),
            derivatives: self.derivatives.then_some(DerivativeSettings {
                scale_px_per_mm: self.scale.as_ref().and_then(Scale::px_per_mm),
                dt: self.dt,
                scheme: self.derivative_scheme.unwrap_or_default(),
            }),
        };
        settings.check()?;
        Ok(settings)
    }

    /// Filters whose options were given, in the default order.
    fn implied(&self) -> Vec<FilterName> {
        let median = self.median_threshold.is_some()
            || self.median_eps.is_some()
            || self.median_radius.is_some()
            || self.median_iterations.is_some()
            || self.median_combine.is_some();
        [
            (self.minmax.is_some(), FilterName::Minmax),
            (self.min_snr.is_some(), FilterName::Snr),
            (self.min_peak_ratio.is_some(), FilterName::Peak),
            (self.std_k.is_some(), FilterName::Std),
            (median, FilterName::Median),
        ]
        .into_iter()
        .filter_map(|(given, name)| given.then_some(name))
        .collect()
    }

    fn filters(&self) -> Result<Vec<Filter>> {
        let implied = self.implied();
        let names = match &self.validate {
            None => implied,
            Some(list) => {
                if list.contains(&FilterName::None) {
                    if list.len() > 1 {
                        return Err(Error::Settings(
                            "--validate none cannot be combined with filters".into(),
                        ));
                    }
                    if let Some(n) = implied.first() {
                        return Err(Error::Settings(format!(
                            "--validate none, but options of the {} filter are given",
                            flag_name(*n)
                        )));
                    }
                    return Ok(Vec::new());
                }
                for (i, n) in list.iter().enumerate() {
                    if list[..i].contains(n) {
                        return Err(Error::Settings(format!(
                            "--validate lists {} twice",
                            flag_name(*n)
                        )));
                    }
                }
                if let Some(n) = implied.iter().find(|n| !list.contains(n)) {
                    return Err(Error::Settings(format!(
                        "options of the {} filter are given but --validate does not list it",
                        flag_name(*n)
                    )));
                }
                list.clone()
            }
        };
        names.into_iter().map(|n| self.filter(n)).collect()
    }

    fn filter(&self, name: FilterName) -> Result<Filter> {
        let need =
            |what: &str| Error::Settings(format!("--validate {} needs {what}", flag_name(name)));
        let filter = match name {
            FilterName::Minmax => {
                let b = self
                    .minmax
                    .as_ref()
                    .ok_or_else(|| need("--minmax UMIN,UMAX,VMIN,VMAX"))?;
                if b.len() != 4 {
                    return Err(Error::Settings(format!(
                        "--minmax: expected four numbers UMIN,UMAX,VMIN,VMAX, got {}",
                        b.len()
                    )));
                }
                Filter::MinMax {
                    umin: b[0],
                    umax: b[1],
                    vmin: b[2],
                    vmax: b[3],
                }
            }
            FilterName::Std => Filter::GlobalStd {
                k: self.std_k.unwrap_or(2.0),
            },
            FilterName::Median => match Filter::median_default() {
                Filter::NormalisedMedian {
                    radius,
                    epsilon,
                    threshold,
                    iterations,
                    combine,
                } => Filter::NormalisedMedian {
                    radius: self.median_radius.unwrap_or(radius),
                    epsilon: self.median_eps.unwrap_or(epsilon),
                    threshold: self.median_threshold.unwrap_or(threshold),
                    iterations: self.median_iterations.unwrap_or(iterations),
                    combine: self.median_combine.unwrap_or(combine),
                },
                other => other,
            },
            FilterName::Snr => Filter::Snr {
                min: self.min_snr.ok_or_else(|| need("--min-snr"))?,
            },
            FilterName::Peak => Filter::PeakRatio {
                min: self
                    .min_peak_ratio
                    .ok_or_else(|| need("--min-peak-ratio"))?,
            },
            FilterName::None => unreachable!("handled by filters()"),
        };
        filter.check()?;
        Ok(filter)
    }
}

fn flag_name(name: FilterName) -> &'static str {
    match name {
        FilterName::Minmax => "minmax",
        FilterName::Std => "std",
        FilterName::Median => "median",
        FilterName::Snr => "snr",
        FilterName::Peak => "peak",
        FilterName::None => "none",
    }
}

/// Applies the post-processing asked for by `args` to `field` (called after correlation).
pub fn apply(args: &PostArgs, field: &mut VectorField) -> Result<PostReport> {
    args.settings()?.apply(field)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::Status;
    use crate::grid::{Grid, GridSpec};
    use clap::{CommandFactory, Parser};

    #[derive(Parser, Debug)]
    struct Cli {
        #[command(flatten)]
        post: PostArgs,
    }

    fn parse(args: &[&str]) -> PostArgs {
        Cli::try_parse_from(std::iter::once("tecpiv").chain(args.iter().copied()))
            .unwrap_or_else(|e| panic!("{args:?}: {e}"))
            .post
    }

    #[test]
    fn clap_definition_is_consistent() {
        crate::cli::tests::assert_consistent(Cli::command());
    }

    #[test]
    fn nothing_given_means_no_stage() {
        let s = parse(&[]).settings().unwrap();
        assert_eq!(s, PostSettings::default());
    }

    #[test]
    fn listed_filters_run_in_order_with_defaults() {
        let s = parse(&[
            "--validate",
            "median,std",
            "--std-k",
            "3",
            "--median-radius",
            "2",
        ])
        .settings()
        .unwrap();
        assert_eq!(
            s.validation.filters,
            vec![
                Filter::NormalisedMedian {
                    radius: 2,
                    epsilon: 0.1,
                    threshold: 2.0,
                    iterations: 10,
                    combine: MedianCombine::Either
                },
                Filter::GlobalStd { k: 3.0 },
            ]
        );
    }

    #[test]
    fn options_imply_filters_in_the_default_order() {
        let s = parse(&[
            "--median-eps",
            "0.2",
            "--minmax=-5,5,-1.5,1.5",
            "--min-snr",
            "4",
        ])
        .settings()
        .unwrap();
        let names: Vec<_> = s.validation.filters.iter().map(Filter::name).collect();
        assert_eq!(names, ["minmax", "snr", "median"]);
        assert_eq!(
            s.validation.filters[0],
            Filter::MinMax {
                umin: -5.0,
                umax: 5.0,
                vmin: -1.5,
                vmax: 1.5
            }
        );
    }

    #[test]
    fn contradictions_are_errors() {
        for (args, msg) in [
            (
                &["--validate", "median", "--std-k", "2"][..],
                "std filter are given",
            ),
            (&["--validate", "snr"][..], "needs --min-snr"),
            (&["--validate", "median,median"][..], "twice"),
            (&["--validate", "none,std"][..], "cannot be combined"),
            (&["--minmax", "1,2,3"][..], "four numbers"),
            (&["--minmax", "5,-5,-1,1"][..], "umin 5 > umax -5"),
            (&["--median-radius", "4"][..], "radius 4"),
            (
                &["--replace", "median", "--replace-radius", "9"][..],
                "radius 9",
            ),
            (&["--derivatives", "--dt", "0"][..], "--dt 0 must be"),
        ] {
            let e = parse(args).settings().unwrap_err().to_string();
            assert!(e.contains(msg), "{args:?}: {e}");
        }
    }

    #[test]
    fn smooth_flag_takes_auto_or_a_number() {
        assert_eq!(parse(&["--smooth"]).smooth, Some(SmoothArg::Auto));
        assert_eq!(parse(&["--smooth", "auto"]).smooth, Some(SmoothArg::Auto));
        assert_eq!(
            parse(&["--smooth", "0.5"]).smooth,
            Some(SmoothArg::Given(0.5))
        );
        assert!(Cli::try_parse_from(["tecpiv", "--smooth", "-1"]).is_err());
        let s = parse(&["--smooth", "--derivatives", "--dt", "60", "--scale", "12.5"])
            .settings()
            .unwrap();
        assert_eq!(s.smoothing, Some(SmoothSettings { s: None }));
        assert_eq!(
            s.derivatives,
            Some(DerivativeSettings {
                scale_px_per_mm: Some(12.5),
                dt: Some(60.0),
                scheme: Scheme::SecondOrder,
            })
        );
        let s = parse(&["--derivatives", "--derivative-scheme", "fourth_order"])
            .settings()
            .unwrap();
        assert_eq!(s.derivatives.unwrap().scheme, Scheme::FourthOrder);
        assert!(Cli::try_parse_from(["tecpiv", "--derivative-scheme", "sixth"]).is_err());
    }

    #[test]
    fn settings_round_trip_through_toml() {
        let s = parse(&[
            "--validate",
            "minmax,median",
            "--minmax=-5,5,-5,5",
            "--replace",
            "median",
            "--replace-radius",
            "2",
            "--smooth",
            "3",
            "--derivatives",
        ])
        .settings()
        .unwrap();
        let text = toml::to_string(&s).unwrap();
        assert_eq!(toml::from_str::<PostSettings>(&text).unwrap(), s, "{text}");
    }

    #[test]
    fn apply_runs_every_stage_and_reports() {
        let grid = Grid::new(&GridSpec::square(16, 8), 128, 96).unwrap();
        let mut f = VectorField::zeros(grid);
        for k in 0..f.len() {
            f.u[k] = 0.01 * (k % grid.nx) as f32;
        }
        let bad = f.index(5, 4);
        f.u[bad] = 8.0;
        let line = "--validate median --replace laplacian --smooth --derivatives";
        let args = parse(&line.split(' ').collect::<Vec<_>>());
        let r = apply(&args, &mut f).unwrap();
        assert_eq!(f.status[bad], Status::Median);
        assert!(
            f.interpolated[bad] && (f.u[bad] - 0.05).abs() < 0.01,
            "{}",
            f.u[bad]
        );
        assert_eq!(r.derivatives.len(), crate::derivatives::NAMES.len());
        let text = r.to_string();
        assert!(
            text.contains("median rejected 1") && text.contains("1 filled"),
            "{text}"
        );
        assert!(text.lines().count() == 4, "{text}");
    }
}
