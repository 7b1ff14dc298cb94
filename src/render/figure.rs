//! A field figure: grey model view, semi-transparent colour map of one quantity, arrows,
//! colour bar, title and axes, drawn at output size.
//!
//! The plot maps the image's full extent (pixel edges −0.5 … W − 0.5) onto `plot.w × plot.h`
//! figure pixels, so figure pixel (X, Y) of the plot (from its top-left corner) has its centre
//! at image coordinates x = (X + ½)·W / plot.w − ½, y = (Y + ½)·H / plot.h − ½. Its colour is
//!
//! - `out = round((1 − α)·255·g + α·c)` per channel where the quantity has a sample q there
//!   (see [`Sampler`]), with g the grey level of the view and c the map's colour of q;
//! - `out = round(255·g)` elsewhere (outside the vectors' rectangle or in holes).
//!
//! g is the image averaged over the area of the figure pixel (see [`background`]) and
//! stretched linearly from `grey_range.0` (black) to `grey_range.1` (white); without an image,
//! g = [`NO_IMAGE_GREY`] and α defaults to 1.

use super::axes::{self, AxesStyle, AxisMap};
use super::background::{self, area_average};
use super::canvas::{Canvas, Rgb, BLACK};
use super::colormap::{ColourMap, MapKind};
use super::colourbar;
use super::sample::{quantity, Quantity, Sampler};
use super::series::{arrow_field, is_lagrangian, MovedRaster, Placement, VectorsOf};
use super::text::{self, Align, VAlign};
use super::title::{self, Title};
use super::vectors::{self, round_125, VectorPlan, FLAGGED};
use crate::error::{Error, Result};
use crate::field::{Status, VectorField};
use crate::image::Image;
use rayon::prelude::*;
use std::path::Path;

/// Grey level of the view when no image is given.
pub const NO_IMAGE_GREY: f64 = 0.92;
/// Default colour opacity over an image.
pub const DEFAULT_ALPHA: f64 = 0.6;
/// Default figure width in pixels.
pub const DEFAULT_WIDTH: usize = 1600;

/// What to draw and how.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    /// Quantity shown in colour: u, v, mag, snr, peak_ratio or an extra (exy, omega, …).
    pub show: String,
    /// Figure width in pixels; the height follows the image's aspect ratio.
    pub width: usize,
    /// Colour limits; automatic (see [`ColourMap::auto`]) when absent.
    pub limits: Option<(f64, f64)>,
    pub map: MapKind,
    /// Colour opacity in [0, 1]; [`DEFAULT_ALPHA`] over an image, 1 without.
    pub alpha: Option<f64>,
    /// About this many arrows across the plot; automatic when absent, none for 0.
    pub vectors: Option<usize>,
    /// Figure pixels per pixel of displacement, to keep arrows comparable across figures.
    pub vector_scale: Option<f64>,
    /// Image values drawn black and white; automatic (see [`background::auto_range`]).
    pub grey_range: Option<(f32, f32)>,
    /// Pixels per millimetre for axes in mm; else taken from the field's provenance
    /// (`scale_px_per_mm`), else axes in pixels.
    pub px_per_mm: Option<f64>,
    /// Names the frame in the title when the field's provenance lists no input files.
    pub source: Option<String>,
    /// Added to the first title line: which pair of a series, and its times.
    pub caption: Option<String>,
    /// Which displacement the arrows show: the pair's, or a cumulative one of a series.
    pub vectors_of: VectorsOf,
    /// Where a Lagrangian quantity of a series is drawn.
    pub placement: Placement,
    /// At least this many rows of the first and second title line, so that the frames of an
    /// animation share one layout.
    pub title_rows: (usize, usize),
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            show: "mag".into(),
            width: DEFAULT_WIDTH,
            limits: None,
            map: MapKind::Auto,
            alpha: None,
            vectors: None,
            vector_scale: None,
            grey_range: None,
            px_per_mm: None,
            source: None,
            caption: None,
            vectors_of: VectorsOf::Increment,
            placement: Placement::Start,
            title_rows: (1, 1),
        }
    }
}

/// A rectangle of figure pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelRect {
    pub x: usize,
    pub y: usize,
    pub w: usize,
    pub h: usize,
}

/// A drawn figure and the numbers that define its colours.
pub struct Figure {
    pub canvas: Canvas,
    /// Where the image is drawn.
    pub plot: PixelRect,
    pub map: ColourMap,
    pub alpha: f64,
    /// The grey stretch used, or `None` without an image.
    pub grey_range: Option<(f32, f32)>,
    pub vectors: Option<VectorPlan>,
    /// Reference arrow: its value and units ("px" or "mm").
    pub reference: Option<(f64, &'static str)>,
    pub quantity: Quantity,
}

/// Pixels per millimetre recorded in the field's settings (post-processing `scale_px_per_mm`).
pub fn scale_from_provenance(field: &VectorField) -> Option<f64> {
    setting_from_provenance(field, "scale_px_per_mm")
}

/// The first positive number stored under `key` anywhere in the field's settings (TOML).
pub fn setting_from_provenance(field: &VectorField, key: &str) -> Option<f64> {
    fn find(v: &toml::Value, key: &str) -> Option<f64> {
        match v {
            toml::Value::Table(t) => t.iter().find_map(|(k, v)| {
                if k == key {
                    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
                } else {
                    find(v, key)
                }
            }),
            _ => None,
        }
    }
    let value: toml::Value = toml::from_str(&field.provenance.settings).ok()?;
    find(&value, key).filter(|s| s.is_finite() && *s > 0.0)
}

/// Sizes of the figure's parts for a figure `width` wide of an image `w × h`.
struct Layout {
    width: usize,
    height: usize,
    plot: PixelRect,
    font: f32,
    /// Rows of the two title lines above the plot.
    rows: (usize, usize),
}

impl Layout {
    /// Font size of a figure `width` pixels wide.
    fn font(width: usize) -> f32 {
        (width as f32 / 80.0).clamp(11.0, 24.0)
    }

    /// The layout with `rows` rows of the two title lines.
    fn new(width: usize, w: usize, h: usize, rows: (usize, usize)) -> Result<Layout> {
        let font = Layout::font(width);
        let left = (6.5 * font).round() as usize;
        let right = (9.5 * font).round() as usize;
        let top = (title::height(rows) * font).round() as usize;
        let bottom = (5.0 * font).round() as usize;
        if width < left + right + 64 {
            return Err(Error::Settings(format!(
                "figure width {width} px is too small: at least {} px",
                left + right + 64
            )));
        }
        let pw = width - left - right;
        let ph = ((pw as f64 * h as f64 / w as f64).round() as usize).max(1);
        if ph > 16 * width {
            return Err(Error::Settings(format!(
                "a {w}×{h} image is too tall for a figure {width} px wide"
            )));
        }
        Ok(Layout {
            width,
            height: top + ph + bottom,
            plot: PixelRect {
                x: left,
                y: top,
                w: pw,
                h: ph,
            },
            font,
            rows,
        })
    }
}

/// The quantity, colour map, opacity and title of the figure of `field` (over an image when
/// `over_image`) and the layout their title needs.
fn prepare(
    field: &VectorField,
    over_image: bool,
    settings: &RenderSettings,
) -> Result<(Quantity, ColourMap, f64, Title, Layout)> {
    check(settings)?;
    let g = &field.grid;
    let q = quantity(field, &settings.show)?;
    let map = match settings.limits {
        Some((lo, hi)) => ColourMap::new(settings.map, lo, hi)?,
        None => ColourMap::auto(settings.map, &q.values)?,
    };
    let alpha = settings
        .alpha
        .unwrap_or(if over_image { DEFAULT_ALPHA } else { 1.0 });
    let font = Layout::font(settings.width);
    let title = Title::new(field, &q, &map, alpha, settings, (settings.width, font));
    let rows = (
        title.rows().0.max(settings.title_rows.0),
        title.rows().1.max(settings.title_rows.1),
    );
    let layout = Layout::new(settings.width, g.image_width, g.image_height, rows)?;
    Ok((q, map, alpha, title, layout))
}

/// Width and height in pixels of the figure of `field` drawn with `settings` (over an image
/// when `over_image`: the default opacity, written in the title, differs).
pub fn figure_size(
    field: &VectorField,
    over_image: bool,
    settings: &RenderSettings,
) -> Result<(usize, usize)> {
    let (.., layout) = prepare(field, over_image, settings)?;
    Ok((layout.width, layout.height))
}

/// Rows of the two title lines of the figure of `field` (over an image when `over_image`).
pub fn title_rows(
    field: &VectorField,
    over_image: bool,
    settings: &RenderSettings,
) -> Result<(usize, usize)> {
    let (.., title, _) = prepare(field, over_image, settings)?;
    Ok(title.rows())
}

/// The title of the figure of `field` as drawn, row by row (first line, then second).
pub fn title_text(
    field: &VectorField,
    over_image: bool,
    settings: &RenderSettings,
) -> Result<Title> {
    let (.., title, _) = prepare(field, over_image, settings)?;
    Ok(title)
}

/// Which arrows a figure of `field` draws and at what scale (`None` when arrows are off).
pub fn vector_plan(field: &VectorField, settings: &RenderSettings) -> Result<Option<VectorPlan>> {
    check(settings)?;
    let g = &field.grid;
    let layout = Layout::new(settings.width, g.image_width, g.image_height, (1, 1))?;
    let arrows = arrow_field(field, settings.vectors_of)?;
    Ok(plan_vectors(&arrows, settings, &layout))
}

/// About one arrow per 1.8 font sizes (at least 18 px) unless `settings.vectors` says.
fn plan_vectors(
    field: &VectorField,
    settings: &RenderSettings,
    layout: &Layout,
) -> Option<VectorPlan> {
    let plot = layout.plot;
    let across = settings
        .vectors
        .unwrap_or_else(|| (plot.w as f64 / (1.8 * layout.font as f64).max(18.0)).round() as usize);
    if across == 0 || field.is_empty() {
        return None;
    }
    let mut plan = VectorPlan::new(field, across, plot.w as f64 / field.grid.image_width as f64);
    if let Some(s) = settings.vector_scale {
        plan.scale = s;
    }
    Some(plan)
}

fn check(settings: &RenderSettings) -> Result<()> {
    if let Some(a) = settings.alpha {
        if !(0.0..=1.0).contains(&a) {
            return Err(Error::Settings(format!("opacity {a} must lie in [0, 1]")));
        }
    }
    if let Some((lo, hi)) = settings.grey_range {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(Error::Settings(format!(
                "grey range {lo},{hi}: need finite numbers with lo < hi"
            )));
        }
    }
    for (name, v) in [
        ("--px-per-mm", settings.px_per_mm),
        ("--vector-scale", settings.vector_scale),
    ] {
        if let Some(v) = v.filter(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(Error::Settings(format!(
                "{name} {v} must be a positive number"
            )));
        }
    }
    if settings.width > 20_000 {
        return Err(Error::Settings(format!(
            "figure width {} px: at most 20000",
            settings.width
        )));
    }
    Ok(())
}

/// Draws the figure of `field` (over `image` when given) in memory.
pub fn render(
    field: &VectorField,
    image: Option<&Image>,
    settings: &RenderSettings,
) -> Result<Figure> {
    check(settings)?;
    let g = field.grid;
    if field.is_empty() {
        return Err(Error::Settings("the field has no vectors".into()));
    }
    if let Some(img) = image {
        if (img.width, img.height) != (g.image_width, g.image_height) {
            return Err(Error::Mismatch(format!(
                "the image is {}×{} px but the field was measured on {}×{} px",
                img.width, img.height, g.image_width, g.image_height
            )));
        }
    }
    let (w, h) = (g.image_width, g.image_height);
    let (q, map, alpha, title, layout) = prepare(field, image.is_some(), settings)?;
    let plot = layout.plot;
    let mut canvas = Canvas::new(layout.width, layout.height)?;

    let view = image.map(|img| area_average(img, plot.w, plot.h));
    let grey_range = view.as_ref().map(|v| {
        settings
            .grey_range
            .unwrap_or_else(|| background::auto_range(v))
    });
    let sampler = Sampler::new(&field.grid, &q.values);
    let moved = (is_lagrangian(&q.name) && settings.placement == Placement::Current)
        .then(|| MovedRaster::new(field, &q.values, plot.w, plot.h))
        .transpose()?;
    let (sx, sy) = (w as f64 / plot.w as f64, h as f64 / plot.h as f64);
    let stride = layout.width * 4;
    canvas
        .rows_mut(plot.y, plot.h)
        .par_chunks_mut(stride)
        .enumerate()
        .for_each(|(row, line)| {
            let y = (row as f64 + 0.5) * sy - 0.5;
            for col in 0..plot.w {
                let x = (col as f64 + 0.5) * sx - 0.5;
                let grey = match (&view, grey_range) {
                    (Some(v), Some(r)) => background::grey(v[row * plot.w + col], r),
                    _ => NO_IMAGE_GREY,
                };
                let sample = match &moved {
                    Some(m) => m.at(col, row),
                    None => sampler.at(x, y),
                };
                let rgb = composite(grey, sample.map(|v| map.colour(v)), alpha);
                let i = (plot.x + col) * 4;
                line[i..i + 3].copy_from_slice(&rgb);
                line[i + 3] = 255;
            }
        });
    drop(view);

    let to_fig = |x: f64, y: f64| {
        (
            plot.x as f32 + ((x + 0.5) / sx) as f32,
            plot.y as f32 + ((y + 0.5) / sy) as f32,
        )
    };
    let font = layout.font;
    let line = (font / 13.0).max(1.0);
    let mm = settings.px_per_mm.or_else(|| scale_from_provenance(field));
    let arrows = arrow_field(field, settings.vectors_of)?;
    let (vectors, reference) = if let Some(plan) = plan_vectors(&arrows, settings, &layout) {
        let field = arrows.as_ref();
        vectors::draw(&mut canvas, field, &plan, to_fig, line);
        let typical = plan.typical_magnitude(field);
        let (unit, per_unit) = match mm {
            Some(s) => ("mm", s),
            None => ("px", 1.0),
        };
        let typical = if typical > 0.0 {
            typical
        } else {
            plan.spacing / plan.scale
        };
        let value = round_125(typical / per_unit);
        let len = (value * per_unit * plan.scale) as f32;
        let label = match settings.vectors_of {
            VectorsOf::Increment => format!("{} {unit}", axes::label(value, value)),
            of => format!("{} {unit} ({})", axes::label(value, value), of.describe()),
        };
        let y = (plot.y + plot.h) as f32 + 4.1 * font;
        let x1 = (plot.x + plot.w) as f32 - text::width(&label, font) - 0.6 * font;
        vectors::arrow(&mut canvas, x1 - len, y, len, 0.0, line, BLACK);
        text::draw(
            &mut canvas,
            &label,
            x1 + 0.4 * font,
            y,
            font,
            BLACK,
            Align::Left,
            VAlign::Middle,
        );
        // Masked vectors are not drawn: only interpolated arrows and crosses are magenta.
        let flagged = plan.indices(field).any(|k| {
            field.interpolated[k] || (field.chc(k) == 0 && field.status[k] != Status::Masked)
        });
        if flagged {
            text::draw(
                &mut canvas,
                "magenta: interpolated (arrow), rejected (×)",
                plot.x as f32,
                y,
                0.85 * font,
                FLAGGED,
                Align::Left,
                VAlign::Middle,
            );
        }
        (Some(plan), Some((value, unit)))
    } else {
        (None, None)
    };

    let (unit, per_unit) = match mm {
        Some(s) => ("mm", s),
        None => ("px", 1.0),
    };
    let x_axis = AxisMap {
        lo: -0.5 / per_unit,
        hi: (w as f64 - 0.5) / per_unit,
        start: plot.x as f32,
        len: plot.w as f32,
    };
    let y_axis = AxisMap {
        lo: -0.5 / per_unit,
        hi: (h as f64 - 0.5) / per_unit,
        start: plot.y as f32,
        len: plot.h as f32,
    };
    let x_title = format!("x [{unit}]");
    let y_title = format!("y [{unit}], downwards");
    axes::draw(
        &mut canvas,
        &x_axis,
        &y_axis,
        &AxesStyle {
            font,
            x_title: &x_title,
            y_title: &y_title,
            x_ticks: (plot.w as f32 / (5.0 * font)).max(2.0) as usize,
            y_ticks: (plot.h as f32 / (4.0 * font)).max(2.0) as usize,
        },
    );
    let bar_title = if q.units.is_empty() {
        q.name.clone()
    } else {
        format!("{} [{}]", q.name, q.units)
    };
    let bar_h = plot.h as f32 * 0.9;
    colourbar::draw(
        &mut canvas,
        &map,
        (plot.x + plot.w) as f32 + 1.2 * font,
        plot.y as f32 + (plot.h as f32 - bar_h) / 2.0,
        1.1 * font,
        bar_h,
        &bar_title,
        font,
    );
    title::draw(&mut canvas, &title, layout.rows, font, layout.width);
    Ok(Figure {
        canvas,
        plot,
        map,
        alpha,
        grey_range,
        vectors,
        reference,
        quantity: q,
    })
}

/// The documented blend of a colour over a grey level (both channels rounded once).
#[inline]
pub fn composite(grey: f64, colour: Option<Rgb>, alpha: f64) -> Rgb {
    let g = 255.0 * grey;
    match colour {
        Some(c) => c.map(|c| ((1.0 - alpha) * g + alpha * f64::from(c)).round() as u8),
        None => [g.round() as u8; 3],
    }
}

/// Renders and writes the figure as PNG (atomically).
pub fn render_to_png(
    field: &VectorField,
    image: Option<&Image>,
    settings: &RenderSettings,
    path: &Path,
) -> Result<Figure> {
    let fig = render(field, image, settings)?;
    let description = format!(
        "{} of a {}×{} field, colour limits {}…{}",
        fig.quantity.name, field.grid.nx, field.grid.ny, fig.map.lo, fig.map.hi
    );
    fig.canvas.write_png(path, &description)?;
    Ok(fig)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Grid, GridSpec};

    #[test]
    fn scale_is_found_in_nested_settings_and_layout_keeps_the_aspect() {
        let grid = Grid::new(&GridSpec::square(32, 16), 640, 480).unwrap();
        let mut f = VectorField::zeros(grid);
        assert_eq!(scale_from_provenance(&f), None);
        f.provenance.settings = "[post.derivatives]\nscale_px_per_mm = 12.5\ndt = 60\n".into();
        assert_eq!(scale_from_provenance(&f), Some(12.5));
        assert_eq!(setting_from_provenance(&f, "dt"), Some(60.0));
        let layout = Layout::new(1000, 640, 480, (1, 1)).unwrap();
        let p = layout.plot;
        assert!((p.h as f64 - p.w as f64 * 0.75).abs() <= 0.5);
        assert_eq!(
            layout.height,
            figure_size(
                &f,
                false,
                &RenderSettings {
                    width: 1000,
                    ..RenderSettings::default()
                }
            )
            .unwrap()
            .1
        );
        assert_eq!(composite(0.5, Some([255, 0, 10]), 0.6), [204, 51, 57]);
        assert_eq!(composite(0.5, None, 0.6), [128; 3]);
    }
}
