//! Saving and loading calibrations as TOML, written atomically and checked when read back.

use super::Calibration;
use crate::error::{Error, Result};
use crate::image_io::atomic::write_atomically;
use std::io::Write;
use std::path::Path;

impl Calibration {
    /// The calibration as TOML text.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self)
            .map_err(|e| Error::Settings(format!("calibration cannot be written as TOML: {e}")))
    }

    /// Writes the calibration to `path` (TOML), atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let text = self.to_toml().map_err(|e| Error::Output {
            path: path.into(),
            reason: e.to_string(),
        })?;
        write_atomically(path, |w| {
            w.write_all(
                b"# tecpiv calibration: board photographs -> maps between image (px) and board (mm)\n",
            )
            .and_then(|_| w.write_all(text.as_bytes()))
            .map_err(|e| Error::io(path, e))
        })
    }

    /// Checks values that a hand-edited or corrupt file could get wrong.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.image_width == 0 || self.image_height == 0 {
            return Err("image_width and image_height must be positive".into());
        }
        if !(self.px_per_mm.is_finite() && self.px_per_mm > 0.0) {
            return Err("px_per_mm must be a positive number".into());
        }
        self.board.validate().map_err(|e| e.to_string())?;
        self.output.validate()?;
        self.model.validate()?;
        if self.model.method() != self.method {
            return Err(format!(
                "method '{}' does not match the model's coefficients ({})",
                self.method.name(),
                self.model.method().name()
            ));
        }
        Ok(())
    }
}

/// Reads a calibration written by [`Calibration::save`].
pub fn load(path: &Path) -> Result<Calibration> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let cal: Calibration = toml::from_str(&text).map_err(|e| Error::BadImage {
        path: path.into(),
        reason: format!("not a tecpiv calibration: {}", e.message()),
    })?;
    cal.validate().map_err(|reason| Error::BadImage {
        path: path.into(),
        reason: format!("invalid calibration: {reason}"),
    })?;
    Ok(cal)
}
