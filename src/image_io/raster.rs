//! PNG, JPEG, BMP, PBM and PAM through the `image` crate (PGM/PPM: [`super::pnm`]), into a grey plane in
//! the file's native scale.

use super::format::Format;
use super::luma::{self, Grey};
use super::pnm;
use crate::error::{Error, Result};
use crate::image::Image;
use image::{DynamicImage, ImageError, ImageFormat, ImageReader};
use std::io::Cursor;
use std::path::Path;

/// Allocation limit handed to the decoder (the default 512 MiB refuses some 50-Mpixel frames).
const MAX_ALLOC: u64 = 1 << 31;

fn image_error(path: &Path, name: &str, e: ImageError) -> Error {
    match e {
        ImageError::Unsupported(u) => Error::Unsupported {
            path: path.into(),
            reason: format!("{name} variant: {u}"),
        },
        // A JPEG's markers were walked to its end first: running out of data inside a
        // complete file means its compressed data is damaged.
        ImageError::IoError(io)
            if io.kind() == std::io::ErrorKind::UnexpectedEof && name == "JPEG" =>
        {
            Error::bad_image(
                path,
                "corrupt JPEG: its compressed data is damaged (the decoder ran out of data \
                 inside a complete file)",
            )
        }
        ImageError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            Error::bad_image(path, format!("truncated {name}: the file ends too early"))
        }
        ImageError::Limits(l) => Error::bad_image(path, format!("{name} too large: {l}")),
        other => Error::bad_image(path, format!("corrupt {name}: {other}")),
    }
}

/// Decodes a PNG, JPEG, BMP or PNM file held in memory.
pub(crate) fn decode(path: &Path, bytes: &[u8], format: Format, mode: Grey) -> Result<Image> {
    let name = format.name();
    let fmt = match format {
        Format::Png => ImageFormat::Png,
        Format::Jpeg => ImageFormat::Jpeg,
        Format::Bmp => ImageFormat::Bmp,
        Format::Pnm => ImageFormat::Pnm,
        Format::Tiff => ImageFormat::Tiff,
    };
    if format == Format::Jpeg {
        check_jpeg_complete(path, bytes)?;
    }
    if format == Format::Pnm && pnm::handles(bytes) {
        return pnm::decode(path, bytes, mode);
    }
    let mut reader = ImageReader::with_format(Cursor::new(bytes), fmt);
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(MAX_ALLOC);
    reader.limits(limits);
    let img = reader.decode().map_err(|e| image_error(path, name, e))?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    let data = grey(img, mode).ok_or_else(|| Error::Unsupported {
        path: path.into(),
        reason: format!("{name} pixel layout"),
    })?;
    Image::from_vec(w, h, data)
}

/// The decoded pixels as grey, native scale, converted from the decoder's own buffer.
fn grey(img: DynamicImage, mode: Grey) -> Option<Vec<f32>> {
    use luma::interleaved_to_grey as to_grey;
    Some(match img {
        DynamicImage::ImageLuma8(b) => to_grey(b.as_raw(), 1, false, mode),
        DynamicImage::ImageLumaA8(b) => to_grey(b.as_raw(), 2, false, mode),
        DynamicImage::ImageRgb8(b) => to_grey(b.as_raw(), 3, true, mode),
        DynamicImage::ImageRgba8(b) => to_grey(b.as_raw(), 4, true, mode),
        DynamicImage::ImageLuma16(b) => to_grey(b.as_raw(), 1, false, mode),
        DynamicImage::ImageLumaA16(b) => to_grey(b.as_raw(), 2, false, mode),
        DynamicImage::ImageRgb16(b) => to_grey(b.as_raw(), 3, true, mode),
        DynamicImage::ImageRgba16(b) => to_grey(b.as_raw(), 4, true, mode),
        DynamicImage::ImageRgb32F(b) => to_grey(b.as_raw(), 3, true, mode),
        DynamicImage::ImageRgba32F(b) => to_grey(b.as_raw(), 4, true, mode),
        _ => return None,
    })
}

/// A JPEG cut short still decodes (the decoder pads the missing rows with grey), so the marker
/// structure is walked to its end-of-image marker first; whatever follows it (padding,
/// appended previews or videos) is ignored.
fn check_jpeg_complete(path: &Path, bytes: &[u8]) -> Result<()> {
    let truncated = || {
        Error::bad_image(
            path,
            "truncated JPEG: the file ends before its end-of-image marker",
        )
    };
    let mut i = 2; // after SOI
    loop {
        // Find the next marker (0xFF followed by a non-fill byte).
        while i < bytes.len() && bytes[i] != 0xFF {
            i += 1;
        }
        while i < bytes.len() && bytes[i] == 0xFF {
            i += 1;
        }
        let Some(&marker) = bytes.get(i) else {
            return Err(truncated());
        };
        i += 1;
        match marker {
            0xD9 => return Ok(()),
            // Standalone markers: restart, TEM, SOI.
            0xD0..=0xD7 | 0x01 | 0xD8 => {}
            _ => {
                let len = match bytes.get(i..i + 2) {
                    Some(b) => usize::from(u16::from_be_bytes([b[0], b[1]])),
                    None => return Err(truncated()),
                };
                if len < 2 {
                    return Err(Error::bad_image(path, "corrupt JPEG: bad segment length"));
                }
                i += len;
                if i > bytes.len() {
                    return Err(truncated());
                }
                if marker == 0xDA {
                    // Entropy-coded data: runs until a marker other than stuffed 0xFF00 or RSTn.
                    loop {
                        match bytes.get(i..i + 2) {
                            None => return Err(truncated()),
                            Some([0xFF, 0x00]) | Some([0xFF, 0xD0..=0xD7]) => i += 2,
                            Some([0xFF, _]) => break,
                            Some(_) => i += 1,
                        }
                    }
                }
            }
        }
    }
}
