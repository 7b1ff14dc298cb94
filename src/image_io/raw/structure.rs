//! The TIFF structure of a DNG, checked before the decoder sees it: the decoder allocates what
//! the tags say (a value count, an image size) before it reads, so a damaged count of
//! 0xFFFFFFFF asked it for 8 GiB. Every IFD reached from the header (the chain, SubIFDs, the
//! Exif IFD) must lie inside the file, every tag's values too, and every image must fit the
//! decoding limit.

use crate::error::{Error, Result};
use std::path::Path;

/// Largest decoded raw image accepted (bytes of 16-bit samples): as for TIFF frames.
const MAX_RAW_BYTES: u64 = 1 << 31;

/// IFDs visited at most (a DNG has a handful; a loop of pointers must end).
const MAX_IFDS: usize = 64;

const SUB_IFDS: u16 = 330;
const EXIF_IFD: u16 = 34665;
const IMAGE_WIDTH: u16 = 256;
const IMAGE_LENGTH: u16 = 257;
const SAMPLES_PER_PIXEL: u16 = 277;

/// Bytes per value of a TIFF field type; `None` for a type DNG does not use.
fn type_size(t: u16) -> Option<u64> {
    Some(match t {
        1 | 2 | 6 | 7 => 1,
        3 | 8 => 2,
        4 | 9 | 11 | 13 => 4,
        5 | 10 | 12 => 8,
        _ => return None,
    })
}

/// Reads classic TIFF fields in the file's byte order.
struct Reader<'a> {
    bytes: &'a [u8],
    little: bool,
}

impl Reader<'_> {
    fn uint(&self, at: u64, n: usize) -> Option<u64> {
        let at = usize::try_from(at).ok()?;
        let b = self.bytes.get(at..at.checked_add(n)?)?;
        Some(b.iter().enumerate().fold(0u64, |acc, (k, &x)| {
            let shift = if self.little { 8 * k } else { 8 * (n - 1 - k) };
            acc | (u64::from(x) << shift)
        }))
    }
}

/// Checks the IFDs of the classic-TIFF DNG `bytes` (BigTIFF files are left to the decoder).
pub fn check(path: &Path, bytes: &[u8]) -> Result<()> {
    let bad = |why: String| Error::bad_image(path, format!("corrupt DNG: {why}"));
    if bytes.len() < 8 || bytes[2..4] == [0, 0x2B] || bytes[2..4] == [0x2B, 0] {
        return Ok(());
    }
    let r = Reader {
        bytes,
        little: bytes[0] == b'I',
    };
    let len = bytes.len() as u64;
    let mut pending = vec![r.uint(4, 4).unwrap_or(0)];
    let mut seen = Vec::new();
    while let Some(ifd) = pending.pop() {
        if ifd == 0 || seen.contains(&ifd) {
            continue;
        }
        if seen.len() == MAX_IFDS {
            return Err(bad(format!("more than {MAX_IFDS} IFDs")));
        }
        seen.push(ifd);
        let count = r
            .uint(ifd, 2)
            .ok_or_else(|| bad(format!("IFD at byte {ifd} lies beyond the end of the file")))?;
        if ifd + 2 + 12 * count + 4 > len {
            return Err(bad(format!(
                "IFD at byte {ifd} with {count} entries runs past the end of the file"
            )));
        }
        let (mut width, mut height, mut samples) = (0u64, 0u64, 1u64);
        for k in 0..count {
            let e = ifd + 2 + 12 * k;
            let (tag, ty, n) = (
                r.uint(e, 2).unwrap_or(0) as u16,
                r.uint(e + 2, 2).unwrap_or(0) as u16,
                r.uint(e + 4, 4).unwrap_or(0),
            );
            let Some(size) = type_size(ty) else {
                continue;
            };
            let total = size * n;
            let inline = total <= 4;
            let at = if inline {
                e + 8
            } else {
                r.uint(e + 8, 4).unwrap_or(0)
            };
            if !inline && at + total > len {
                return Err(bad(format!(
                    "tag {tag}: {n} values at byte {at} lie beyond the end of the file \
                     ({len} bytes)"
                )));
            }
            let first = if size <= 4 {
                r.uint(at, size as usize)
            } else {
                None
            };
            match (tag, first) {
                (IMAGE_WIDTH, Some(v)) => width = v,
                (IMAGE_LENGTH, Some(v)) => height = v,
                (SAMPLES_PER_PIXEL, Some(v)) => samples = v.max(1),
                (SUB_IFDS, _) if size == 4 => pending
                    .extend((0..n.min(MAX_IFDS as u64)).filter_map(|i| r.uint(at + 4 * i, 4))),
                (EXIF_IFD, Some(v)) => pending.push(v),
                _ => {}
            }
        }
        let bytes_needed = width
            .saturating_mul(height)
            .saturating_mul(samples)
            .saturating_mul(2);
        if bytes_needed > MAX_RAW_BYTES {
            return Err(bad(format!(
                "an image of {width}×{height} × {samples} samples is larger than the decoder \
                 accepts (corrupt size tags?)"
            )));
        }
        pending.push(r.uint(ifd + 2 + 12 * count, 4).unwrap_or(0));
    }
    Ok(())
}
