//! Colour to grey. One set of weights for every format so that the same scene gives the same
//! grey whether it arrives as TIFF, PNG, JPEG or demosaiced raw.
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

/// How a colour pixel becomes grey; the default is the Rec. 709 luminance.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Grey {
    /// 0.2126 R + 0.7152 G + 0.0722 B.
    #[default]
    Luma,
    /// (R + G + B) / 3.
    Mean,
    /// One channel alone.
    R,
    G,
    B,
}

impl Grey {
    /// Every mode, by the name the command line and project files use.
    pub const ALL: [(&'static str, Grey); 5] = [
        ("luma", Grey::Luma),
        ("mean", Grey::Mean),
        ("r", Grey::R),
        ("g", Grey::G),
        ("b", Grey::B),
    ];

    pub fn is_default(&self) -> bool {
        *self == Grey::Luma
    }

    /// The grey value of one RGB triple, in the scale of its inputs, summed in `f64` so that a
    /// grey triple (r = g = b) gives back exactly its value.
    #[inline]
    pub fn of(self, r: f32, g: f32, b: f32) -> f32 {
        match self {
            Grey::Luma => luminance(r, g, b),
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
            .ok_or_else(|| format!("'{text}': the grey conversion is one of luma, mean, r, g, b"))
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
pub fn interleaved_to_grey(samples: &[f32], channels: usize, rgb: bool, grey: Grey) -> Vec<f32> {
    if channels == 1 {
        samples.to_vec()
    } else if rgb {
        samples
            .chunks_exact(channels)
            .map(|p| grey.of(p[0], p[1], p[2]))
            .collect()
    } else {
        samples.chunks_exact(channels).map(|p| p[0]).collect()
    }
}
