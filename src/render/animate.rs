//! An animated PNG of a series of fields: every frame drawn like [`render`] with the colour
//! limits, map and arrow scale shared by all frames, so that a colour or a length means the
//! same throughout. Frames are drawn and compressed one at a time.

use super::colormap::ColourMap;
use super::figure::{figure_size, render, vector_plan, RenderSettings};
use super::sample::quantity;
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
    let frame_settings = shared(fields, &settings.render)?;
    let out_err = |e: png::EncodingError| Error::Output {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let mut draw = |k: usize| -> Result<Vec<u8>> {
        let img = image(k)?;
        Ok(render(&fields[k], img.as_ref(), &frame_settings)?
            .canvas
            .rgb())
    };
    let (fw, fh) = figure_size(first, &frame_settings)?;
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
