//! Line plots of series against one abscissa, one stacked panel per quantity (their units
//! differ), sharing the horizontal axis.

use super::axes::{label, nice_step, ticks, AxisMap};
use super::canvas::{Canvas, Rgb, BLACK, WHITE};
use super::text::{self, Align, VAlign};
use crate::error::{Error, Result};

/// One curve; breaks where values are NaN.
pub struct Series<'a> {
    pub label: String,
    pub values: &'a [f64],
    pub dashed: bool,
}

/// Colour of the first solid curve of each panel; dashed curves are black.
pub const MEASURED: Rgb = [31, 119, 180];

/// Colours of the solid curves of a panel, in their order (then repeated).
const SOLID: [Rgb; 5] = [
    MEASURED,
    [214, 39, 40],
    [44, 160, 44],
    [255, 127, 14],
    [148, 103, 189],
];

/// The colour of each series of a panel: solid ones through [`SOLID`], dashed ones black.
fn colours(series: &[Series]) -> Vec<Rgb> {
    let mut solid = 0;
    series
        .iter()
        .map(|s| {
            if s.dashed {
                BLACK
            } else {
                solid += 1;
                SOLID[(solid - 1) % SOLID.len()]
            }
        })
        .collect()
}

/// Lower and upper value of a panel, padded by 5 % (± 1 for a flat curve).
fn value_range(series: &[Series]) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for &v in s.values.iter().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if lo > hi {
        return (-1.0, 1.0);
    }
    if hi - lo <= f64::EPSILON * hi.abs().max(lo.abs()).max(1e-300) {
        let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        return (lo - pad, hi + pad);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Draws the panels; `x` is the abscissa of every series.
pub fn plot(
    x: &[f64],
    x_title: &str,
    panels: &[(String, Vec<Series>)],
    title: &str,
    width: usize,
) -> Result<Canvas> {
    if panels.is_empty() || x.len() < 2 {
        return Err(Error::Settings("nothing to plot".into()));
    }
    if !(400..=20_000).contains(&width) {
        return Err(Error::Settings(format!(
            "plot width {width} px: need 400 to 20000"
        )));
    }
    let font = (width as f32 / 70.0).clamp(11.0, 22.0);
    let left = (7.5 * font).round() as usize;
    let right = (1.5 * font).round() as usize;
    let top = (3.0 * font).round() as usize;
    let gap = (2.2 * font).round() as usize;
    let bottom = (4.0 * font).round() as usize;
    let pw = width - left - right;
    let ph = ((0.32 * width as f32).max(9.0 * font)) as usize;
    let height = top + panels.len() * ph + (panels.len() - 1) * gap + bottom;
    let mut canvas = Canvas::new(width, height)?;
    let (x_lo, x_hi) = (x[0].min(x[x.len() - 1]), x[0].max(x[x.len() - 1]));
    let x_axis = AxisMap {
        lo: x_lo,
        hi: x_hi,
        start: left as f32,
        len: pw as f32,
    };
    let line = (font / 13.0).max(1.0);
    let x_step = nice_step(x_hi - x_lo, (pw as f32 / (5.0 * font)).max(2.0) as usize);
    for (p, (panel_title, series)) in panels.iter().enumerate() {
        let y0 = top + p * (ph + gap);
        let (lo, hi) = value_range(series);
        // Values grow upwards: the top edge is `hi`.
        let y_axis = AxisMap {
            lo: hi,
            hi: lo,
            start: y0 as f32,
            len: ph as f32,
        };
        let (l, r, t, b) = (left as f32, (left + pw) as f32, y0 as f32, (y0 + ph) as f32);
        let grid_grey = [225, 225, 225];
        let y_step = nice_step(hi - lo, (ph as f32 / (2.5 * font)).max(2.0) as usize);
        for v in ticks(x_lo, x_hi, x_step) {
            let px = x_axis.to_px(v);
            canvas.polyline(&[(px, t), (px, b)], line, grid_grey);
            canvas.polyline(&[(px, b), (px, b + 0.4 * font)], line, BLACK);
            if p + 1 == panels.len() {
                let s = label(v, x_step);
                text::draw(
                    &mut canvas,
                    &s,
                    px,
                    b + 0.65 * font,
                    font,
                    BLACK,
                    Align::Centre,
                    VAlign::Top,
                );
            }
        }
        let mut widest: f32 = 0.0;
        for v in ticks(lo, hi, y_step) {
            let py = y_axis.to_px(v);
            canvas.polyline(&[(l, py), (r, py)], line, grid_grey);
            canvas.polyline(&[(l - 0.4 * font, py), (l, py)], line, BLACK);
            let s = label(v, y_step);
            widest = widest.max(text::width(&s, font));
            text::draw(
                &mut canvas,
                &s,
                l - 0.65 * font,
                py,
                font,
                BLACK,
                Align::Right,
                VAlign::Middle,
            );
        }
        if lo < 0.0 && hi > 0.0 {
            let py = y_axis.to_px(0.0);
            canvas.polyline(&[(l, py), (r, py)], line, [150, 150, 150]);
        }
        let colour_of = colours(series);
        for (s, &colour) in series.iter().zip(&colour_of) {
            let width = if s.dashed { 1.2 * line } else { 1.8 * line };
            for run in runs(x, s.values, &x_axis, &y_axis) {
                if s.dashed {
                    canvas.polyline_dashed(&run, width, colour, 1.2 * font);
                } else {
                    canvas.polyline(&run, width, colour);
                }
            }
        }
        canvas.polyline(&[(l, t), (r, t), (r, b), (l, b), (l, t)], line, BLACK);
        let title_x = l - 0.65 * font - widest - 0.9 * font;
        text::draw_vertical(
            &mut canvas,
            panel_title,
            title_x,
            (t + b) / 2.0,
            font,
            BLACK,
        );
        // Legend, top right inside the panel, on a white box.
        let legend_w = series
            .iter()
            .map(|s| text::width(&s.label, 0.9 * font))
            .fold(0.0f32, f32::max)
            + 4.6 * font;
        let legend_h = 1.3 * font * series.len() as f32 + 0.4 * font;
        canvas.fill_rect(
            r - legend_w - 0.2 * font,
            t + 0.2 * font,
            legend_w,
            legend_h,
            WHITE,
        );
        let mut ly = t + 0.9 * font;
        for (s, &colour) in series.iter().zip(&colour_of) {
            let lx = r - 0.8 * font - text::width(&s.label, 0.9 * font);
            let seg = [(lx - 3.2 * font, ly), (lx - 0.6 * font, ly)];
            if s.dashed {
                canvas.polyline_dashed(&seg, 1.2 * line, colour, 0.7 * font);
            } else {
                canvas.polyline(&seg, 1.8 * line, colour);
            }
            text::draw(
                &mut canvas,
                &s.label,
                lx,
                ly,
                0.9 * font,
                BLACK,
                Align::Left,
                VAlign::Middle,
            );
            ly += 1.3 * font;
        }
    }
    let last_bottom = (top + panels.len() * ph + (panels.len() - 1) * gap) as f32;
    text::draw(
        &mut canvas,
        x_title,
        left as f32 + pw as f32 / 2.0,
        last_bottom + 2.2 * font,
        font,
        BLACK,
        Align::Centre,
        VAlign::Top,
    );
    text::draw(
        &mut canvas,
        title,
        width as f32 / 2.0,
        0.9 * font,
        1.1 * font,
        BLACK,
        Align::Centre,
        VAlign::Top,
    );
    Ok(canvas)
}

/// Figure-pixel polylines of the finite stretches of a series.
fn runs(x: &[f64], y: &[f64], xa: &AxisMap, ya: &AxisMap) -> Vec<Vec<(f32, f32)>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for (&xv, &yv) in x.iter().zip(y) {
        if yv.is_finite() {
            cur.push((xa.to_px(xv), ya.to_px(yv)));
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}
