//! The temporal background of a series: what stays put while the particles move (reflections,
//! shadows, scratches on the glass, a lamp's glare), estimated per pixel over the frames as
//! their minimum, mean or median and subtracted from every frame before the chain. The
//! accumulators here see one frame at a time; the batch (`batch::background`) streams the
//! frames through them and keeps the result.

use crate::error::{Error, Result};
use crate::image::Image;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::PathBuf;

/// How the background is estimated from the frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TemporalMode {
    /// Per-pixel minimum: bright particles on a dark model; never above a frame.
    Min,
    /// Per-pixel mean (f64 sums).
    Mean,
    /// Per-pixel median: robust to particles that cover a pixel in fewer than half the frames.
    Median,
}

impl TemporalMode {
    pub fn name(self) -> &'static str {
        match self {
            TemporalMode::Min => "min",
            TemporalMode::Mean => "mean",
            TemporalMode::Median => "median",
        }
    }
}

/// `temporal_background`: a mode computed from the frames, or an image file given by the user.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum TemporalSource {
    Computed(TemporalMode),
    /// Resolved against the project file's directory when the project is loaded.
    File(PathBuf),
}

impl TemporalSource {
    /// `min`, `mean`, `median`, or a path (anything with a `.` or a path separator in it), so
    /// that a misspelt mode is an error instead of a missing file.
    pub fn parse(text: &str) -> Result<TemporalSource> {
        let t = text.trim();
        let mode = match t.to_ascii_lowercase().as_str() {
            "min" => Some(TemporalMode::Min),
            "mean" => Some(TemporalMode::Mean),
            "median" => Some(TemporalMode::Median),
            _ => None,
        };
        match mode {
            Some(m) => Ok(TemporalSource::Computed(m)),
            None if t.contains(['.', '/', '\\']) => Ok(TemporalSource::File(PathBuf::from(t))),
            None => Err(Error::Settings(format!(
                "unknown temporal background '{text}': give min, mean, median or the path of an \
                 image file (e.g. \"background.tif\")"
            ))),
        }
    }
}

impl fmt::Display for TemporalSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TemporalSource::Computed(m) => f.write_str(m.name()),
            TemporalSource::File(p) => write!(f, "{}", p.display()),
        }
    }
}

impl TryFrom<String> for TemporalSource {
    type Error = Error;
    fn try_from(s: String) -> Result<TemporalSource> {
        TemporalSource::parse(&s)
    }
}

impl From<TemporalSource> for String {
    fn from(s: TemporalSource) -> String {
        s.to_string()
    }
}

/// `temporal_frames = "A:B[:STEP]"`: frames A to B−1 (0-based, half-open, `A:` to the last),
/// every STEP-th, the span syntax of `--pairs`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct FrameSpan {
    pub start: usize,
    pub end: Option<usize>,
    pub step: usize,
}

impl FrameSpan {
    pub fn parse(text: &str) -> Result<FrameSpan> {
        let err = || {
            Error::Settings(format!(
                "temporal frames '{text}': expected A:B or A:B:STEP (frames A to B−1 from 0, \
                 every STEP-th; A: to the last)"
            ))
        };
        let mut parts = text.trim().splitn(3, ':');
        let (a, b) = (parts.next().ok_or_else(err)?, parts.next().ok_or_else(err)?);
        let (start, end) = crate::batch::parse_span(&format!("{a}:{b}")).ok_or_else(err)?;
        let step = match parts.next().map(str::trim) {
            None | Some("") => 1,
            Some(s) => s.parse::<usize>().ok().filter(|&s| s > 0).ok_or_else(err)?,
        };
        Ok(FrameSpan { start, end, step })
    }

    /// The frame indices of a series of `total` frames.
    pub fn frames(&self, total: usize) -> Result<Vec<usize>> {
        let end = self.end.unwrap_or(total);
        if self.start >= end || end > total {
            return Err(Error::Settings(format!(
                "temporal frames '{self}': the series has frames 0:{total} (half-open)"
            )));
        }
        Ok((self.start..end).step_by(self.step).collect())
    }
}

impl fmt::Display for FrameSpan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:", self.start)?;
        if let Some(e) = self.end {
            write!(f, "{e}")?;
        }
        if self.step != 1 {
            write!(f, ":{}", self.step)?;
        }
        Ok(())
    }
}

impl TryFrom<String> for FrameSpan {
    type Error = Error;
    fn try_from(s: String) -> Result<FrameSpan> {
        FrameSpan::parse(&s)
    }
}

impl From<FrameSpan> for String {
    fn from(s: FrameSpan) -> String {
        s.to_string()
    }
}

/// Bytes the accumulator of `mode` holds for frames of `pixels`, with `samples` frames kept
/// for a median.
pub fn accumulator_bytes(mode: TemporalMode, pixels: usize, samples: usize) -> u64 {
    let per_pixel = match mode {
        TemporalMode::Min => 4,
        TemporalMode::Mean => 8,
        TemporalMode::Median => 4 * samples as u64,
    };
    pixels as u64 * per_pixel
}

/// `k` positions spread evenly over `0..n`, first and last included (all of them if k ≥ n).
pub fn evenly_spaced(n: usize, k: usize) -> Vec<usize> {
    if k >= n {
        return (0..n).collect();
    }
    if k <= 1 {
        return vec![0; k.min(n)];
    }
    (0..k)
        .map(|i| ((i as f64 * (n - 1) as f64 / (k - 1) as f64).round()) as usize)
        .collect()
}

/// One frame at a time into a per-pixel minimum, mean or median.
pub struct Accumulator {
    mode: TemporalMode,
    width: usize,
    height: usize,
    count: usize,
    min: Vec<f32>,
    sum: Vec<f64>,
    /// The median's frames, one plane after the other.
    samples: Vec<f32>,
}

impl Accumulator {
    /// For frames of `width × height`; a median keeps up to `samples` frames.
    pub fn new(mode: TemporalMode, width: usize, height: usize, samples: usize) -> Accumulator {
        let n = width * height;
        let (min, sum, samples) = match mode {
            TemporalMode::Min => (vec![f32::INFINITY; n], Vec::new(), Vec::new()),
            TemporalMode::Mean => (Vec::new(), vec![0.0; n], Vec::new()),
            TemporalMode::Median => (Vec::new(), Vec::new(), Vec::with_capacity(n * samples)),
        };
        Accumulator {
            mode,
            width,
            height,
            count: 0,
            min,
            sum,
            samples,
        }
    }

    pub fn count(&self) -> usize {
        self.count
    }

    /// Adds one frame; an error names both sizes when it is not the accumulator's.
    pub fn add(&mut self, frame: &Image) -> Result<()> {
        if (frame.width, frame.height) != (self.width, self.height) {
            return Err(Error::Mismatch(format!(
                "a frame of {}×{} in a background of {}×{}",
                frame.width, frame.height, self.width, self.height
            )));
        }
        match self.mode {
            TemporalMode::Min => self
                .min
                .par_iter_mut()
                .zip(frame.data.par_iter())
                .for_each(|(m, &v)| *m = m.min(v)),
            TemporalMode::Mean => self
                .sum
                .par_iter_mut()
                .zip(frame.data.par_iter())
                .for_each(|(s, &v)| *s += f64::from(v)),
            TemporalMode::Median => self.samples.extend_from_slice(&frame.data),
        }
        self.count += 1;
        Ok(())
    }

    /// The background of the frames added (an error when there were none).
    pub fn finish(self) -> Result<Image> {
        if self.count == 0 {
            return Err(Error::Settings(
                "temporal background: no frame could be read".into(),
            ));
        }
        let n = self.count;
        let data = match self.mode {
            TemporalMode::Min => self.min,
            TemporalMode::Mean => self.sum.par_iter().map(|s| (s / n as f64) as f32).collect(),
            TemporalMode::Median => median_planes(&self.samples, self.width * self.height, n),
        };
        Image::from_vec(self.width, self.height, data)
    }
}

/// The per-pixel median of `planes` planes of `pixels` values: the middle value, or the mean of
/// the two middle values for an even count (numpy's convention).
fn median_planes(samples: &[f32], pixels: usize, planes: usize) -> Vec<f32> {
    const CHUNK: usize = 4096;
    let mut out = vec![0.0f32; pixels];
    out.par_chunks_mut(CHUNK).enumerate().for_each_init(
        || Vec::with_capacity(planes),
        |scratch, (c, chunk)| {
            for (i, o) in chunk.iter_mut().enumerate() {
                let p = c * CHUNK + i;
                scratch.clear();
                scratch.extend((0..planes).map(|k| samples[k * pixels + p]));
                *o = median_of(scratch);
            }
        },
    );
    out
}

fn median_of(values: &mut [f32]) -> f32 {
    let (n, mid) = (values.len(), values.len() / 2);
    let (lower, &mut upper, _) = values.select_nth_unstable_by(mid, f32::total_cmp);
    if n % 2 == 1 {
        return upper;
    }
    let below = lower.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    ((f64::from(below) + f64::from(upper)) / 2.0) as f32
}

/// `frame − background`, signed, in place (sizes checked by the caller).
pub fn subtract(frame: &mut Image, background: &Image) {
    frame
        .data
        .par_iter_mut()
        .zip(background.data.par_iter())
        .for_each(|(v, &b)| *v -= b);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_and_spans_parse_and_print_back() {
        assert_eq!(
            TemporalSource::parse("Median").unwrap(),
            TemporalSource::Computed(TemporalMode::Median)
        );
        assert_eq!(
            TemporalSource::parse("bg/ref.tif").unwrap(),
            TemporalSource::File("bg/ref.tif".into())
        );
        let err = TemporalSource::parse("medain").unwrap_err().to_string();
        assert!(
            err.contains("unknown temporal background 'medain'"),
            "{err}"
        );
        for (text, frames) in [
            ("0:10:3", vec![0, 3, 6, 9]),
            ("2:5", vec![2, 3, 4]),
            ("7:", vec![7, 8, 9]),
            ("1::4", vec![1, 5, 9]),
        ] {
            let span = FrameSpan::parse(text).unwrap();
            assert_eq!(span.frames(10).unwrap(), frames, "{text}");
            assert_eq!(FrameSpan::parse(&span.to_string()).unwrap(), span);
        }
        for bad in ["5:2", "3", "0:4:0", "a:4", "0:4:x"] {
            assert!(FrameSpan::parse(bad).is_err(), "{bad}");
        }
        assert!(FrameSpan::parse("0:11").unwrap().frames(10).is_err());
    }

    #[test]
    fn even_spacing_keeps_the_ends() {
        assert_eq!(evenly_spaced(10, 4), vec![0, 3, 6, 9]);
        assert_eq!(evenly_spaced(3, 5), vec![0, 1, 2]);
        assert_eq!(evenly_spaced(300, 2), vec![0, 299]);
    }

    #[test]
    fn accumulators_match_the_definitions() {
        let frames: Vec<Image> = [[3.0, 9.0], [1.0, 4.0], [2.0, 8.0], [7.0, 5.0]]
            .iter()
            .map(|d| Image::from_vec(2, 1, d.to_vec()).unwrap())
            .collect();
        let run = |mode, k: usize| {
            let mut acc = Accumulator::new(mode, 2, 1, 4);
            frames[..k].iter().for_each(|f| acc.add(f).unwrap());
            acc.finish().unwrap().data
        };
        assert_eq!(run(TemporalMode::Min, 4), vec![1.0, 4.0]);
        assert_eq!(run(TemporalMode::Mean, 4), vec![3.25, 6.5]);
        assert_eq!(run(TemporalMode::Median, 4), vec![2.5, 6.5]);
        assert_eq!(run(TemporalMode::Median, 3), vec![2.0, 8.0]);
        let mut acc = Accumulator::new(TemporalMode::Min, 3, 1, 1);
        assert!(acc.add(&frames[0]).unwrap_err().to_string().contains("2×1"));
    }
}
