//! An animated PNG of a series of fields: every frame drawn like [`render`] with the colour
//! limits, map, arrow scale and title layout shared by all frames, so that a colour or a
//! length means the same throughout and every frame has one size; each frame's title names
//! its own pair. Frames are drawn and compressed one at a time.

use super::colormap::ColourMap;
use super::figure::{figure_size, render, title_rows, title_text, vector_plan, RenderSettings};
use super::sample::quantity;
use super::title::Title;
use crate::error::{Error, Result};
use crate::field::VectorField;
use crate::image::Image;
use crate::image_io::atomic::write_atomically;
use std::path::Path;

/// How the series is played.
#[derive(Clone, Debug, PartialEq)]
pub struct AnimationSettings {
    /// Drawing of each frame; absent limits and arrow scale are computed over the series.
    pub render: RenderSettings,
    /// Display time of each frame, milliseconds.
    pub delay_ms: u16,
    /// Number of plays, 0 for endless.
    pub loops: u32,
}

/// The drawing settings of each frame: its caption (added to its first title line: its pair
/// and times; one per frame, or none), and the colour map, arrow scale and title rows shared
/// by all frames.
pub fn frame_settings(
    fields: &[VectorField],
    captions: &[String],
    settings: &AnimationSettings,
) -> Result<Vec<RenderSettings>> {
    if !captions.is_empty() && captions.len() != fields.len() {
        return Err(Error::Mismatch(format!(
            "{} captions for {} frames",
            captions.len(),
            fields.len()
        )));
    }
    let common = shared(fields, &settings.render)?;
    let mut frames: Vec<RenderSettings> = (0..fields.len())
        .map(|k| RenderSettings {
            caption: captions.get(k).cloned().or(common.caption.clone()),
            ..common.clone()
        })
        .collect();
    // Over an image or not, the title's opacity may differ: room for the longer.
    let mut rows = common.title_rows;
    for (f, s) in fields.iter().zip(&frames) {
        for over_image in [false, true] {
            let r = title_rows(f, over_image, s)?;
            rows = (rows.0.max(r.0), rows.1.max(r.1));
        }
    }
    frames.iter_mut().for_each(|s| s.title_rows = rows);
    Ok(frames)
}

/// The title each frame of the animation is drawn with (`over_image`: frames have images).
pub fn frame_titles(
    fields: &[VectorField],
    captions: &[String],
    over_image: bool,
    settings: &AnimationSettings,
) -> Result<Vec<Title>> {
    let frames = frame_settings(fields, captions, settings)?;
    fields
        .iter()
        .zip(&frames)
        .map(|(f, s)| title_text(f, over_image, s))
        .collect()
}

/// The colour map and arrow scale shared by all frames.
fn shared(fields: &[VectorField], settings: &RenderSettings) -> Result<RenderSettings> {
    let mut out = settings.clone();
    if settings.limits.is_none() {
        let mut all = Vec::new();
        for f in fields {
            all.extend(quantity(f, &settings.show)?.values);
        }
        let map = ColourMap::auto(settings.map, &all)?;
        out.limits = Some((map.lo, map.hi));
        out.map = map.kind;
    }
    if settings.vector_scale.is_none() {
        let mut smallest: Option<f64> = None;
        for f in fields {
            if let Some(plan) = vector_plan(f, settings)? {
                smallest = Some(smallest.map_or(plan.scale, |s| s.min(plan.scale)));
            }
        }
        out.vector_scale = smallest;
    }
    Ok(out)
}

/// Writes `fields` as an animated PNG at `path`; `image(k)` gives frame k's image, if any.
pub fn animate(
    fields: &[VectorField],
    image: impl FnMut(usize) -> Result<Option<Image>>,
    settings: &AnimationSettings,
    path: &Path,
) -> Result<()> {
    animate_captioned(fields, &[], image, settings, path)
}

/// [`animate`] with a caption per frame in its title (see [`frame_settings`]).
pub fn animate_captioned(
    fields: &[VectorField],
    captions: &[String],
    mut image: impl FnMut(usize) -> Result<Option<Image>>,
    settings: &AnimationSettings,
    path: &Path,
) -> Result<()> {
    let first = fields
        .first()
        .ok_or_else(|| Error::Settings("an animation needs at least one field".into()))?;
    let size = (first.grid.image_width, first.grid.image_height);
    if let Some(k) = fields
        .iter()
        .position(|f| (f.grid.image_width, f.grid.image_height) != size)
    {
        return Err(Error::Mismatch(format!(
            "field {k} was measured on {}×{} px, field 0 on {}×{} px",
            fields[k].grid.image_width, fields[k].grid.image_height, size.0, size.1
        )));
    }
    let frames = frame_settings(fields, captions, settings)?;
    let out_err = |e: png::EncodingError| Error::Output {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let mut draw = |k: usize| -> Result<Vec<u8>> {
        let img = image(k)?;
        Ok(render(&fields[k], img.as_ref(), &frames[k])?.canvas.rgb())
    };
    let (fw, fh) = figure_size(first, false, &frames[0])?;
    let (fw, fh) = (fw as u32, fh as u32);
    write_atomically(path, |w| {
        let mut enc = png::Encoder::new(w, fw, fh);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_animated(fields.len() as u32, settings.loops)
            .map_err(out_err)?;
        enc.set_frame_delay(settings.delay_ms, 1000)
            .map_err(out_err)?;
        enc.add_itxt_chunk("Software".into(), format!("tecpiv {}", crate::VERSION))
            .map_err(out_err)?;
        let mut writer = enc.write_header().map_err(out_err)?;
        for k in 0..fields.len() {
            writer.write_image_data(&draw(k)?).map_err(out_err)?;
        }
        writer.finish().map_err(out_err)
    })
}
