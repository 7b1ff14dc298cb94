//! Colour to grey. One set of weights for every format so that the same scene gives the same
//! grey whether it arrives as TIFF, PNG, JPEG or demosaiced raw.
//!
//! Rec. 709 / sRGB primaries: Y = 0.2126 R + 0.7152 G + 0.0722 B. These are the correct weights
//! for linear camera RGB (raw import) and the usual ones for gamma-encoded sRGB files; they keep
//! the native scale (white stays 255 or 65535).

/// Weight of the red channel.
pub const WR: f32 = 0.2126;
/// Weight of the green channel.
pub const WG: f32 = 0.7152;
/// Weight of the blue channel.
pub const WB: f32 = 0.0722;

/// Luminance of one linear or gamma-encoded RGB triple, in the scale of its inputs.
#[inline]
pub fn luminance(r: f32, g: f32, b: f32) -> f32 {
    WR * r + WG * g + WB * b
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
