//! The project's masks in a batch: the static mask of every pair's field, and the region of
//! interest that follows the model, applied where the series is built.

use crate::error::{Error, Result};
use crate::field::VectorField;
use crate::project::{FollowRegion, StaticMask};
use crate::roi::{AdvectedPolygon, AdvectedRect, PixelMask};

/// The static mask, its image loaded once, its polygon rasterised once per frame size.
pub struct Masker {
    spec: StaticMask,
    image: Option<PixelMask>,
    combined: Option<PixelMask>,
}

impl Masker {
    /// Loads the mask image (errors name it).
    pub fn new(spec: &StaticMask) -> Result<Masker> {
        let image = spec
            .image
            .as_deref()
            .map(|p| {
                PixelMask::from_image(p).map_err(|e| match e {
                    Error::Io { .. } | Error::Output { .. } => e,
                    other => Error::Settings(format!("mask image {}: {other}", p.display())),
                })
            })
            .transpose()?;
        Ok(Masker {
            spec: spec.clone(),
            image,
            combined: None,
        })
    }

    /// The pixel mask for frames of `width`×`height` (the grid's images).
    pub fn pixels(&mut self, width: usize, height: usize) -> Result<&PixelMask> {
        let fits = |m: &PixelMask| (m.width, m.height) == (width, height);
        if !self.combined.as_ref().is_some_and(fits) {
            let polygon = self
                .spec
                .polygon
                .as_ref()
                .map(|p| PixelMask::from_polygon(width, height, p, self.spec.outside));
            let mask = match (&self.image, polygon) {
                (Some(img), _) if !fits(img) => {
                    return Err(Error::Mismatch(format!(
                        "mask image {} is {}×{} px but the frames correlated are {width}×{height}",
                        self.spec.image.clone().unwrap_or_default().display(),
                        img.width,
                        img.height
                    )))
                }
                (Some(img), Some(p)) => img.union(&p)?,
                (Some(img), None) => img.clone(),
                (None, Some(p)) => p,
                (None, None) => unreachable!("a mask has an image or a polygon"),
            };
            self.combined = Some(mask);
        }
        Ok(self.combined.as_ref().expect("set above"))
    }

    /// Marks masked the vectors of `field` whose windows the mask covers by more than
    /// `max_fraction`; returns how many.
    pub fn apply(&mut self, field: &mut VectorField) -> Result<usize> {
        let max = self.spec.max_fraction;
        let (w, h) = (field.grid.image_width, field.grid.image_height);
        self.pixels(w, h)?.apply(field, max)
    }
}

/// The region of interest that follows the model, advanced pair after pair.
#[derive(Clone, Debug)]
pub enum Follower {
    Rectangle(AdvectedRect),
    Polygon(AdvectedPolygon),
}

impl Follower {
    pub fn new(start: &FollowRegion) -> Result<Follower> {
        Ok(match start {
            FollowRegion::Rectangle([x0, y0, x1, y1]) => {
                Follower::Rectangle(AdvectedRect::new(*x0, *y0, *x1, *y1)?)
            }
            FollowRegion::Polygon(p) => Follower::Polygon(AdvectedPolygon::new(p)),
        })
    }

    /// Moves the region from the first frame of an increment to its second with the
    /// increment as measured, given in pixels of its grid; returns the vectors outside the
    /// region at the first frame, which the increment is to be masked at (`roi::apply_mask`).
    pub fn step(&mut self, pixels: &VectorField) -> Result<Vec<bool>> {
        let outside = match self {
            Follower::Rectangle(r) => r.outside(&pixels.grid),
            Follower::Polygon(p) => p.outside(&pixels.grid)?,
        };
        match self {
            Follower::Rectangle(r) => r.advance(pixels)?,
            Follower::Polygon(p) => p.advance(pixels)?,
        }
        Ok(outside)
    }

    /// The region now (after the increments given so far).
    pub fn region(&self) -> Result<FollowRegion> {
        Ok(match self {
            Follower::Rectangle(r) => FollowRegion::Rectangle([r.x0, r.y0, r.x1, r.y1]),
            Follower::Polygon(p) => FollowRegion::Polygon(p.polygon()?),
        })
    }
}
