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
        match (&self.board, &self.reference) {
            (Some(board), None) => board.validate().map_err(|e| e.to_string())?,
            (None, Some(d)) => {
                if !(d.mm.is_finite() && d.mm > 0.0 && d.pixels() >= 1.0) {
                    return Err("the reference distance needs two points apart and mm > 0".into());
                }
            }
            _ => return Err("give either [board] or [reference], not both or neither".into()),
        }
        self.output.validate()?;
        self.model.validate()?;
        if self.model.method() != self.method {
            return Err(format!(
                "method '{}' does not match the model's coefficients ({})",
                self.method.name(),
                self.model.method().name()
            ));
        }
        self.check_round_trip()
    }

    /// The two maps are finite and undo each other over the middle of the rectified area,
    /// where the board was photographed: a singular or mismatched pair of maps (all zeros,
    /// an edited coefficient) would give NaN or wrong positions for every vector.
    fn check_round_trip(&self) -> std::result::Result<(), String> {
        let o = &self.output;
        let (w_mm, h_mm) = (o.width as f64 * o.mm_per_px, o.height as f64 * o.mm_per_px);
        // A hundredth of the area's diagonal: far above any fit's error, far below a broken map.
        let tolerance = 0.01 * w_mm.hypot(h_mm);
        for fy in [0.25, 0.5, 0.75] {
            for fx in [0.25, 0.5, 0.75] {
                let w = [o.x0_mm + fx * w_mm, o.y0_mm - fy * h_mm];
                let p = self.model.to_image(w);
                if !(p[0].is_finite() && p[1].is_finite()) {
                    return Err(format!(
                        "the world-to-image map gives no finite pixel for board point \
                         ({:.1}, {:.1}) mm (singular or corrupt coefficients)",
                        w[0], w[1]
                    ));
                }
                let back = self.model.to_world(p).ok_or_else(|| {
                    format!(
                        "the image-to-world map gives no finite board point for pixel \
                         ({:.1}, {:.1}) (singular or corrupt coefficients)",
                        p[0], p[1]
                    )
                })?;
                let err = (back[0] - w[0]).hypot(back[1] - w[1]);
                if err.is_nan() || err > tolerance {
                    return Err(format!(
                        "the image-to-world and world-to-image maps do not invert each other: \
                         board point ({:.1}, {:.1}) mm comes back {err:.3} mm away",
                        w[0], w[1]
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Reads a calibration written by [`Calibration::save`].
pub fn load(path: &Path) -> Result<Calibration> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let cal: Calibration = toml::from_str(&text).map_err(|e| {
        let line = e.span().map_or(String::new(), |s| {
            format!("line {}: ", crate::project::keys::line_of(&text, s.start))
        });
        Error::BadImage {
            path: path.into(),
            reason: format!("not a tecpiv calibration: {line}{}", e.message().trim()),
        }
    })?;
    cal.validate().map_err(|reason| Error::BadImage {
        path: path.into(),
        reason: format!("invalid calibration: {reason}"),
    })?;
    Ok(cal)
}
