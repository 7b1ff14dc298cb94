//! Text in figures, with DejaVu Sans embedded in the binary (assets/fonts, Bitstream Vera
//! licence) so that a fresh machine without fonts draws the same figure.

use super::canvas::{Canvas, Rgb};
use ab_glyph::{point, Font, FontRef, GlyphId, ScaleFont};
use std::sync::OnceLock;

static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(FONT_BYTES).expect("the embedded font parses"))
}

/// Where the anchor point sits on the text, horizontally.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Align {
    Left,
    Centre,
    Right,
}

/// Where the anchor point sits on the text, vertically.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VAlign {
    /// The anchor is at the top of the tallest letters.
    Top,
    /// The anchor is halfway up the capital letters.
    Middle,
    /// The anchor is on the baseline.
    Baseline,
}

/// The glyphs of `text` at font size `size`, each with its kerned pen position from `start`,
/// and the pen position after the last.
fn layout(text: &str, size: f32, start: f32) -> (Vec<(GlyphId, f32)>, f32) {
    let f = font().as_scaled(size);
    let mut x = start;
    let mut prev = None;
    let mut glyphs = Vec::with_capacity(text.len());
    for c in text.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = prev {
            x += f.kern(p, id);
        }
        glyphs.push((id, x));
        x += f.h_advance(id);
        prev = Some(id);
    }
    (glyphs, x)
}

/// Width of `text` in pixels at font size `size` (pixels per em).
pub fn width(text: &str, size: f32) -> f32 {
    layout(text, size, 0.0).1
}

/// Coverage of `text` on its own tight raster: (width, height, coverage, baseline row).
fn raster(text: &str, size: f32) -> (usize, usize, Vec<f32>, f32) {
    let f = font().as_scaled(size);
    let (ascent, descent) = (f.ascent(), f.descent());
    let w = width(text, size).ceil() as usize + 2;
    let h = (ascent - descent).ceil() as usize + 2;
    let mut cov = vec![0.0f32; w * h];
    for (id, x) in layout(text, size, 1.0).0 {
        let glyph = id.with_scale_and_position(size, point(x, 1.0 + ascent));
        if let Some(outline) = font().outline_glyph(glyph) {
            let b = outline.px_bounds();
            outline.draw(|gx, gy, c| {
                let (px, py) = (b.min.x as i64 + gx as i64, b.min.y as i64 + gy as i64);
                if px >= 0 && py >= 0 && (px as usize) < w && (py as usize) < h {
                    let k = py as usize * w + px as usize;
                    cov[k] = (cov[k] + c).min(1.0);
                }
            });
        }
    }
    (w, h, cov, 1.0 + ascent)
}

/// Offsets of the raster's top-left from the anchor, along and across the text.
fn offsets(w: usize, baseline: f32, size: f32, align: Align, valign: VAlign) -> (f32, f32) {
    let dx = match align {
        Align::Left => -1.0,
        Align::Centre => -(w as f32) / 2.0,
        Align::Right => -(w as f32) + 1.0,
    };
    let cap = 0.73 * size;
    let dy = match valign {
        VAlign::Top => -(baseline - cap),
        VAlign::Middle => -(baseline - cap / 2.0),
        VAlign::Baseline => -baseline,
    };
    (dx, dy)
}

/// Draws `text` horizontally with its anchor at (x, y).
#[allow(clippy::too_many_arguments)]
pub fn draw(
    canvas: &mut Canvas,
    text: &str,
    x: f32,
    y: f32,
    size: f32,
    colour: Rgb,
    align: Align,
    valign: VAlign,
) {
    let (w, h, cov, baseline) = raster(text, size);
    let (dx, dy) = offsets(w, baseline, size, align, valign);
    let (x0, y0) = ((x + dx).round() as i64, (y + dy).round() as i64);
    for r in 0..h {
        for c in 0..w {
            canvas.blend(x0 + c as i64, y0 + r as i64, colour, cov[r * w + c]);
        }
    }
}

/// Draws `text` turned 90° counter-clockwise (read from bottom to top), centred on (x, y).
pub fn draw_vertical(canvas: &mut Canvas, text: &str, x: f32, y: f32, size: f32, colour: Rgb) {
    let (w, h, cov, baseline) = raster(text, size);
    let (dx, dy) = offsets(w, baseline, size, Align::Centre, VAlign::Middle);
    // Raster (c, r) → canvas (x + (r + dy), y − (c + dx)).
    for r in 0..h {
        for c in 0..w {
            let px = (x + r as f32 + dy).round() as i64;
            let py = (y - c as f32 - dx).round() as i64;
            canvas.blend(px, py, colour, cov[r * w + c]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_font_draws_ink_where_the_text_is() {
        assert!(width("0123", 20.0) > width("01", 20.0));
        let mut canvas = Canvas::new(120, 40).unwrap();
        draw(
            &mut canvas,
            "tecpiv",
            60.0,
            20.0,
            20.0,
            [0, 0, 0],
            Align::Centre,
            VAlign::Middle,
        );
        let dark = |x0: usize, x1: usize| {
            (0..40)
                .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                .filter(|&(x, y)| canvas.get(x, y)[0] < 128)
                .count()
        };
        assert!(dark(35, 85) > 50, "ink in the middle");
        assert_eq!(dark(0, 20) + dark(100, 120), 0, "no ink far from the text");
    }
}
