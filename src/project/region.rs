//! The `[mask]` and `[roi]` sections: a static mask applied to every pair's field, and a
//! region of interest that follows the model through the series (see [`crate::roi`]).

use super::file::{FollowKind, MaskSection, RoiSection};
use super::images;
use crate::error::{Error, Result};
use crate::roi::Polygon;
use std::path::{Path, PathBuf};

/// Pixels masked in every frame: from a mask image, a polygon, or both (their union).
#[derive(Clone, Debug, PartialEq)]
pub struct StaticMask {
    /// Mask image, non-zero pixels masked.
    pub image: Option<PathBuf>,
    pub polygon: Option<Polygon>,
    /// The polygon outlines the model: mask what lies outside it.
    pub outside: bool,
    /// A vector is masked when more than this fraction of its window is masked.
    pub max_fraction: f64,
}

/// The starting region of interest that follows the model.
#[derive(Clone, Debug, PartialEq)]
pub enum FollowRegion {
    /// [x0, y0, x1, y1] in pixels; each edge moves with the mean normal displacement along it.
    Rectangle([f64; 4]),
    /// Vertices tracked as material points (already densified to `max_edge`).
    Polygon(Polygon),
}

type Bad<'a> = &'a dyn Fn(&str, String) -> Error;

fn reason(e: &Error) -> String {
    match e {
        Error::Settings(m) => m.clone(),
        other => other.to_string(),
    }
}

pub fn mask(section: &MaskSection, base: &Path, bad: Bad) -> Result<StaticMask> {
    let polygon = section
        .polygon
        .as_deref()
        .map(Polygon::parse)
        .transpose()
        .map_err(|e| bad("mask.polygon", reason(&e)))?;
    if section.image.is_none() && polygon.is_none() {
        return Err(bad(
            "mask",
            "needs `image` (a mask image, non-zero pixels masked) or `polygon`".into(),
        ));
    }
    if section.outside && polygon.is_none() {
        return Err(bad("mask.outside", "only used with `polygon`".into()));
    }
    let f = section.max_fraction;
    if !(0.0..1.0).contains(&f) {
        return Err(bad(
            "mask.max_fraction",
            format!("{f} must be a fraction, 0 ≤ max_fraction < 1"),
        ));
    }
    Ok(StaticMask {
        image: section.image.as_ref().map(|p| images::resolve(base, p)),
        polygon,
        outside: section.outside,
        max_fraction: f,
    })
}

pub fn follow(section: &RoiSection, bad: Bad) -> Result<FollowRegion> {
    match section.follow {
        FollowKind::Rectangle => {
            if section.polygon.is_some() || section.max_edge.is_some() {
                return Err(bad(
                    "roi.polygon",
                    "`polygon` and `max_edge` are for follow = \"polygon\"".into(),
                ));
            }
            let [x0, y0, x1, y1] = section.rectangle.ok_or_else(|| {
                bad(
                    "roi.rectangle",
                    "follow = \"rectangle\" needs rectangle = [x0, y0, x1, y1] in pixels".into(),
                )
            })?;
            crate::roi::AdvectedRect::new(x0, y0, x1, y1)
                .map_err(|e| bad("roi.rectangle", reason(&e)))?;
            Ok(FollowRegion::Rectangle([x0, y0, x1, y1]))
        }
        FollowKind::Polygon => {
            if section.rectangle.is_some() {
                return Err(bad(
                    "roi.rectangle",
                    "`rectangle` is for follow = \"rectangle\"".into(),
                ));
            }
            let text = section.polygon.as_deref().ok_or_else(|| {
                bad(
                    "roi.polygon",
                    "follow = \"polygon\" needs polygon = \"x0,y0;x1,y1;x2,y2;…\" in pixels".into(),
                )
            })?;
            let mut p = Polygon::parse(text).map_err(|e| bad("roi.polygon", reason(&e)))?;
            if let Some(edge) = section.max_edge {
                p = p
                    .densified(edge)
                    .map_err(|e| bad("roi.max_edge", reason(&e)))?;
            }
            Ok(FollowRegion::Polygon(p))
        }
    }
}
