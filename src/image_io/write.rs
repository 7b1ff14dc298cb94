//! Writing grey planes as 8- or 16-bit TIFF (Deflate, horizontal predictor: lossless, small,
//! read by ImageJ, MATLAB, Python and libtiff) or PNG, chosen by the extension.

use super::atomic::write_atomically;
use crate::error::{Error, Result};
use crate::image::Image;
use image::ImageEncoder;
use std::path::Path;
use tiff::encoder::{colortype, Compression, DeflateLevel, Predictor, TiffEncoder};
use tiff::tags::Tag;

/// Sample depth of a written image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum BitDepth {
    /// 0–255.
    U8,
    /// 0–65535.
    #[default]
    U16,
}

impl BitDepth {
    /// The largest value a sample can hold.
    pub fn max_value(self) -> f32 {
        match self {
            BitDepth::U8 => 255.0,
            BitDepth::U16 => 65535.0,
        }
    }
}

/// Output container, from the extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Container {
    Tiff,
    Png,
}

fn container(path: &Path) -> Result<Container> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("tif") | Some("tiff") => Ok(Container::Tiff),
        Some("png") => Ok(Container::Png),
        other => Err(Error::Unsupported {
            path: path.into(),
            reason: format!(
                "cannot write images with extension {:?}; use .tif, .tiff or .png",
                other.unwrap_or("")
            ),
        }),
    }
}

/// Values clamped to the depth's range and rounded to the nearest integer; NaN becomes 0.
fn quantise<T: TryFrom<u32>>(img: &Image, depth: BitDepth) -> Vec<T> {
    let max = depth.max_value();
    img.data
        .iter()
        .map(|&v| {
            let q = if v.is_nan() {
                0.0
            } else {
                v.clamp(0.0, max).round()
            };
            T::try_from(q as u32).unwrap_or_else(|_| unreachable!("clamped to the depth's range"))
        })
        .collect()
}

/// Writes `img` as a grey 8- or 16-bit TIFF or PNG (by the extension of `path`), atomically.
pub fn write_image(path: &Path, img: &Image, depth: BitDepth) -> Result<()> {
    write_image_described(path, img, depth, None)
}

/// As [`write_image`], with a TIFF ImageDescription (ignored for PNG) that keeps provenance
/// inside the file. TIFF text is ASCII: other characters are written as `?`, NUL is dropped.
pub fn write_image_described(
    path: &Path,
    img: &Image,
    depth: BitDepth,
    description: Option<&str>,
) -> Result<()> {
    let kind = container(path)?;
    let description = description.map(ascii);
    let description = description.as_deref();
    check_writable(path, img)?;
    let (w, h) = (img.width as u32, img.height as u32);
    let out_err = |reason: String| Error::Output {
        path: path.into(),
        reason,
    };
    write_atomically(path, |file| match kind {
        Container::Tiff => {
            let mut enc = TiffEncoder::new(file)
                .map_err(|e| out_err(e.to_string()))?
                .with_compression(Compression::Deflate(DeflateLevel::Fast))
                .with_predictor(Predictor::Horizontal);
            let result = match depth {
                BitDepth::U8 => tiff_image::<_, colortype::Gray8>(
                    &mut enc,
                    (w, h),
                    &quantise::<u8>(img, depth),
                    description,
                ),
                BitDepth::U16 => tiff_image::<_, colortype::Gray16>(
                    &mut enc,
                    (w, h),
                    &quantise::<u16>(img, depth),
                    description,
                ),
            };
            result.map_err(|e| out_err(e.to_string()))
        }
        Container::Png => {
            let enc = image::codecs::png::PngEncoder::new(file);
            let result = match depth {
                BitDepth::U8 => {
                    let data: Vec<u8> = quantise(img, depth);
                    enc.write_image(&data, w, h, image::ExtendedColorType::L8)
                }
                BitDepth::U16 => {
                    let data: Vec<u16> = quantise(img, depth);
                    let bytes: &[u8] = bytemuck::cast_slice(&data);
                    enc.write_image(bytes, w, h, image::ExtendedColorType::L16)
                }
            };
            result.map_err(|e| out_err(e.to_string()))
        }
    })
}

/// One grey image of (width, height) with its optional ImageDescription.
fn tiff_image<W: std::io::Write + std::io::Seek, C: colortype::ColorType>(
    enc: &mut TiffEncoder<W>,
    (w, h): (u32, u32),
    data: &[C::Inner],
    description: Option<&str>,
) -> tiff::TiffResult<()>
where
    [C::Inner]: tiff::encoder::TiffValue,
{
    let mut im = enc.new_image::<C>(w, h)?;
    if let Some(d) = description {
        im.encoder().write_tag(Tag::ImageDescription, d)?;
    }
    im.write_data(data)
}

/// Writes `img` as a 32-bit float grey TIFF (Deflate), atomically: every value kept exactly,
/// signs included, for planes that are not a camera's grey levels (a temporal background).
pub fn write_tiff_f32(path: &Path, img: &Image, description: Option<&str>) -> Result<()> {
    check_writable(path, img)?;
    let out_err = |e: tiff::TiffError| Error::Output {
        path: path.into(),
        reason: e.to_string(),
    };
    let (w, h) = (img.width as u32, img.height as u32);
    write_atomically(path, |file| {
        let mut enc = TiffEncoder::new(file)
            .map_err(out_err)?
            .with_compression(Compression::Deflate(DeflateLevel::Fast));
        let mut im = enc
            .new_image::<colortype::Gray32Float>(w, h)
            .map_err(out_err)?;
        if let Some(d) = description {
            im.encoder()
                .write_tag(Tag::ImageDescription, ascii(d).as_str())
                .map_err(out_err)?;
        }
        im.write_data(&img.data).map_err(out_err)
    })
}

/// TIFF text is ASCII: other characters become `?`, NUL is dropped.
fn ascii(text: &str) -> String {
    text.chars()
        .filter(|&c| c != '\0')
        .map(|c| if c.is_ascii() { c } else { '?' })
        .collect()
}

fn check_writable(path: &Path, img: &Image) -> Result<()> {
    if img.width == 0 || img.height == 0 || img.data.len() != img.width * img.height {
        return Err(Error::Output {
            path: path.into(),
            reason: format!(
                "image of {}×{} pixels cannot be written",
                img.width, img.height
            ),
        });
    }
    Ok(())
}
