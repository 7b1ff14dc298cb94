//! The colour bar: the map at full opacity from its lower limit (bottom) to its upper limit
//! (top), ticks at nice values, and the quantity's name and units along it.

use super::axes::{label, nice_step, ticks};
use super::canvas::{Canvas, BLACK};
use super::colormap::ColourMap;
use super::text::{self, Align, VAlign};

/// Draws the bar in the rectangle (x, y, w, h) with ticks and labels to its right; `title`
/// is written turned along the bar beyond the labels.
#[allow(clippy::too_many_arguments)]
pub fn draw(
    canvas: &mut Canvas,
    map: &ColourMap,
    x: f32,
    y: f32,
    w: f32,
    h: f32,
    title: &str,
    font: f32,
) {
    let (x0, y0) = (x.round() as i64, y.round() as i64);
    let (wi, hi) = (w.round().max(1.0) as i64, h.round().max(2.0) as i64);
    for r in 0..hi {
        // Row centres from the top: position 1 at the top row, 0 at the bottom row.
        let t = 1.0 - (r as f64 + 0.5) / hi as f64;
        let c = map.colour_at(t);
        for c0 in 0..wi {
            canvas.put(x0 + c0, y0 + r, c);
        }
    }
    let line = (font / 14.0).max(1.0);
    let (left, right, top, bottom) = (x0 as f32, (x0 + wi) as f32, y0 as f32, (y0 + hi) as f32);
    canvas.outline((left, top, right, bottom), line, BLACK);
    let step = nice_step(map.hi - map.lo, 5);
    let tick = 0.35 * font;
    let mut widest: f32 = 0.0;
    for v in ticks(map.lo, map.hi, step) {
        let py = bottom - ((v - map.lo) / (map.hi - map.lo)) as f32 * (bottom - top);
        canvas.polyline(&[(right, py), (right + tick, py)], line, BLACK);
        let t = label(v, step);
        widest = widest.max(text::width(&t, font));
        text::draw(
            canvas,
            &t,
            right + tick + 0.25 * font,
            py,
            font,
            BLACK,
            Align::Left,
            VAlign::Middle,
        );
    }
    let title_x = right + tick + 0.25 * font + widest + 0.9 * font;
    text::draw_vertical(canvas, title, title_x, (top + bottom) / 2.0, font, BLACK);
}
