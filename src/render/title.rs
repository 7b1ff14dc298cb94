//! Figure titles: what is shown, of which frames, and how it is drawn; each of the two lines
//! wraps at spaces onto as many rows as the figure's width needs.

use super::axes;
use super::canvas::{Canvas, BLACK};
use super::colormap::ColourMap;
use super::figure::RenderSettings;
use super::sample::Quantity;
use super::series::{is_lagrangian, VectorsOf};
use super::text::{self, Align, VAlign};
use crate::field::VectorField;
use std::path::Path;

/// Font size of the first and second title line, in font sizes of the figure.
const SIZES: (f32, f32) = (1.15, 0.85);
/// Height of a row of the first and second line, in font sizes of the figure.
const ROWS: (f32, f32) = (1.4, 1.05);
/// Top of the first row and of the second line (when the first has one row), font sizes.
const TOPS: (f32, f32) = (0.9, 2.45);
/// Space above the plot when each line has one row, font sizes.
const HEIGHT: f32 = 3.8;

/// The two title lines, wrapped.
#[derive(Clone, Debug, PartialEq)]
pub struct Title {
    pub first: Vec<String>,
    pub second: Vec<String>,
}

impl Title {
    /// The title of `field` showing `q` with `map` at opacity `alpha`, wrapped to a figure
    /// `width` pixels wide whose font size is `font`.
    pub fn new(
        field: &VectorField,
        q: &Quantity,
        map: &ColourMap,
        alpha: f64,
        settings: &RenderSettings,
        (width, font): (usize, f32),
    ) -> Title {
        let (first, second) = lines(field, q, map, alpha, settings);
        let room = width as f32 - 2.0 * font;
        Title {
            first: wrap(&first, SIZES.0 * font, room),
            second: wrap(&second, SIZES.1 * font, room),
        }
    }

    /// Rows of each line.
    pub fn rows(&self) -> (usize, usize) {
        (self.first.len(), self.second.len())
    }
}

/// Space above the plot for `rows` rows of the two lines, in font sizes.
pub fn height(rows: (usize, usize)) -> f32 {
    HEIGHT + rows.0.saturating_sub(1) as f32 * ROWS.0 + rows.1.saturating_sub(1) as f32 * ROWS.1
}

/// Draws `title` centred across a figure `width` wide, the second line below `rows.0` rows
/// of the first (so that figures sharing `rows` put every line at the same height).
pub fn draw(canvas: &mut Canvas, title: &Title, rows: (usize, usize), font: f32, width: usize) {
    let second_top = TOPS.1 + rows.0.saturating_sub(1) as f32 * ROWS.0;
    for (i, row) in title.first.iter().enumerate() {
        let y = (TOPS.0 + i as f32 * ROWS.0) * font;
        fit(canvas, row, SIZES.0 * font, y, width, font);
    }
    for (i, row) in title.second.iter().enumerate() {
        let y = (second_top + i as f32 * ROWS.1) * font;
        fit(canvas, row, SIZES.1 * font, y, width, font);
    }
}

/// Writes `text` centred at height `y`, shrunk if a single word is wider than the figure.
fn fit(canvas: &mut Canvas, text: &str, size: f32, y: f32, width: usize, font: f32) {
    let room = width as f32 - 2.0 * font;
    let size = (size * (room / text::width(text, size)).min(1.0)).max(6.0);
    text::draw(
        canvas,
        text,
        width as f32 / 2.0,
        y,
        size,
        BLACK,
        Align::Centre,
        VAlign::Top,
    );
}

/// `text` broken at spaces into rows no wider than `room` at font `size` (a word wider than
/// the room gets a row of its own).
pub fn wrap(text: &str, size: f32, room: f32) -> Vec<String> {
    let mut rows: Vec<String> = Vec::new();
    let mut row = String::new();
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        let longer = if row.is_empty() {
            word.to_string()
        } else {
            format!("{row} {word}")
        };
        if row.is_empty() || text::width(&longer, size) <= room {
            row = longer;
        } else {
            rows.push(std::mem::replace(&mut row, word.to_string()));
        }
    }
    rows.push(row);
    rows
}

/// Title lines before wrapping: what is shown, of which frames (and where, for material
/// points); then the grid, counts, colour settings and what the arrows are.
pub fn lines(
    field: &VectorField,
    q: &Quantity,
    map: &ColourMap,
    alpha: f64,
    settings: &RenderSettings,
) -> (String, String) {
    let names: Vec<String> = field
        .provenance
        .input_files
        .iter()
        .map(|p| {
            Path::new(p)
                .file_name()
                .map_or_else(|| p.clone(), |n| n.to_string_lossy().into_owned())
        })
        .collect();
    let frames = if names.is_empty() {
        settings.source.clone().unwrap_or_default()
    } else {
        names.join(" → ")
    };
    let mut first = if q.long_name.is_empty() {
        q.name.clone()
    } else {
        format!("{}: {}", q.name, q.long_name)
    };
    if !frames.is_empty() {
        first = format!("{first} — {frames}");
    }
    if let Some(caption) = settings.caption.as_deref().filter(|c| !c.is_empty()) {
        first = format!("{first} · {caption}");
    }
    if is_lagrangian(&q.name) {
        first = format!("{first} · {}", settings.placement.describe());
    }
    let g = &field.grid;
    let engine = if field.provenance.engine.is_empty() {
        String::new()
    } else {
        format!(" · engine {}", field.provenance.engine)
    };
    let limits = if map.lo == -map.hi {
        format!("±{}", axes::significant(map.hi, 3))
    } else {
        format!(
            "{} to {}",
            axes::significant(map.lo, 3),
            axes::significant(map.hi, 3)
        )
    };
    let arrows = match settings.vectors_of {
        VectorsOf::Increment => String::new(),
        of => format!(" · arrows: {}", of.describe()),
    };
    let second = format!(
        "window {}×{} px, step {}×{} px · {} vectors, {} valid{engine} · {} {limits} · opacity {alpha}{arrows}",
        g.window_x,
        g.window_y,
        g.step_x,
        g.step_y,
        field.len(),
        field.valid_count(),
        map.name(),
    );
    (first, second)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrapping_keeps_every_word_in_order_within_the_room() {
        let text = "gmax: maximum shear strain e1 - e2 — frame_000001.tif → frame_000002.tif";
        let rows = wrap(text, 20.0, 300.0);
        assert!(rows.len() >= 3, "{rows:?}");
        assert_eq!(rows.join(" "), text);
        for r in &rows {
            assert!(text::width(r, 20.0) <= 300.0 || !r.contains(' '), "{r}");
        }
        assert_eq!(wrap("short", 20.0, 300.0), ["short"]);
        assert_eq!(height((1, 1)), HEIGHT);
    }
}
