//! TIFF to grey plane with the `tiff` crate: 8/16/32-bit integer and 16/32/64-bit float samples,
//! grey, grey + alpha, RGB, RGBA (chunky or planar), strips or tiles, any compression the crate
//! decodes (none, LZW, Deflate, PackBits, JPEG, CCITT).
//!
//! Chunky strip images (nearly every camera and export TIFF) are decoded strip by strip in
//! parallel, each strip straight into its rows of the grey plane: the only full-size buffer is
//! the grey plane itself (plus one strip per thread). Tiled and planar files go through the
//! crate's whole-image decode.

use super::luma::{self, interleaved_into_grey};
use crate::error::{Error, Result};
use crate::image::Image;
use rayon::prelude::*;
use std::io::Cursor;
use std::path::Path;
use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::tags::Tag;
use tiff::{ColorType, TiffError};

/// Largest decoded buffer accepted: a 100-Mpixel 16-bit RGB frame, with room to spare.
const MAX_DECODED_BYTES: usize = 1 << 31;

/// A `tiff` error as a typed error naming the file.
pub(crate) fn tiff_error(path: &Path, e: TiffError) -> Error {
    match e {
        TiffError::UnsupportedError(u) => Error::Unsupported {
            path: path.into(),
            reason: format!("TIFF variant: {u}"),
        },
        TiffError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            Error::bad_image(path, "truncated TIFF: the file ends before its image data")
        }
        TiffError::LimitsExceeded => Error::bad_image(
            path,
            "TIFF image larger than the decoder accepts (corrupt size tags?)",
        ),
        other => Error::bad_image(path, format!("corrupt TIFF: {other}")),
    }
}

/// Opens a TIFF held in memory, with generous but finite limits.
pub(crate) fn open<'a>(path: &Path, bytes: &'a [u8]) -> Result<Decoder<Cursor<&'a [u8]>>> {
    let mut limits = Limits::default();
    limits.decoding_buffer_size = MAX_DECODED_BYTES;
    limits.intermediate_buffer_size = MAX_DECODED_BYTES;
    limits.ifd_value_size = 64 << 20;
    Decoder::new(Cursor::new(bytes))
        .map(|d| d.with_limits(limits))
        .map_err(|e| tiff_error(path, e))
}

/// All samples as `f32`, in the native scale of the file.
fn samples_f32(buf: DecodingResult) -> Vec<f32> {
    match buf {
        DecodingResult::U8(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::U16(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::U32(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::U64(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::F16(v) => v.into_iter().map(|x| x.to_f32()).collect(),
        DecodingResult::F32(v) => v,
        DecodingResult::F64(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::I8(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::I16(v) => v.into_iter().map(f32::from).collect(),
        DecodingResult::I32(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::I64(v) => v.into_iter().map(|x| x as f32).collect(),
    }
}

/// Pages after the current one that are images of their own, not reduced-resolution previews
/// (NewSubfileType bit 0); counted up to a thousand, and an unreadable chain ends the count.
fn full_size_pages_after(dec: &mut Decoder<Cursor<&[u8]>>) -> usize {
    let mut pages = 0;
    while pages < 1000 && dec.more_images() && dec.next_image().is_ok() {
        let subfile = dec
            .find_tag_unsigned::<u32>(Tag::NewSubfileType)
            .ok()
            .flatten()
            .unwrap_or(0);
        if subfile & 1 == 0 {
            pages += 1;
        }
    }
    pages
}

/// Decodes the only image of a TIFF file into a grey plane.
pub(crate) fn decode(path: &Path, bytes: &[u8], grey: luma::Grey) -> Result<Image> {
    let mut dec = open(path, bytes)?;
    let err = |e| tiff_error(path, e);
    let (w, h) = dec.dimensions().map_err(err)?;
    let (w, h) = (w as usize, h as usize);
    let colour = dec.colortype().map_err(err)?;
    let unsupported = |what: String| Error::Unsupported {
        path: path.into(),
        reason: what,
    };
    let (channels, rgb) = match colour {
        ColorType::Gray(_) => (1, false),
        ColorType::GrayA(_) => (2, false),
        ColorType::RGB(_) => (3, true),
        ColorType::RGBA(_) => (4, true),
        ColorType::Multiband { num_samples, .. } => (num_samples as usize, false),
        other => return Err(unsupported(format!("TIFF colour type {other:?}"))),
    };
    let bits = colour.bit_depth();
    if ![8, 16, 32, 64].contains(&bits) {
        return Err(unsupported(format!("TIFF with {bits}-bit samples")));
    }
    let planar = dec
        .find_tag_unsigned::<u16>(Tag::PlanarConfiguration)
        .map_err(err)?
        == Some(2);
    if !planar && dec.get_chunk_type() == tiff::decoder::ChunkType::Strip {
        let data = decode_strips(path, bytes, (w, h), channels, rgb, grey)?;
        check_single_page(path, &mut dec)?;
        return Image::from_vec(w, h, data);
    }
    let mut buf = DecodingResult::U8(Vec::new());
    dec.read_image_to_buffer(&mut buf).map_err(err)?;
    check_single_page(path, &mut dec)?;
    let samples = samples_f32(buf);
    let n = w * h;
    if samples.len() < n * channels {
        return Err(Error::bad_image(
            path,
            format!(
                "TIFF decoded to {} samples, expected {} for {w}×{h}×{channels}",
                samples.len(),
                n * channels
            ),
        ));
    }
    let data = if channels == 1 {
        // The decoded samples are the grey plane already: keep them instead of copying.
        let mut grey = samples;
        grey.truncate(n);
        grey
    } else if planar {
        let plane = |k: usize| &samples[k * n..(k + 1) * n];
        if rgb {
            let (r, g, b) = (plane(0), plane(1), plane(2));
            (0..n).map(|i| grey.of(r[i], g[i], b[i])).collect()
        } else {
            plane(0).to_vec()
        }
    } else {
        luma::interleaved_to_grey(&samples[..n * channels], channels, rgb, grey)
    };
    Image::from_vec(w, h, data)
}

/// An error when the file holds further full-size pages after the current one.
fn check_single_page(path: &Path, dec: &mut Decoder<Cursor<&[u8]>>) -> Result<()> {
    let pages = 1 + full_size_pages_after(dec);
    if pages > 1 {
        return Err(Error::Unsupported {
            path: path.into(),
            reason: format!(
                "TIFF with {pages} pages: tecpiv reads one frame per file (split the pages, e.g. \
                 with tiffsplit)"
            ),
        });
    }
    Ok(())
}

/// The grey plane of a chunky strip image, its strips decoded in parallel (one decoder per
/// task over the same bytes) and converted straight into their rows.
fn decode_strips(
    path: &Path,
    bytes: &[u8],
    (w, h): (usize, usize),
    channels: usize,
    rgb: bool,
    grey: luma::Grey,
) -> Result<Vec<f32>> {
    let dec = open(path, bytes)?;
    let rows_per_strip = (dec.chunk_dimensions().1 as usize).clamp(1, h.max(1));
    let mut out = vec![0.0f32; w * h];
    out.par_chunks_mut(rows_per_strip * w)
        .enumerate()
        .map_init(
            || open(path, bytes).ok(),
            |dec, (strip, dst)| {
                let dec = dec.as_mut().ok_or_else(|| {
                    Error::bad_image(path, "corrupt TIFF: its header could not be read again")
                })?;
                let chunk = dec
                    .read_chunk(strip as u32)
                    .map_err(|e| tiff_error(path, e))?;
                let pixels = dst.len();
                let found = chunk_len(&chunk);
                if found < pixels * channels {
                    return Err(Error::bad_image(
                        path,
                        format!(
                            "TIFF strip {strip} decoded to {found} samples, expected {} for \
                             {w}×{}×{channels}",
                            pixels * channels,
                            pixels / w.max(1)
                        ),
                    ));
                }
                chunk_into_grey(chunk, channels, rgb, grey, dst);
                Ok(())
            },
        )
        .collect::<Result<()>>()?;
    Ok(out)
}

fn chunk_len(buf: &DecodingResult) -> usize {
    match buf {
        DecodingResult::U8(v) => v.len(),
        DecodingResult::U16(v) => v.len(),
        DecodingResult::U32(v) => v.len(),
        DecodingResult::U64(v) => v.len(),
        DecodingResult::F16(v) => v.len(),
        DecodingResult::F32(v) => v.len(),
        DecodingResult::F64(v) => v.len(),
        DecodingResult::I8(v) => v.len(),
        DecodingResult::I16(v) => v.len(),
        DecodingResult::I32(v) => v.len(),
        DecodingResult::I64(v) => v.len(),
    }
}

/// One decoded strip into its grey rows, from the strip's own sample type where `f32` holds
/// it exactly, else through an `f32` copy of the strip.
fn chunk_into_grey(
    buf: DecodingResult,
    channels: usize,
    rgb: bool,
    grey: luma::Grey,
    dst: &mut [f32],
) {
    match buf {
        DecodingResult::U8(v) => interleaved_into_grey(&v, channels, rgb, grey, dst),
        DecodingResult::U16(v) => interleaved_into_grey(&v, channels, rgb, grey, dst),
        DecodingResult::I8(v) => interleaved_into_grey(&v, channels, rgb, grey, dst),
        DecodingResult::I16(v) => interleaved_into_grey(&v, channels, rgb, grey, dst),
        DecodingResult::F16(v) => interleaved_into_grey(&v, channels, rgb, grey, dst),
        DecodingResult::F32(v) => interleaved_into_grey(&v, channels, rgb, grey, dst),
        other => interleaved_into_grey(&samples_f32(other), channels, rgb, grey, dst),
    }
}
