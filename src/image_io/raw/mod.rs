//! Camera raw frames (DNG): decoding, linear grey conversion, meta-data and batch import.
//!
//! [`read_dng`] gives the default grey image that the rest of tecpiv works on (2×2 super-pixel,
//! 0–65535 between black and white level, see [`grey`]); [`import::import_file`] writes it as a
//! 16-bit TIFF with a JSON sidecar of [`meta::RawMeta`].

pub mod decode;
pub mod grey;
pub mod import;
pub mod meta;
mod structure;

pub use decode::{decode_raw, RawData};
pub use grey::{to_grey, GreyMode};

use crate::error::{Error, Result};
use crate::image::Image;
use std::path::Path;

/// The DNGVersion tag, present in the first IFD of every DNG.
const DNG_VERSION_TAG: u16 = 50706;

/// What the TIFF structure of a file says about it being a DNG.
enum DngCheck {
    Dng,
    /// A readable TIFF without the DNGVersion tag.
    PlainTiff,
    /// TIFF magic bytes but an unreadable first IFD.
    BrokenTiff(String),
    NotTiff,
}

/// Scans the first IFD by hand (the `tiff` crate refuses CFA photometric interpretation).
fn check(bytes: &[u8]) -> DngCheck {
    use crate::image_io::format::{detect, Detected, Format};
    if detect(bytes) != Detected::Known(Format::Tiff) {
        return DngCheck::NotTiff;
    }
    let little = bytes[0] == b'I';
    let big_tiff = bytes[2] == 0x2B || bytes[3] == 0x2B;
    let read = |at: usize, n: usize| -> Option<u64> {
        let b = bytes.get(at..at + n)?;
        Some(b.iter().enumerate().fold(0u64, |acc, (k, &x)| {
            let shift = if little { 8 * k } else { 8 * (n - 1 - k) };
            acc | (u64::from(x) << shift)
        }))
    };
    let broken = |why: &str| DngCheck::BrokenTiff(why.to_string());
    // Classic TIFF: 4-byte IFD offset, 2-byte count, 12-byte entries; BigTIFF: 8, 8, 20.
    let (ifd_at, count_len, entry_len) = if big_tiff { (8, 8, 20) } else { (4, 2, 12) };
    let Some(ifd) = read(ifd_at, if big_tiff { 8 } else { 4 }) else {
        return broken("no first IFD offset");
    };
    let ifd = ifd as usize;
    let Some(count) = read(ifd, count_len) else {
        return broken("the first IFD lies beyond the end of the file");
    };
    let first = ifd + count_len;
    if first + count as usize * entry_len > bytes.len() {
        return broken("the first IFD runs past the end of the file");
    }
    let has_version = (0..count as usize)
        .any(|k| read(first + k * entry_len, 2) == Some(u64::from(DNG_VERSION_TAG)));
    if has_version {
        DngCheck::Dng
    } else {
        DngCheck::PlainTiff
    }
}

/// Whether a file held in memory is a DNG (a TIFF whose first IFD has DNGVersion).
pub fn is_dng(bytes: &[u8]) -> bool {
    matches!(check(bytes), DngCheck::Dng)
}

/// Refuses, with a clear reason, a file that is not a DNG.
pub(crate) fn require_dng(path: &Path, bytes: &[u8]) -> Result<()> {
    use crate::image_io::format::{detect, Detected};
    if bytes.is_empty() {
        return Err(Error::bad_image(path, "empty file"));
    }
    let unsupported = |reason: String| Error::Unsupported {
        path: path.into(),
        reason,
    };
    match check(bytes) {
        DngCheck::Dng => Ok(()),
        DngCheck::PlainTiff => Err(unsupported(
            "not a DNG: a TIFF without the DNGVersion tag".into(),
        )),
        DngCheck::BrokenTiff(why) => Err(Error::bad_image(
            path,
            format!("truncated or corrupt DNG: its TIFF structure is unreadable ({why})"),
        )),
        DngCheck::NotTiff => Err(unsupported(match detect(bytes) {
            Detected::Known(f) => format!("not a DNG: the file is a {} image", f.name()),
            Detected::Unsupported(name) => format!("not a DNG: the file is a {name} file"),
            Detected::Unknown => "not a DNG: the file is not a TIFF-based raw file".into(),
        })),
    }
}

/// Decodes the raw samples, a decoder panic on hostile input becoming an error.
pub(crate) fn decode_raw_checked(path: &Path, bytes: &[u8]) -> Result<RawData> {
    crate::image_io::guarded(path, || decode_raw(path, bytes))
}

/// Decodes a DNG held in memory into grey by `mode`.
pub fn decode_dng(path: &Path, bytes: &[u8], mode: GreyMode) -> Result<Image> {
    require_dng(path, bytes)?;
    let raw = decode_raw_checked(path, bytes)?;
    crate::image_io::guarded(path, || to_grey(path, &raw, mode))
}

/// Reads a DNG file as the default super-pixel grey image (0–65535).
pub fn read_dng(path: &Path) -> Result<Image> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    decode_dng(path, &bytes, GreyMode::Superpixel)
}
