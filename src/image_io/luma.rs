//! Colour to grey. One set of weights for every format so that the same scene gives the same
//! grey whether it arrives as TIFF, PNG, JPEG or demosaiced raw.
//!
//! Rec. 709 / sRGB primaries: Y = 0.2126 R + 0.7152 G + 0.0722 B. These are the correct weights
//! for linear camera RGB (raw import) and the usual ones for gamma-encoded sRGB files; they keep
//! the native scale (white stays 255 or 65535).

/// Weight of the red channel.
pub const WR: f64 = 0.2126;
/// Weight of the green channel.
pub const WG: f64 = 0.7152;
/// Weight of the blue channel.
pub const WB: f64 = 0.0722;

/// Luminance of one linear or gamma-encoded RGB triple, in the scale of its inputs. Summed in
/// `f64` so that a grey triple (r = g = b) gives back exactly its value.
#[inline]
pub fn luminance(r: f32, g: f32, b: f32) -> f32 {
    (WR * f64::from(r) + WG * f64::from(g) + WB * f64::from(b)) as f32
}

/// Grey plane from interleaved samples, `channels` per pixel. With `rgb` the first three are
/// R, G, B and give the luminance; otherwise the first sample is the grey value. Further
/// channels (alpha, extra samples) are ignored.
pub fn interleaved_to_grey(samples: &[f32], channels: usize, rgb: bool) -> Vec<f32> {
    if channels == 1 {
        samples.to_vec()
    } else if rgb {
        samples
            .chunks_exact(channels)
            .map(|p| luminance(p[0], p[1], p[2]))
            .collect()
    } else {
        samples.chunks_exact(channels).map(|p| p[0]).collect()
    }
}
