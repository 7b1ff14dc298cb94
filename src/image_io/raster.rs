//! PNG, JPEG, BMP, PBM and PAM through the `image` crate (PGM/PPM: [`super::pnm`]), into a grey plane in
//! the file's native scale. A YCbCr or grey JPEG read as [`Grey::Luma`] skips `image` and asks
//! its decoder, `zune-jpeg`, for the luma plane alone (see [`decode_jpeg_luma`]).

use super::format::Format;
use super::luma::{self, Grey};
use super::pnm;
use crate::error::{Error, Result};
use crate::image::Image;
use image::error::{DecodingError, LimitError, LimitErrorKind, UnsupportedError};
use image::{DynamicImage, ImageError, ImageFormat, ImageReader};
use std::io::Cursor;
use std::path::Path;
use zune_jpeg::errors::DecodeErrors;
use zune_jpeg::zune_core::bytestream::ZCursor;
use zune_jpeg::zune_core::colorspace::ColorSpace;
use zune_jpeg::zune_core::options::DecoderOptions;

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
        let layout = check_jpeg_complete(path, bytes)?;
        if mode == Grey::Luma {
            if let Some(img) = decode_jpeg_luma(path, bytes, &layout)? {
                return Ok(img);
            }
        }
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

/// A JPEG's zune-jpeg error as `image` reports it, so that both paths give the same messages.
fn jpeg_error(path: &Path, e: DecodeErrors) -> Error {
    let e = match e {
        DecodeErrors::Unsupported(u) => {
            ImageError::Unsupported(UnsupportedError::from_format_and_kind(
                ImageFormat::Jpeg.into(),
                image::error::UnsupportedErrorKind::GenericFeature(format!("{u:?}")),
            ))
        }
        DecodeErrors::LargeDimensions(_) => {
            ImageError::Limits(LimitError::from_kind(LimitErrorKind::DimensionError))
        }
        other => ImageError::Decoding(DecodingError::new(ImageFormat::Jpeg.into(), other)),
    };
    image_error(path, "JPEG", e)
}

/// A luma-only zune-jpeg decoder over `bytes`, with the options `image` gives it (lenient about
/// damaged data, no size cap).
fn luma_decoder(bytes: &[u8]) -> zune_jpeg::JpegDecoder<ZCursor<&[u8]>> {
    let options = DecoderOptions::default()
        .set_strict_mode(false)
        .set_max_width(usize::MAX)
        .set_max_height(usize::MAX)
        .jpeg_set_out_colorspace(ColorSpace::Luma);
    zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), options)
}

/// The luma plane of a YCbCr or grey JPEG, decoded without its colour planes: the chroma
/// blocks are Huffman-decoded and discarded, never dequantised, transformed, upsampled or
/// converted, and the decoder writes one byte per pixel. A baseline file with restart
/// markers is decoded in bands of MCU rows in parallel ([`restart_bands`]). `None` for the
/// other colour spaces (CMYK, YCCK, Adobe RGB), which go through `image` and the RGB weights.
fn decode_jpeg_luma(path: &Path, bytes: &[u8], layout: &JpegLayout) -> Result<Option<Image>> {
    use rayon::prelude::*;
    let mut decoder = luma_decoder(bytes);
    decoder.decode_headers().map_err(|e| jpeg_error(path, e))?;
    if !matches!(
        decoder.input_colorspace(),
        Some(ColorSpace::YCbCr | ColorSpace::Luma)
    ) {
        return Ok(None);
    }
    let (w, h) = decoder.dimensions().expect("headers were decoded");
    let len = decoder.output_buffer_size().expect("headers were decoded");
    if len as u64 > MAX_ALLOC {
        return Err(Error::bad_image(
            path,
            format!("JPEG too large: {w}×{h} pixels"),
        ));
    }
    let mut y = vec![0u8; len];
    let bands = restart_bands(bytes, layout, w, h, 4 * rayon::current_num_threads());
    // The grey plane's pages are mapped on another thread while the entropy decoding (serial
    // without restart markers) holds this one.
    let (decoded, mut grey) = rayon::join(
        || match bands {
            Some(bands) => {
                let mut rest = &mut y[..];
                let mut outs = Vec::with_capacity(bands.len());
                for (rows, _) in &bands {
                    let (out, tail) = rest.split_at_mut(rows * w);
                    outs.push(out);
                    rest = tail;
                }
                bands
                    .par_iter()
                    .zip(outs)
                    .try_for_each(|((_, band), out)| luma_decoder(band).decode_into(out))
            }
            None => decoder.decode_into(&mut y),
        },
        || {
            let mut plane = Vec::with_capacity(len);
            plane.resize(len, 0.0f32);
            plane
        },
    );
    decoded.map_err(|e| jpeg_error(path, e))?;
    luma::interleaved_into_grey(&y, 1, false, Grey::Luma, &mut grey);
    Image::from_vec(w, h, grey).map(Some)
}

/// A baseline JPEG's single scan cut at restart markers that fall on MCU-row boundaries into
/// about `pieces` bands, each a JPEG of its own: the file's headers with the frame height made
/// the band's, the band's entropy-coded segments (the DC predictions restart at each marker,
/// so a band needs nothing before it) and an end-of-image marker. Each band with its rows.
/// `None` where the file cannot be cut so (no restart markers, progressive, several scans,
/// restart intervals across rows, a marker count that does not match the frame).
fn restart_bands(
    bytes: &[u8],
    layout: &JpegLayout,
    width: usize,
    height: usize,
    pieces: usize,
) -> Option<Vec<(usize, Vec<u8>)>> {
    let (marker, frame) = layout.frame?;
    let interval = layout.restart_interval;
    if !matches!(marker, 0xC0 | 0xC1) || layout.scans.len() != 1 || interval == 0 || pieces < 2 {
        return None;
    }
    let components = usize::from(*bytes.get(frame + 5)?);
    let (sos, data) = layout.scans[0];
    if usize::from(*bytes.get(sos)?) != components {
        return None;
    }
    // MCU size: one 8×8 block for a single component, else the largest sampling factors.
    let (mut hmax, mut vmax) = (1, 1);
    if components > 1 {
        for c in 0..components {
            let hv = *bytes.get(frame + 7 + 3 * c)?;
            hmax = hmax.max(usize::from(hv >> 4));
            vmax = vmax.max(usize::from(hv & 15));
        }
    }
    let (mcu_w, mcu_h) = (8 * hmax, 8 * vmax);
    let per_row = width.div_ceil(mcu_w);
    let mcu_rows = height.div_ceil(mcu_h);
    if layout.restarts.len() + 1 != (per_row * mcu_rows).div_ceil(interval) {
        return None;
    }
    // Segment k starts after restart marker k − 1; cut where a segment starts a row of MCUs,
    // taking the first such segment at or after each share of the rows.
    let mut cuts = vec![0usize];
    for k in 1..=layout.restarts.len() {
        let start = k * interval;
        let share = cuts.len() * mcu_rows / pieces;
        if start.is_multiple_of(per_row) && start / per_row >= share.max(1) && cuts.len() < pieces {
            cuts.push(k);
        }
    }
    if cuts.len() < 2 {
        return None;
    }
    let seg_start = |k: usize| {
        if k == 0 {
            data
        } else {
            layout.restarts[k - 1] + 2
        }
    };
    let row_of = |k: usize| (k * interval / per_row * mcu_h).min(height);
    let mut bands = Vec::with_capacity(cuts.len());
    for (j, &k) in cuts.iter().enumerate() {
        let (end, last_row) = match cuts.get(j + 1) {
            Some(&next) => (layout.restarts[next - 1], row_of(next)),
            None => (layout.first_scan_end, height),
        };
        let rows = last_row - row_of(k);
        let mut band = Vec::with_capacity(data + end - seg_start(k) + 2);
        band.extend_from_slice(&bytes[..data]);
        band[frame + 1..frame + 3].copy_from_slice(&u16::try_from(rows).ok()?.to_be_bytes());
        band.extend_from_slice(&bytes[seg_start(k)..end]);
        band.extend_from_slice(&[0xFF, 0xD9]);
        bands.push((rows, band));
    }
    Some(bands)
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

/// What the marker walk of [`check_jpeg_complete`] saw of a JPEG's layout.
#[derive(Default)]
struct JpegLayout {
    /// The first frame header: its marker (0xC0 baseline, 0xC2 progressive…) and the offset of
    /// its segment (after the length).
    frame: Option<(u8, usize)>,
    /// Restart interval in MCUs set before the first scan (0: none).
    restart_interval: usize,
    /// Each scan: offset of its header segment (after the length), and of its entropy-coded
    /// data.
    scans: Vec<(usize, usize)>,
    /// Offsets of the restart markers in the first scan's data, and of the marker ending it.
    restarts: Vec<usize>,
    first_scan_end: usize,
}

/// A JPEG cut short still decodes (the decoder pads the missing rows with grey), so the marker
/// structure is walked to its end-of-image marker first; whatever follows it (padding,
/// appended previews or videos) is ignored. Gives the layout it saw on the way.
fn check_jpeg_complete(path: &Path, bytes: &[u8]) -> Result<JpegLayout> {
    let mut layout = JpegLayout::default();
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
            0xD9 => return Ok(layout),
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
                let segment = i + 2;
                i += len;
                if i > bytes.len() {
                    return Err(truncated());
                }
                let first_scan = layout.scans.is_empty();
                match marker {
                    0xC0..=0xCF if marker != 0xC4 && marker != 0xC8 && marker != 0xCC => {
                        layout.frame.get_or_insert((marker, segment));
                    }
                    0xDD if first_scan && len >= 4 => {
                        layout.restart_interval =
                            usize::from(u16::from_be_bytes([bytes[segment], bytes[segment + 1]]));
                    }
                    _ => {}
                }
                if marker == 0xDA {
                    layout.scans.push((segment, i));
                    // Entropy-coded data: runs until a marker other than stuffed 0xFF00 or RSTn.
                    loop {
                        i += memchr::memchr(0xFF, &bytes[i..]).ok_or_else(truncated)?;
                        match bytes.get(i + 1) {
                            None => return Err(truncated()),
                            Some(0x00) => i += 2,
                            Some(0xD0..=0xD7) => {
                                if first_scan {
                                    layout.restarts.push(i);
                                }
                                i += 2;
                            }
                            Some(_) => break,
                        }
                    }
                    if first_scan {
                        layout.first_scan_end = i;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The restart test photo (640×360, 4:2:0: 40 MCUs of 16×16 a row, 23 rows, a marker
    /// every 7 MCUs) can be cut only where 7·k is a multiple of 40: after MCU rows 7, 14, 21.
    #[test]
    fn restart_bands_cut_on_mcu_rows() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/Fuerteventura_000000_restart.jpeg");
        let bytes = std::fs::read(&path).unwrap();
        let layout = check_jpeg_complete(&path, &bytes).unwrap();
        assert_eq!(layout.restart_interval, 7);
        assert_eq!(layout.restarts.len(), 131);
        let bands = restart_bands(&bytes, &layout, 640, 360, 8).unwrap();
        let rows: Vec<usize> = bands.iter().map(|(r, _)| *r).collect();
        assert_eq!(rows, [112, 112, 112, 24]);
        // Two pieces: the first cut at or after row 23 / 2 = 11, which is row 14.
        let rows: Vec<usize> = restart_bands(&bytes, &layout, 640, 360, 2)
            .unwrap()
            .iter()
            .map(|(r, _)| *r)
            .collect();
        assert_eq!(rows, [224, 136]);
        // The sand photo itself has no restart markers.
        let plain = std::fs::read(path.with_file_name("Fuerteventura_000000.jpeg")).unwrap();
        let layout = check_jpeg_complete(&path, &plain).unwrap();
        assert!(restart_bands(&plain, &layout, 640, 360, 8).is_none());
    }
}
