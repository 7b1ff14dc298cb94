//! DNG decoding with `rawler` (uncompressed, lossless JPEG, Deflate, lossy JPEG, JPEG XL; CFA,
//! LinearRaw and monochrome), reduced to what the grey conversion needs: the samples as stored,
//! cropped to the active area, with their black and white levels and the CFA layout.

use crate::error::{Error, Result};
use rawler::decoders::RawDecodeParams;
use rawler::rawimage::{RawImage, RawImageData, RawPhotometricInterpretation};
use rawler::rawsource::RawSource;
use std::path::Path;

/// Samples as the decoder delivered them (integers for almost all cameras).
#[derive(Clone, Debug)]
pub enum Samples {
    U16(Vec<u16>),
    F32(Vec<f32>),
}

impl Samples {
    #[inline]
    pub fn get(&self, i: usize) -> f32 {
        match self {
            Samples::U16(v) => f32::from(v[i]),
            Samples::F32(v) => v[i],
        }
    }

    fn len(&self) -> usize {
        match self {
            Samples::U16(v) => v.len(),
            Samples::F32(v) => v.len(),
        }
    }
}

/// A colour filter array pattern that repeats every `width` × `height` pixels, starting at the
/// top-left pixel of the (cropped) raw image. Colours: 0 red, 1 green, 2 blue.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CfaPattern {
    pub width: usize,
    pub height: usize,
    pub colours: Vec<u8>,
}

impl CfaPattern {
    /// The colour at pixel (row, col).
    #[inline]
    pub fn colour_at(&self, row: usize, col: usize) -> u8 {
        self.colours[(row % self.height) * self.width + col % self.width]
    }

    /// The conventional name, e.g. "RGGB".
    pub fn name(&self) -> String {
        self.colours
            .iter()
            .map(|&c| ['R', 'G', 'B'][c as usize])
            .collect()
    }
}

/// How the samples are laid out.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Layout {
    /// One sample per pixel behind a colour filter array.
    Cfa(CfaPattern),
    /// One grey sample per pixel (monochrome sensor).
    Mono,
    /// Three linear RGB samples per pixel (LinearRaw DNG, already demosaiced).
    LinearRgb,
}

/// The raw samples of one frame and what is needed to make them linear.
#[derive(Clone, Debug)]
pub struct RawData {
    pub width: usize,
    pub height: usize,
    /// Samples per pixel: 1 (CFA, mono) or 3 (LinearRgb).
    pub cpp: usize,
    pub layout: Layout,
    /// Row-major, `cpp` interleaved samples per pixel.
    pub samples: Samples,
    /// Black level pattern, repeating every `black_width` × `black_height` pixels, `cpp` values
    /// per position (DNG BlackLevel with BlackLevelRepeatDim).
    pub black: Vec<f32>,
    pub black_width: usize,
    pub black_height: usize,
    /// White (saturation) level per sample.
    pub white: Vec<f32>,
    pub bits_per_sample: usize,
    /// The active area inside the stored image: left, top, width, height.
    pub active_area: [usize; 4],
    /// DNG orientation code (1 = as stored); recorded, never applied (a camera looking down
    /// at a model may flip it between frames).
    pub orientation: u16,
    pub make: String,
    pub model: String,
}

impl RawData {
    /// The sample `k` of pixel (row, col) made linear: 0 at the black level, 1 at the white
    /// level. Not clamped, so that averaging keeps noise unbiased.
    #[inline]
    pub fn linear(&self, row: usize, col: usize, k: usize) -> f32 {
        let s = self.samples.get((row * self.width + col) * self.cpp + k);
        let b = self.black[((row % self.black_height) * self.black_width + col % self.black_width)
            * self.cpp
            + k];
        (s - b) / (self.white[k] - b)
    }
}

fn rawler_error(path: &Path, e: rawler::RawlerError) -> Error {
    let msg = e.to_string();
    if msg.contains("EOF") || msg.contains("eof") {
        Error::bad_image(
            path,
            format!("truncated DNG: the file ends before its raw data ({msg})"),
        )
    } else {
        Error::bad_image(path, format!("corrupt or unsupported DNG: {msg}"))
    }
}

/// Decodes the main raw image of a DNG held in memory.
pub fn decode_raw(path: &Path, bytes: &[u8]) -> Result<RawData> {
    super::structure::check(path, bytes)?;
    let source = RawSource::new_from_slice(bytes);
    let decoder = rawler::get_decoder(&source).map_err(|e| rawler_error(path, e))?;
    let params = RawDecodeParams::default();
    let raw = decoder
        .raw_image(&source, &params, false)
        .map_err(|e| rawler_error(path, e))?;
    from_rawler(path, raw)
}

/// Checks the decoder's output and crops it to the active area.
fn from_rawler(path: &Path, raw: RawImage) -> Result<RawData> {
    let bad = |why: String| Error::bad_image(path, format!("unusable DNG: {why}"));
    let (w, h, cpp) = (raw.width, raw.height, raw.cpp);
    let samples = match raw.data {
        RawImageData::Integer(v) => Samples::U16(v),
        RawImageData::Float(v) => Samples::F32(v),
    };
    if w == 0 || h == 0 || samples.len() != w * h * cpp {
        return Err(bad(format!(
            "{} samples for {w}×{h} pixels × {cpp}",
            samples.len()
        )));
    }
    check_sample_range(path, &samples, raw.bps)?;
    let layout = match (&raw.photometric, cpp) {
        (RawPhotometricInterpretation::Cfa(_), 1) => {
            let cfa = &raw.camera.cfa;
            let (pw, ph) = (cfa.width, cfa.height);
            if pw == 0 || ph == 0 {
                return Err(bad("empty CFA pattern".into()));
            }
            let mut colours = Vec::with_capacity(pw * ph);
            for r in 0..ph {
                for c in 0..pw {
                    colours.push(cfa.color_at(r, c));
                }
            }
            if colours.iter().any(|&c| c > 2) {
                return Err(Error::Unsupported {
                    path: path.into(),
                    reason: format!("CFA pattern {} (only red, green, blue filters)", cfa.name),
                });
            }
            Layout::Cfa(CfaPattern {
                width: pw,
                height: ph,
                colours: colours.into_iter().map(|c| c as u8).collect(),
            })
        }
        (_, 1) => Layout::Mono,
        (_, 3) => Layout::LinearRgb,
        (_, n) => {
            return Err(Error::Unsupported {
                path: path.into(),
                reason: format!("DNG with {n} samples per pixel"),
            })
        }
    };
    let bl = &raw.blacklevel;
    let black = bl.as_vec();
    let (black_width, black_height) = (bl.width.max(1), bl.height.max(1));
    if black.len() != black_width * black_height * cpp {
        return Err(bad(format!(
            "{} black levels for a {black_width}×{black_height} pattern",
            black.len()
        )));
    }
    let white: Vec<f32> = match raw.whitelevel.0.len() {
        1 => vec![raw.whitelevel.0[0] as f32; cpp],
        n if n == cpp => raw.whitelevel.0.iter().map(|&v| v as f32).collect(),
        n => return Err(bad(format!("{n} white levels for {cpp} samples per pixel"))),
    };
    if black.iter().any(|&b| white.iter().any(|&wl| wl <= b)) {
        return Err(bad(format!(
            "white level {white:?} not above black level {black:?}"
        )));
    }
    let mut data = RawData {
        width: w,
        height: h,
        cpp,
        layout,
        samples,
        black,
        black_width,
        black_height,
        white,
        bits_per_sample: raw.bps,
        active_area: [0, 0, w, h],
        orientation: raw.orientation.to_u16(),
        make: raw.make.clone(),
        model: raw.model.clone(),
    };
    if let Some(a) = raw.active_area {
        let (x0, y0, aw, ah) = (a.p.x, a.p.y, a.d.w, a.d.h);
        if aw == 0 || ah == 0 || x0 + aw > w || y0 + ah > h {
            return Err(bad(format!(
                "active area {aw}×{ah} at ({x0}, {y0}) outside {w}×{h}"
            )));
        }
        if (x0, y0, aw, ah) != (0, 0, w, h) {
            crop(&mut data, x0, y0, aw, ah);
        }
    }
    Ok(data)
}

/// Integer samples must fit their stated bit depth. A lossless-JPEG stream whose compressed
/// data is damaged still decodes (nothing in it tells a wrong difference from a right one),
/// but its predictions then drift and wrap beyond 2^bits − 1, which no intact stream gives.
fn check_sample_range(path: &Path, samples: &Samples, bits: usize) -> Result<()> {
    let Samples::U16(v) = samples else {
        return Ok(());
    };
    if !(1..16).contains(&bits) {
        return Ok(());
    }
    let largest = (1u16 << bits) - 1;
    let beyond = v.iter().filter(|&&s| s > largest).count();
    if beyond > 0 {
        return Err(Error::bad_image(
            path,
            format!(
                "corrupt DNG: {beyond} of {} samples exceed {largest}, the largest value of its \
                 {bits}-bit data (damaged compressed data)",
                v.len()
            ),
        ));
    }
    Ok(())
}

/// Keeps the active area only. The CFA pattern is re-anchored at its top-left pixel (rawler
/// gives it relative to the stored image); the black pattern already is (DNG defines it so).
fn crop(d: &mut RawData, x0: usize, y0: usize, w: usize, h: usize) {
    let rect = CropRect {
        stride: d.width * d.cpp,
        x0: x0 * d.cpp,
        y0,
        w: w * d.cpp,
        h,
    };
    d.samples = match &d.samples {
        Samples::U16(v) => Samples::U16(rect.apply(v)),
        Samples::F32(v) => Samples::F32(rect.apply(v)),
    };
    if let Layout::Cfa(p) = &d.layout {
        let mut colours = Vec::with_capacity(p.colours.len());
        for r in 0..p.height {
            for c in 0..p.width {
                colours.push(p.colour_at(r + y0, c + x0));
            }
        }
        d.layout = Layout::Cfa(CfaPattern {
            width: p.width,
            height: p.height,
            colours,
        });
    }
    d.active_area = [x0, y0, w, h];
    d.width = w;
    d.height = h;
}

/// A rectangle of samples inside rows of `stride` samples.
struct CropRect {
    stride: usize,
    x0: usize,
    y0: usize,
    w: usize,
    h: usize,
}

impl CropRect {
    fn apply<T: Copy>(&self, v: &[T]) -> Vec<T> {
        let mut out = Vec::with_capacity(self.w * self.h);
        for r in self.y0..self.y0 + self.h {
            let start = r * self.stride + self.x0;
            out.extend_from_slice(&v[start..start + self.w]);
        }
        out
    }
}
