//! The check before a long run: frame A as the correlation sees it (after the pre-processing
//! chain), with the interrogation windows, the region of interest, the static mask and the
//! followed region drawn over it, and the number of vectors the run will give.
//!
//! Colours: windows blue, vector positions blue dots, ROI yellow, followed region cyan,
//! masked pixels mixed 45 % with red. One image pixel is one figure pixel up to
//! [`MAX_SIDE`]; larger frames are averaged down (pixel (x, y) is drawn at ((x + ½)·s − ½,
//! (y + ½)·s − ½) for the scale s).

use super::background::{area_average, auto_range, grey};
use super::canvas::{Canvas, Rgb};
use super::text::{self, Align, VAlign};
use crate::error::Result;
use crate::grid::{Grid, Roi};
use crate::image::Image;
use crate::roi::PixelMask;

/// Largest side of the preview (px).
pub const MAX_SIDE: usize = 2048;

pub const WINDOW_COLOUR: Rgb = [40, 90, 255];
pub const ROI_COLOUR: Rgb = [255, 220, 0];
pub const FOLLOW_COLOUR: Rgb = [0, 230, 230];
pub const MASK_COLOUR: Rgb = [255, 0, 0];
/// Opacity of the mask's colour over the frame.
pub const MASK_ALPHA: f32 = 0.45;

/// What is drawn over the frame.
#[derive(Clone, Debug)]
pub struct Layers<'a> {
    /// The grid of the final pass.
    pub grid: Grid,
    pub roi: Option<Roi>,
    /// The static mask and the masked fraction of a window above which its vector is masked.
    pub mask: Option<(&'a PixelMask, f64)>,
    /// The followed region's outline (pixels, closed).
    pub follow: Option<Vec<(f64, f64)>>,
}

/// The figure and what it counts.
pub struct Preview {
    pub canvas: Canvas,
    /// Vectors of the grid.
    pub vectors: usize,
    /// Of those, the ones the static mask masks.
    pub masked: usize,
    /// Figure pixels per image pixel.
    pub scale: f64,
}

impl Preview {
    /// "N × M = K vectors (J masked)".
    pub fn summary(&self, grid: &Grid) -> String {
        let masked = if self.masked > 0 {
            format!(", {} masked", self.masked)
        } else {
            String::new()
        };
        format!(
            "{} × {} = {} vectors{masked}; windows {}×{} px every {}×{} px",
            grid.nx, grid.ny, self.vectors, grid.window_x, grid.window_y, grid.step_x, grid.step_y
        )
    }
}

/// Draws the preview of `frame` (already pre-processed) with `layers`.
pub fn preview(frame: &Image, layers: &Layers) -> Result<Preview> {
    let s = (MAX_SIDE as f64 / frame.width.max(frame.height) as f64).min(1.0);
    let (w, h) = (
        ((frame.width as f64 * s).round() as usize).max(1),
        ((frame.height as f64 * s).round() as usize).max(1),
    );
    let mut canvas = Canvas::new(w, h)?;
    let view = area_average(frame, w, h);
    let range = auto_range(&view);
    for (k, &v) in view.iter().enumerate() {
        let g = (grey(v, range) * 255.0).round() as u8;
        canvas.put((k % w) as i64, (k / w) as i64, [g, g, g]);
    }
    let at = |x: f64, y: f64| (((x + 0.5) * s) as f32, ((y + 0.5) * s) as f32);
    let mut masked = 0;
    if let Some((mask, max_fraction)) = layers.mask {
        for cy in 0..h {
            let row = (((cy as f64 + 0.5) / s) as usize).min(mask.height - 1);
            for cx in 0..w {
                let col = (((cx as f64 + 0.5) / s) as usize).min(mask.width - 1);
                if mask.is_masked(col, row) {
                    canvas.blend(cx as i64, cy as i64, MASK_COLOUR, MASK_ALPHA);
                }
            }
        }
        masked = mask
            .window_fractions(&layers.grid)?
            .iter()
            .filter(|&&f| f > max_fraction)
            .count();
    }
    draw_windows(&mut canvas, &layers.grid, &at);
    if let Some(r) = &layers.roi {
        let (l, t) = at(r.x0 as f64, r.y0 as f64);
        let (rt, b) = at(r.x1 as f64 - 1.0, r.y1 as f64 - 1.0);
        canvas.outline((l, t, rt, b), 1.0, ROI_COLOUR);
    }
    if let Some(outline) = &layers.follow {
        let mut points: Vec<(f32, f32)> = outline.iter().map(|&(x, y)| at(x, y)).collect();
        points.extend(points.first().copied());
        canvas.polyline(&points, 1.5, FOLLOW_COLOUR);
    }
    let mut p = Preview {
        canvas,
        vectors: layers.grid.len(),
        masked,
        scale: s,
    };
    let label = p.summary(&layers.grid);
    let size = 14.0;
    let width = text::width(&label, size);
    p.canvas
        .fill_rect(2.0, 2.0, width + 8.0, size + 8.0, [0, 0, 0]);
    text::draw(
        &mut p.canvas,
        &label,
        6.0,
        6.0,
        size,
        [255, 255, 255],
        Align::Left,
        VAlign::Top,
    );
    Ok(p)
}

/// The windows that tile the grid without overlapping (every window/step-th in each
/// direction), outlined through their outer pixels, and a dot at every vector position.
fn draw_windows(canvas: &mut Canvas, g: &Grid, at: &dyn Fn(f64, f64) -> (f32, f32)) {
    let (kx, ky) = (
        (g.window_x / g.step_x).max(1),
        (g.window_y / g.step_y).max(1),
    );
    for iy in (0..g.ny).step_by(ky) {
        for ix in (0..g.nx).step_by(kx) {
            let (c0, r0) = g.window_origin(iy * g.nx + ix);
            let (l, t) = at(c0 as f64, r0 as f64);
            let (r, b) = at(
                (c0 + g.window_x) as f64 - 1.0,
                (r0 + g.window_y) as f64 - 1.0,
            );
            canvas.outline((l, t, r, b), 1.0, WINDOW_COLOUR);
        }
    }
    for iy in 0..g.ny {
        for ix in 0..g.nx {
            let (x, y) = at(g.x(ix), g.y(iy));
            canvas.fill_rect(x - 1.0, y - 1.0, 2.0, 2.0, WINDOW_COLOUR);
        }
    }
}
