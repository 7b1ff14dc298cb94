//! An opaque RGB figure at output size (tiny-skia for anti-aliased lines), written as PNG
//! atomically. Every pixel stays opaque, so premultiplied and straight colour coincide and the
//! colour-map pixels written directly are exactly the documented blend.

use crate::error::{Error, Result};
use crate::image_io::atomic::write_atomically;
use std::path::Path;
use tiny_skia::{Color, LineCap, Paint, PathBuilder, Pixmap, Rect, Stroke, StrokeDash, Transform};

/// An RGB colour.
pub type Rgb = [u8; 3];

pub const BLACK: Rgb = [0, 0, 0];
pub const WHITE: Rgb = [255, 255, 255];

/// The figure being drawn.
pub struct Canvas {
    pixmap: Pixmap,
}

impl Canvas {
    /// A white canvas; `None`-free for any size the layout accepts (both sides ≥ 1).
    pub fn new(width: usize, height: usize) -> Result<Self> {
        let mut pixmap = Pixmap::new(width as u32, height as u32).ok_or_else(|| {
            Error::Settings(format!("figure size {width}×{height} px is not drawable"))
        })?;
        pixmap.fill(Color::WHITE);
        Ok(Canvas { pixmap })
    }

    pub fn width(&self) -> usize {
        self.pixmap.width() as usize
    }

    pub fn height(&self) -> usize {
        self.pixmap.height() as usize
    }

    /// Mutable RGBA rows from row `y0` on, for writing whole rows in parallel.
    pub fn rows_mut(&mut self, y0: usize, rows: usize) -> &mut [u8] {
        let stride = self.width() * 4;
        &mut self.pixmap.data_mut()[y0 * stride..(y0 + rows) * stride]
    }

    /// The colour at (x, y).
    pub fn get(&self, x: usize, y: usize) -> Rgb {
        let i = (y * self.width() + x) * 4;
        let d = self.pixmap.data();
        [d[i], d[i + 1], d[i + 2]]
    }

    /// Sets (x, y) to `c`; outside the canvas nothing happens.
    pub fn put(&mut self, x: i64, y: i64, c: Rgb) {
        self.blend(x, y, c, 1.0);
    }

    /// Mixes `c` into (x, y) with opacity `a` in [0, 1] (text coverage).
    pub fn blend(&mut self, x: i64, y: i64, c: Rgb, a: f32) {
        if x < 0 || y < 0 || x as usize >= self.width() || y as usize >= self.height() || a <= 0.0 {
            return;
        }
        let a = a.min(1.0);
        let i = (y as usize * self.width() + x as usize) * 4;
        let d = self.pixmap.data_mut();
        for ch in 0..3 {
            let old = f32::from(d[i + ch]);
            d[i + ch] = (old + (f32::from(c[ch]) - old) * a).round() as u8;
        }
        d[i + 3] = 255;
    }

    fn paint(c: Rgb) -> Paint<'static> {
        let mut p = Paint::default();
        p.set_color_rgba8(c[0], c[1], c[2], 255);
        p.anti_alias = true;
        p
    }

    /// A solid rectangle (figure pixels, not anti-aliased at integer edges).
    pub fn fill_rect(&mut self, x: f32, y: f32, w: f32, h: f32, c: Rgb) {
        if let Some(r) = Rect::from_xywh(x, y, w, h) {
            self.pixmap
                .fill_rect(r, &Self::paint(c), Transform::identity(), None);
        }
    }

    /// A polyline of the given width.
    pub fn polyline(&mut self, points: &[(f32, f32)], width: f32, c: Rgb) {
        self.stroke(points, width, c, None);
    }

    /// A dashed polyline: dashes of `dash` pixels separated by gaps of 0.6 × `dash`.
    pub fn polyline_dashed(&mut self, points: &[(f32, f32)], width: f32, c: Rgb, dash: f32) {
        self.stroke(
            points,
            width,
            c,
            StrokeDash::new(vec![dash, 0.6 * dash], 0.0),
        );
    }

    /// The outline of the rectangle from (left, top) to (right, bottom).
    pub fn outline(
        &mut self,
        (left, top, right, bottom): (f32, f32, f32, f32),
        width: f32,
        c: Rgb,
    ) {
        let corners = [
            (left, top),
            (right, top),
            (right, bottom),
            (left, bottom),
            (left, top),
        ];
        self.polyline(&corners, width, c);
    }

    /// The path through `points`, closed when `close`; `None` for fewer than two points.
    fn path(points: &[(f32, f32)], close: bool) -> Option<tiny_skia::Path> {
        let mut pb = PathBuilder::new();
        let (&(x0, y0), rest) = points.split_first()?;
        pb.move_to(x0, y0);
        for &(x, y) in rest {
            pb.line_to(x, y);
        }
        if close {
            pb.close();
        }
        pb.finish()
    }

    fn stroke(&mut self, points: &[(f32, f32)], width: f32, c: Rgb, dash: Option<StrokeDash>) {
        if let Some(path) = Self::path(points, false) {
            let stroke = Stroke {
                width,
                line_cap: LineCap::Butt,
                dash,
                ..Stroke::default()
            };
            self.pixmap
                .stroke_path(&path, &Self::paint(c), &stroke, Transform::identity(), None);
        }
    }

    /// A filled polygon.
    pub fn polygon(&mut self, points: &[(f32, f32)], c: Rgb) {
        if let Some(path) = Self::path(points, true) {
            self.pixmap.fill_path(
                &path,
                &Self::paint(c),
                tiny_skia::FillRule::Winding,
                Transform::identity(),
                None,
            );
        }
    }

    /// The pixels as packed RGB rows (what the PNG stores).
    pub fn rgb(&self) -> Vec<u8> {
        self.pixmap
            .data()
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect()
    }

    /// Writes the figure as an 8-bit RGB PNG, atomically, with a description text chunk.
    pub fn write_png(&self, path: &Path, description: &str) -> Result<()> {
        let (w, h) = (self.width() as u32, self.height() as u32);
        let rgb = self.rgb();
        write_atomically(path, |out| {
            let err = |e: png::EncodingError| Error::Output {
                path: path.to_path_buf(),
                reason: e.to_string(),
            };
            let mut enc = png::Encoder::new(out, w, h);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            enc.add_itxt_chunk("Software".into(), format!("tecpiv {}", crate::VERSION))
                .map_err(err)?;
            enc.add_itxt_chunk("Description".into(), description.into())
                .map_err(err)?;
            let mut writer = enc.write_header().map_err(err)?;
            writer.write_image_data(&rgb).map_err(err)?;
            writer.finish().map_err(err)
        })
    }
}
