//! PGM and PPM (P2, P3, P5, P6) read by hand because values must keep their stored scale:
//! a 12-bit camera frame saved with maxval 4095 stays 0–4095 (the `image` crate rescales it to
//! 0–65535). PBM and PAM go through the `image` crate.

use super::luma;
use crate::error::{Error, Result};
use crate::image::Image;
use std::path::Path;

/// Splits the header into whitespace-separated tokens, skipping `#` comments; returns the
/// tokens and the offset just after the single whitespace byte that ends the last one.
fn header_tokens(bytes: &[u8], count: usize) -> Option<(Vec<&[u8]>, usize)> {
    let mut tokens = Vec::with_capacity(count);
    let mut i = 0;
    while tokens.len() < count {
        while i < bytes.len() && (bytes[i].is_ascii_whitespace() || bytes[i] == b'#') {
            if bytes[i] == b'#' {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
            } else {
                i += 1;
            }
        }
        let start = i;
        while i < bytes.len() && !bytes[i].is_ascii_whitespace() && bytes[i] != b'#' {
            i += 1;
        }
        if start == i {
            return None;
        }
        tokens.push(&bytes[start..i]);
    }
    (i < bytes.len()).then_some((tokens, i + 1))
}

fn number(token: &[u8]) -> Option<usize> {
    std::str::from_utf8(token).ok()?.parse().ok()
}

/// Whether this decoder handles the file (P2, P3, P5, P6).
pub(crate) fn handles(bytes: &[u8]) -> bool {
    bytes.len() >= 2 && bytes[0] == b'P' && matches!(bytes[1], b'2' | b'3' | b'5' | b'6')
}

/// Decodes a PGM or PPM file held in memory.
pub(crate) fn decode(path: &Path, bytes: &[u8], grey: luma::Grey) -> Result<Image> {
    let bad = |why: &str| Error::bad_image(path, format!("corrupt PNM: {why}"));
    let (tokens, body) = header_tokens(bytes, 4).ok_or_else(|| bad("incomplete header"))?;
    let kind = tokens[0];
    let (w, h, maxval) = match (number(tokens[1]), number(tokens[2]), number(tokens[3])) {
        (Some(w), Some(h), Some(m)) => (w, h, m),
        _ => return Err(bad("size or maxval is not a number")),
    };
    if w == 0 || h == 0 || !(1..=65535).contains(&maxval) {
        return Err(bad(&format!(
            "size {w}×{h} or maxval {maxval} out of range"
        )));
    }
    let channels = if matches!(kind, b"P3" | b"P6") { 3 } else { 1 };
    let n = w
        .checked_mul(h)
        .and_then(|n| n.checked_mul(channels))
        .filter(|&n| n <= 1 << 31)
        .ok_or_else(|| bad("image size overflows"))?;
    let samples: Vec<f32> = match kind {
        b"P5" | b"P6" => {
            let bps = if maxval < 256 { 1 } else { 2 };
            let raw = bytes.get(body..body + n * bps).ok_or_else(|| {
                Error::bad_image(path, "truncated PNM: the file ends before its pixels")
            })?;
            if bps == 1 {
                raw.iter().map(|&b| f32::from(b)).collect()
            } else {
                raw.chunks_exact(2)
                    .map(|c| f32::from(u16::from_be_bytes([c[0], c[1]])))
                    .collect()
            }
        }
        _ => {
            let text = std::str::from_utf8(&bytes[body..]).map_err(|_| bad("non-text pixels"))?;
            let mut values = Vec::with_capacity(n);
            for tok in text.split_ascii_whitespace().take(n) {
                let v: u32 = tok.parse().map_err(|_| bad("pixel is not a number"))?;
                values.push(v as f32);
            }
            if values.len() < n {
                return Err(Error::bad_image(
                    path,
                    "truncated PNM: the file ends before its pixels",
                ));
            }
            values
        }
    };
    Image::from_vec(
        w,
        h,
        luma::interleaved_to_grey(&samples, channels, true, grey),
    )
}
