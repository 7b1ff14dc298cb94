//! One pre-processing step as written on the command line and in project files,
//! `NAME[:P1[:P2]]`, checked against a single catalogue that also writes the `--help` list.

use super::{blur, cap, clahe, highpass, localnorm, stretch, wiener, Background};
use crate::error::{Error, Result};
use crate::image::Image;
use serde::{Deserialize, Serialize};
use std::fmt;

/// A step of the chain, with its parameters resolved (defaults filled in).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Step {
    /// v → (min + max) − v: dark particles on a bright model become bright.
    Invert,
    /// Image minus its Gaussian blur, clipped at zero.
    Background(Background),
    /// Linear stretch of the frame's range to [0, 1].
    Normalize,
    /// (I − G_s1·I) / sqrt(G_s2·(I − G_s1·I)²).
    LocalNorm { sigma_mean: f64, sigma_var: f64 },
    /// Contrast-limited adaptive histogram equalisation (tile in px, clip as a fraction).
    Clahe { tile: usize, clip: f64 },
    /// Image minus its Gaussian blur, signed.
    Highpass { sigma: f64 },
    /// Grey levels above median + k·σ set to that level.
    Cap { k: f64 },
    /// Adaptive local mean/variance denoising of an n × n neighbourhood.
    Wiener { n: usize },
    /// Percentiles lo and hi mapped to 0 and 1, clipped.
    Stretch { lo: f64, hi: f64 },
}

/// One numeric parameter: its name in the help, default and allowed range.
struct Param {
    name: &'static str,
    default: f64,
    min: f64,
    max: f64,
    /// The minimum itself is not allowed.
    open_min: bool,
    integer: bool,
}

struct Spec {
    name: &'static str,
    params: &'static [Param],
    help: &'static str,
}

const fn p(name: &'static str, default: f64, min: f64, max: f64) -> Param {
    Param {
        name,
        default,
        min,
        max,
        open_min: false,
        integer: false,
    }
}

const fn int(name: &'static str, default: f64, min: f64, max: f64) -> Param {
    Param {
        integer: true,
        ..p(name, default, min, max)
    }
}

const fn positive(name: &'static str, default: f64, max: f64) -> Param {
    Param {
        open_min: true,
        ..p(name, default, 0.0, max)
    }
}

const CATALOGUE: &[Spec] = &[
    Spec {
        name: "invert",
        params: &[],
        help: "grey levels reversed (dark particles on a bright model)",
    },
    Spec {
        name: "background",
        params: &[
            int("WINDOW", 100.0, 1.0, 4096.0),
            positive("SIGMA", 10.0, 1000.0),
        ],
        help: "minus a Gaussian blur (kernel extent, σ in px), clipped at zero (TecPIV)",
    },
    Spec {
        name: "normalize",
        params: &[],
        help: "the frame's range stretched to [0, 1]",
    },
    Spec {
        name: "localnorm",
        params: &[positive("S1", 4.0, 200.0), positive("S2", 6.0, 200.0)],
        help: "local mean (σ S1 px) removed, divided by the local standard deviation (σ S2 px): \
               evens out lamps, exposure flicker and shadows",
    },
    Spec {
        name: "clahe",
        params: &[int("TILE", 64.0, 8.0, 8192.0), p("CLIP", 0.01, 0.0, 1.0)],
        help: "contrast-limited adaptive histogram equalisation on the frame's own bit depth \
               (PIVlab: tile in px, clip limit as a fraction, MATLAB adapthisteq convention)",
    },
    Spec {
        name: "highpass",
        params: &[positive("SIGMA", 15.0, 1000.0)],
        help: "minus a Gaussian blur of σ px (signed)",
    },
    Spec {
        name: "cap",
        params: &[positive("K", 2.0, 100.0)],
        help: "grey levels above median + K·σ of the frame capped there (bright spots, glints)",
    },
    Spec {
        name: "wiener",
        params: &[int("N", 3.0, 2.0, 64.0)],
        help: "adaptive denoising on an N × N neighbourhood (MATLAB wiener2)",
    },
    Spec {
        name: "stretch",
        params: &[p("LO", 1.0, 0.0, 100.0), p("HI", 99.0, 0.0, 100.0)],
        help: "percentiles LO and HI (%) mapped to 0 and 1, clipped",
    },
];

/// The `--help` list of the steps: `name:P1:P2 (defaults) description`, one a line.
pub fn steps_help() -> String {
    let mut out = String::from(
        "Pre-processing chain applied in order to both frames before correlation, \
         STEP[,STEP…], each NAME[:P1[:P2]] (missing parameters take the defaults):\n",
    );
    for spec in CATALOGUE {
        let names: String = spec.params.iter().map(|p| format!(":{}", p.name)).collect();
        let defaults: Vec<String> = spec.params.iter().map(|p| p.default.to_string()).collect();
        let defaults = if defaults.is_empty() {
            String::new()
        } else {
            format!(" [default {}]", defaults.join(":"))
        };
        out.push_str(&format!(
            "  {}{names}{defaults}: {}\n",
            spec.name, spec.help
        ));
    }
    out.push_str("e.g. --pre localnorm or --pre cap:2,clahe:64:0.01");
    out
}

impl Step {
    /// Runs the step on `img` in place.
    pub fn apply(&self, img: &mut Image) {
        match *self {
            Step::Invert => super::invert(img),
            Step::Background(bg) => blur::subtract_background(img, &bg),
            Step::Normalize => super::normalize(img),
            Step::LocalNorm {
                sigma_mean,
                sigma_var,
            } => localnorm::apply(img, sigma_mean, sigma_var),
            Step::Clahe { tile, clip } => clahe::apply(img, tile, clip),
            Step::Highpass { sigma } => highpass::apply(img, sigma),
            Step::Cap { k } => cap::apply(img, k),
            Step::Wiener { n } => wiener::apply(img, n),
            Step::Stretch { lo, hi } => stretch::apply(img, lo, hi),
        }
    }

    /// Parses `NAME[:P1[:P2]]`; errors name the step and the parameter.
    pub fn parse(text: &str) -> Result<Step> {
        let mut parts = text.trim().split(':');
        let name = parts.next().unwrap_or_default().trim().to_ascii_lowercase();
        let spec = CATALOGUE.iter().find(|s| s.name == name).ok_or_else(|| {
            let known: Vec<&str> = CATALOGUE.iter().map(|s| s.name).collect();
            Error::Settings(format!(
                "unknown pre-processing step '{text}' (known: {})",
                known.join(", ")
            ))
        })?;
        let given: Vec<&str> = parts.collect();
        if given.len() > spec.params.len() {
            return Err(Error::Settings(format!(
                "pre-processing step '{text}': {} takes at most {} parameter(s)",
                spec.name,
                spec.params.len()
            )));
        }
        let mut values = Vec::with_capacity(spec.params.len());
        for (i, param) in spec.params.iter().enumerate() {
            let value = match given.get(i).map(|t| t.trim()).filter(|t| !t.is_empty()) {
                Some(t) => t.parse::<f64>().map_err(|_| {
                    Error::Settings(format!(
                        "pre-processing step '{text}': {} '{t}' is not a number",
                        param.name
                    ))
                })?,
                None => param.default,
            };
            check_param(text, param, value)?;
            values.push(value);
        }
        Self::build(spec.name, &values, text)
    }

    fn build(name: &str, v: &[f64], text: &str) -> Result<Step> {
        let step = match name {
            "invert" => Step::Invert,
            "background" => Step::Background(Background {
                window: v[0] as usize,
                sigma: v[1],
            }),
            "normalize" => Step::Normalize,
            "localnorm" => Step::LocalNorm {
                sigma_mean: v[0],
                sigma_var: v[1],
            },
            "clahe" => Step::Clahe {
                tile: v[0] as usize,
                clip: v[1],
            },
            "highpass" => Step::Highpass { sigma: v[0] },
            "cap" => Step::Cap { k: v[0] },
            "wiener" => Step::Wiener { n: v[0] as usize },
            "stretch" => {
                if v[0] >= v[1] {
                    return Err(Error::Settings(format!(
                        "pre-processing step '{text}': LO {} must be below HI {}",
                        v[0], v[1]
                    )));
                }
                Step::Stretch { lo: v[0], hi: v[1] }
            }
            _ => unreachable!("every catalogue entry is built"),
        };
        Ok(step)
    }

    /// The step's parameters, checked against the catalogue (for steps built in code).
    pub fn check(&self) -> Result<()> {
        Step::parse(&self.to_string()).map(|_| ())
    }
}

fn check_param(text: &str, param: &Param, value: f64) -> Result<()> {
    let low = if param.open_min {
        value > param.min
    } else {
        value >= param.min
    };
    let whole = !param.integer || value.fract() == 0.0;
    if low && value <= param.max && whole {
        return Ok(());
    }
    let kind = if param.integer {
        "an integer"
    } else {
        "a number"
    };
    let bound = if param.open_min { "above" } else { "from" };
    Err(Error::Settings(format!(
        "pre-processing step '{text}': {} must be {kind} {bound} {} to {} (got {value})",
        param.name, param.min, param.max
    )))
}

impl fmt::Display for Step {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Step::Invert => write!(f, "invert"),
            Step::Background(bg) => write!(f, "background:{}:{}", bg.window, bg.sigma),
            Step::Normalize => write!(f, "normalize"),
            Step::LocalNorm {
                sigma_mean,
                sigma_var,
            } => write!(f, "localnorm:{sigma_mean}:{sigma_var}"),
            Step::Clahe { tile, clip } => write!(f, "clahe:{tile}:{clip}"),
            Step::Highpass { sigma } => write!(f, "highpass:{sigma}"),
            Step::Cap { k } => write!(f, "cap:{k}"),
            Step::Wiener { n } => write!(f, "wiener:{n}"),
            Step::Stretch { lo, hi } => write!(f, "stretch:{lo}:{hi}"),
        }
    }
}

impl std::str::FromStr for Step {
    type Err = Error;
    fn from_str(s: &str) -> Result<Step> {
        Step::parse(s)
    }
}

impl TryFrom<String> for Step {
    type Error = Error;
    fn try_from(s: String) -> Result<Step> {
        Step::parse(&s)
    }
}

impl From<Step> for String {
    fn from(s: Step) -> String {
        s.to_string()
    }
}

/// Parses a comma-separated chain, `cap:2,clahe:64:0.01`.
pub fn parse_chain(text: &str) -> Result<Vec<Step>> {
    text.split(',')
        .filter(|t| !t.trim().is_empty())
        .map(Step::parse)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_fill_missing_parameters_and_print_back() {
        let chain = parse_chain("cap:2.5,clahe::0.02,localnorm,stretch:2").unwrap();
        assert_eq!(
            chain,
            vec![
                Step::Cap { k: 2.5 },
                Step::Clahe {
                    tile: 64,
                    clip: 0.02
                },
                Step::LocalNorm {
                    sigma_mean: 4.0,
                    sigma_var: 6.0
                },
                Step::Stretch { lo: 2.0, hi: 99.0 },
            ]
        );
        for s in &chain {
            assert_eq!(Step::parse(&s.to_string()).unwrap(), *s);
        }
    }

    #[test]
    fn bad_steps_name_the_step_and_the_parameter() {
        let err = |t: &str| Step::parse(t).unwrap_err().to_string();
        assert!(err("sharpen").contains("unknown pre-processing step 'sharpen'"));
        assert!(err("sharpen").contains("localnorm"));
        assert!(err("clahe:64:1.5").contains("CLIP must be a number from 0 to 1"));
        assert!(err("clahe:7").contains("TILE must be an integer"));
        assert!(err("wiener:3.5").contains("N must be an integer"));
        assert!(err("highpass:0").contains("SIGMA must be a number above 0"));
        assert!(err("cap:x").contains("K 'x' is not a number"));
        assert!(err("invert:1").contains("at most 0 parameter"));
        assert!(err("stretch:60:40").contains("LO 60 must be below HI 40"));
    }

    #[test]
    fn the_help_lists_every_step_with_its_defaults() {
        let help = steps_help();
        for spec in CATALOGUE {
            assert!(help.contains(&format!("  {}", spec.name)), "{}", spec.name);
        }
        assert!(help.contains("clahe:TILE:CLIP [default 64:0.01]"));
    }
}
