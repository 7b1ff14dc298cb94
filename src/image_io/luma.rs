//! Colour to grey. One set of weights for every format so that the same scene gives the same
//! grey whether it arrives as TIFF, PNG, JPEG ([`Grey::Rec709`]) or demosaiced raw; by default
//! a colour JPEG gives the luma plane it stores instead, which its decoder hands out without the
//! colour planes.
//!
//! Rec. 709 / sRGB primaries: Y = 0.2126 R + 0.7152 G + 0.0722 B. These are the correct weights
//! for linear camera RGB (raw import) and the usual ones for gamma-encoded sRGB files; they keep
//! the native scale (white stays 255 or 65535). [`Grey`] picks another conversion for colour
//! files whose particles stand out in one channel (fluorescent seeding, coloured sand).

/// Weight of the red channel.
pub const WR: f64 = 0.2126;
/// Weight of the green channel.
pub const WG: f64 = 0.7152;
/// Weight of the blue channel.
pub const WB: f64 = 0.0722;

/// How a colour pixel becomes grey; the default is the Rec. 709 luminance, except for a colour
/// JPEG, whose default grey is its own stored luma (0.299 R′ + 0.587 G′ + 0.114 B′, decoded
/// without its colour planes, several times faster).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Grey {
    /// 0.2126 R + 0.7152 G + 0.0722 B; a colour JPEG's own luma Y′ (Rec. 601 weights).
    #[default]
    Luma,
    /// 0.2126 R + 0.7152 G + 0.0722 B for every format, colour JPEGs included (through their
    /// decoded RGB): the same grey for a scene whatever its format.
    Rec709,
    /// (R + G + B) / 3.
    Mean,
    /// One channel alone.
    R,
    G,
    B,
}

impl Grey {
    /// Every mode, by the name the command line and project files use.
    pub const ALL: [(&'static str, Grey); 6] = [
        ("luma", Grey::Luma),
        ("mean", Grey::Mean),
        ("r", Grey::R),
        ("g", Grey::G),
        ("b", Grey::B),
        ("rec709", Grey::Rec709),
    ];

    pub fn is_default(&self) -> bool {
        *self == Grey::Luma
    }

    /// The grey value of one RGB triple, in the scale of its inputs, summed in `f64` so that a
    /// grey triple (r = g = b) gives back exactly its value.
    #[inline]
    pub fn of(self, r: f32, g: f32, b: f32) -> f32 {
        match self {
            Grey::Luma | Grey::Rec709 => luminance(r, g, b),
            Grey::Mean => ((f64::from(r) + f64::from(g) + f64::from(b)) / 3.0) as f32,
            Grey::R => r,
            Grey::G => g,
            Grey::B => b,
        }
    }
}

impl std::str::FromStr for Grey {
    type Err = String;

    fn from_str(text: &str) -> std::result::Result<Grey, String> {
        Grey::ALL
            .iter()
            .find(|(name, _)| name.eq_ignore_ascii_case(text.trim()))
            .map(|&(_, g)| g)
            .ok_or_else(|| {
                format!("'{text}': the grey conversion is one of luma, mean, r, g, b, rec709")
            })
    }
}

/// Luminance of one linear or gamma-encoded RGB triple, in the scale of its inputs. Summed in
/// `f64` so that a grey triple (r = g = b) gives back exactly its value.
#[inline]
pub fn luminance(r: f32, g: f32, b: f32) -> f32 {
    (WR * f64::from(r) + WG * f64::from(g) + WB * f64::from(b)) as f32
}

/// Grey plane from interleaved samples, `channels` per pixel. With `rgb` the first three are
/// R, G, B and give grey by `grey`; otherwise the first sample is the grey value. Further
/// channels (alpha, extra samples) are ignored.
pub fn interleaved_to_grey<T>(samples: &[T], channels: usize, rgb: bool, grey: Grey) -> Vec<f32>
where
    T: Copy + Into<f32> + Sync,
{
    let mut out = vec![0.0f32; samples.len() / channels.max(1)];
    interleaved_into_grey(samples, channels, rgb, grey, &mut out);
    out
}

/// [`interleaved_to_grey`] into `out` (one value per pixel; samples beyond them are ignored).
/// Samples are taken in their decoded type (8- or 16-bit integers, floats) and converted pixel
/// by pixel, in parallel over runs of pixels, so that no full-size `f32` copy of the colour
/// samples is ever made.
pub fn interleaved_into_grey<T>(
    samples: &[T],
    channels: usize,
    rgb: bool,
    grey: Grey,
    out: &mut [f32],
) where
    T: Copy + Into<f32> + Sync,
{
    use rayon::prelude::*;
    /// Pixels per parallel task: large enough to amortise the task, small enough to balance.
    const CHUNK: usize = 1 << 16;
    out.par_chunks_mut(CHUNK)
        .zip(samples.par_chunks(CHUNK * channels))
        .for_each(|(dst, src)| {
            let pixels = src.chunks_exact(channels);
            if channels == 1 {
                dst.iter_mut().zip(src).for_each(|(d, &s)| *d = s.into());
            } else if rgb {
                dst.iter_mut()
                    .zip(pixels)
                    .for_each(|(d, p)| *d = grey.of(p[0].into(), p[1].into(), p[2].into()));
            } else {
                dst.iter_mut()
                    .zip(pixels)
                    .for_each(|(d, p)| *d = p[0].into());
            }
        });
}
