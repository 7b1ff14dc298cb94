//! Post-processing of one correlated field (TecPIV §3.4–3.5): validation, replacement,
//! smoothing and derivatives, in that order, as plain settings data.

use crate::derivatives::{self, Scheme};
use crate::error::{Error, Result};
use crate::field::VectorField;
use crate::replace::{self, ReplaceReport, Replacement};
use crate::smooth::{self, SmoothReport};
use crate::validate::{self, ValidationReport, ValidationSettings};
use serde::{Deserialize, Serialize};
use std::fmt;

/// Smoothing stage settings; `s` absent means automatic (GCV).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SmoothSettings {
    pub s: Option<f64>,
}

/// Derivative stage settings.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DerivativeSettings {
    pub scale_px_per_mm: Option<f64>,
    pub dt: Option<f64>,
    /// Finite-difference stencils (second-order by default; see [`Scheme`]).
    #[serde(default)]
    pub scheme: Scheme,
}

/// Every post-processing stage, as plain data (TOML for provenance and for repeating a run).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PostSettings {
    #[serde(default)]
    pub validation: ValidationSettings,
    pub replacement: Option<Replacement>,
    pub smoothing: Option<SmoothSettings>,
    pub derivatives: Option<DerivativeSettings>,
}

/// What post-processing did, one line per stage that ran.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PostReport {
    pub validation: Option<ValidationReport>,
    pub replacement: Option<ReplaceReport>,
    pub smoothing: Option<SmoothReport>,
    /// Names of the derivative fields added.
    pub derivatives: Vec<&'static str>,
}

impl fmt::Display for PostReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut lines: Vec<String> = Vec::new();
        if let Some(r) = &self.validation {
            lines.push(r.to_string());
        }
        if let Some(r) = &self.replacement {
            lines.push(r.to_string());
        }
        if let Some(r) = &self.smoothing {
            lines.push(r.to_string());
        }
        if !self.derivatives.is_empty() {
            lines.push(format!("derivatives: {}", self.derivatives.join(", ")));
        }
        write!(f, "{}", lines.join("\n"))
    }
}

impl PostSettings {
    /// Rejects settings that cannot work before any field is touched.
    pub fn check(&self) -> Result<()> {
        self.validation.check()?;
        if let Some(r) = &self.replacement {
            r.check()?;
        }
        if let Some(SmoothSettings { s: Some(s) }) = self.smoothing {
            if !(s.is_finite() && s >= 0.0) {
                return Err(Error::Settings(format!(
                    "smoothing parameter {s} must be a number ≥ 0"
                )));
            }
        }
        if let Some(d) = &self.derivatives {
            for (name, value) in [("--scale", d.scale_px_per_mm), ("--dt", d.dt)] {
                if let Some(x) = value.filter(|x| !(x.is_finite() && *x > 0.0)) {
                    return Err(Error::Settings(format!(
                        "{name} {x} must be a positive number"
                    )));
                }
            }
        }
        Ok(())
    }

    /// Runs the stages that are set, in the order validation, replacement, smoothing,
    /// derivatives.
    pub fn apply(&self, field: &mut VectorField) -> Result<PostReport> {
        let mut report = PostReport::default();
        if !self.validation.filters.is_empty() {
            report.validation = Some(validate::validate(field, &self.validation)?);
        }
        if let Some(method) = &self.replacement {
            report.replacement = Some(replace::replace(field, method)?);
        }
        if let Some(s) = &self.smoothing {
            report.smoothing = Some(smooth::smoothn(field, s.s)?);
        }
        if let Some(d) = &self.derivatives {
            derivatives::compute_with(field, d.scale_px_per_mm, d.dt, d.scheme)?;
            report.derivatives = derivatives::NAMES.to_vec();
        }
        Ok(report)
    }
}
