//! A uniform scale without a board: two image points a known distance apart (PIVlab's
//! reference distance). The map is the image's own axes scaled, y turned up, the origin at the
//! centre of the bottom-left pixel: X = s·x, Y = s·(H − 1 − y) with s mm per px. Saved as a
//! homography (an affine one), so it loads, rectifies and converts fields exactly as a board's.

use super::homography::Homography;
use super::{Calibration, Extent, FitErrors, Method, Model, OutputGrid};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The two points (pixels) and their distance on the model (mm).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReferenceDistance {
    pub from_px: [f64; 2],
    pub to_px: [f64; 2],
    pub mm: f64,
}

impl ReferenceDistance {
    /// Parses `X1,Y1,X2,Y2,MM`.
    pub fn parse(text: &str) -> Result<Self> {
        let bad = |why: &str| {
            Error::Settings(format!(
                "--distance '{text}': {why} (expected X1,Y1,X2,Y2,MM: two pixels and their \
                 distance in mm)"
            ))
        };
        let v: Vec<f64> = text
            .split(',')
            .map(|t| t.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
            .collect::<Option<_>>()
            .ok_or_else(|| bad("not five finite numbers"))?;
        let [x1, y1, x2, y2, mm] = v[..] else {
            return Err(bad("not five numbers"));
        };
        let d = ReferenceDistance {
            from_px: [x1, y1],
            to_px: [x2, y2],
            mm,
        };
        if mm <= 0.0 {
            return Err(bad("the distance must be positive"));
        }
        if d.pixels() < 1.0 {
            return Err(bad("the two points must be at least a pixel apart"));
        }
        Ok(d)
    }

    /// The distance between the points in pixels.
    pub fn pixels(&self) -> f64 {
        (self.to_px[0] - self.from_px[0]).hypot(self.to_px[1] - self.from_px[1])
    }

    /// Millimetres per pixel.
    pub fn mm_per_px(&self) -> f64 {
        self.mm / self.pixels()
    }
}

impl Calibration {
    /// The uniform scale of `distance` for images of `width × height` px (`source`: the image
    /// the points were picked on, recorded in the file). Rectified images are the source's own
    /// pixels.
    pub fn from_distance(
        distance: ReferenceDistance,
        width: usize,
        height: usize,
        source: &str,
    ) -> Result<Calibration> {
        for p in [distance.from_px, distance.to_px] {
            if !(p[0] >= -0.5
                && p[1] >= -0.5
                && p[0] <= width as f64 - 0.5
                && p[1] <= height as f64 - 0.5)
            {
                return Err(Error::Settings(format!(
                    "--distance: point ({}, {}) lies outside the {width}×{height} image {source}",
                    p[0], p[1]
                )));
            }
        }
        let s = distance.mm_per_px();
        let top = s * (height as f64 - 1.0);
        let to_world = Homography([s, 0.0, 0.0, 0.0, -s, top, 0.0, 0.0, 1.0]);
        let to_image = Homography([
            1.0 / s,
            0.0,
            0.0,
            0.0,
            -1.0 / s,
            height as f64 - 1.0,
            0.0,
            0.0,
            1.0,
        ]);
        let cal = Calibration {
            tool_version: crate::VERSION.to_string(),
            method: Method::Homography,
            source_images: vec![source.to_string()],
            image_width: width,
            image_height: height,
            corners_found: 0,
            corners_expected: 0,
            px_per_mm: 1.0 / s,
            extent: Extent::Image,
            board_area_px: None,
            board: None,
            reference: Some(distance),
            errors: FitErrors {
                x_px: 0.0,
                y_px: 0.0,
                x_mm: 0.0,
                y_mm: 0.0,
                rms_px: 0.0,
                max_px: 0.0,
                points: 2,
            },
            output: OutputGrid {
                width,
                height,
                x0_mm: 0.0,
                y0_mm: top,
                mm_per_px: s,
            },
            model: Model::Homography {
                image_to_world: to_world,
                world_to_image: to_image,
            },
            camera: None,
            candidates: Vec::new(),
        };
        cal.validate().map_err(Error::Settings)?;
        Ok(cal)
    }

    /// The uniform scale of `px_per_mm` for images of `width × height` px, as
    /// [`Calibration::from_distance`] with the image's width as the reference (`piv --scale`).
    pub fn from_scale(px_per_mm: f64, width: usize, height: usize) -> Result<Calibration> {
        let span = width.saturating_sub(1) as f64;
        let distance = ReferenceDistance {
            from_px: [0.0, 0.0],
            to_px: [span, 0.0],
            mm: span / px_per_mm,
        };
        if !(px_per_mm.is_finite() && px_per_mm > 0.0) || distance.pixels() < 1.0 {
            return Err(Error::Settings(format!(
                "--scale {px_per_mm}: needs a positive number of pixels per mm and an image \
                 at least 2 px wide"
            )));
        }
        Calibration::from_distance(
            distance,
            width,
            height,
            &format!("--scale {px_per_mm} px/mm"),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_points_give_the_scale_and_y_up() {
        let d = ReferenceDistance::parse("10,20,210,170,62.5").unwrap();
        assert!((d.mm_per_px() - 0.25).abs() < 1e-15);
        let cal = Calibration::from_distance(d, 300, 200, "a.tif").unwrap();
        let w = cal.model.to_world([10.0, 199.0]).unwrap();
        assert!((w[0] - 2.5).abs() < 1e-12 && w[1].abs() < 1e-12, "{w:?}");
        let w = cal.model.to_world([0.0, 0.0]).unwrap();
        assert!((w[1] - 0.25 * 199.0).abs() < 1e-12);
        let back = cal.model.to_image([12.0, 3.0]);
        assert!((back[0] - 48.0).abs() < 1e-9 && (back[1] - 187.0).abs() < 1e-9);
        let text = cal.to_toml().unwrap();
        let again: Calibration = toml::from_str(&text).unwrap();
        assert_eq!(again, cal);
        for bad in ["1,2,3,4", "1,2,1,2,5", "0,0,10,0,-1", "a,0,10,0,1"] {
            assert!(ReferenceDistance::parse(bad).is_err(), "{bad}");
        }
        assert!(Calibration::from_distance(d, 100, 100, "a.tif").is_err());
    }
}
