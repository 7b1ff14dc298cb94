//! The temporal background of a batch (`[enhance] temporal_background`). A computed one is
//! made in a first pass that streams the chosen frames through an accumulator within a
//! memory limit checked before the pass, saved in the output directory as a float TIFF beside
//! a record of what it was made from, and reused by a rerun that finds the same frames, files
//! and settings. [`FrameReader`] subtracts it from every frame as the batch decodes it: in
//! the frame's own pixel space (before any rectification) and before the chain.

use super::reader::FrameSource;
use crate::engine::{run_in, Threads};
use crate::enhance::temporal::{accumulator_bytes, evenly_spaced, subtract, Accumulator};
use crate::enhance::{TemporalMode, TemporalSource};
use crate::error::{Error, Result};
use crate::image::Image;
use crate::image_io::atomic::write_atomically;
use crate::image_io::raw::meta::sha256_hex;
use crate::image_io::{read_image, read_image_as, write_tiff_f32, Grey};
use crate::project::Project;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Instant, UNIX_EPOCH};

/// The computed background in the output directory, and its record.
pub const BACKGROUND_NAME: &str = "temporal_background.tif";
const RECORD_NAME: &str = "temporal_background.toml";
/// `temporal_memory_mib` when the project does not set it.
pub const DEFAULT_MEMORY_MIB: u64 = 4096;
/// Frames alive besides the accumulator: the one being added, the one the reader thread holds
/// and the decoder's buffers.
const FRAMES_IN_FLIGHT: u64 = 3;
/// Fewer frames than this make no median.
const MIN_MEDIAN_FRAMES: usize = 3;

/// Where the background of a batch came from.
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    /// Made by this run, and why (no saved one, or what changed).
    Computed { reason: String },
    /// The saved one, made from the same frames, files and settings.
    Reused,
    /// The user's image file.
    Given,
}

/// What the batch subtracted from its frames.
#[derive(Clone, Debug, PartialEq)]
pub struct BackgroundReport {
    pub path: PathBuf,
    pub origin: Origin,
    /// None for a given file.
    pub mode: Option<TemporalMode>,
    /// Frames chosen by `temporal_frames` (all frames without it).
    pub chosen: usize,
    /// Frames it is made of: the chosen ones, or an even subsample of them where a median's
    /// frames would not fit the memory limit; unreadable frames left out.
    pub frames: Vec<usize>,
    /// Chosen frames that could not be read, with the reason.
    pub skipped: Vec<(usize, String)>,
    pub width: usize,
    pub height: usize,
    /// SHA-256 of the values (f32, little-endian, row-major).
    pub sha256: String,
    pub seconds: f64,
}

impl BackgroundReport {
    fn what(&self) -> String {
        let Some(mode) = self.mode else {
            return format!("given, {}×{}", self.width, self.height);
        };
        let sub = if self.frames.len() + self.skipped.len() < self.chosen {
            format!(
                " (an even subsample of the {} frames chosen: the median's frames must fit \
                 enhance.temporal_memory_mib)",
                self.chosen
            )
        } else {
            String::new()
        };
        let bad = if self.skipped.is_empty() {
            String::new()
        } else {
            format!(", {} unreadable frames left out", self.skipped.len())
        };
        format!(
            "{} of {} frames{sub}{bad}, {}×{}",
            mode.name(),
            self.frames.len(),
            self.width,
            self.height
        )
    }

    /// The log line: which background, and whether it was computed (why) or reused.
    pub fn line(&self) -> String {
        let path = self.path.display();
        match &self.origin {
            Origin::Computed { reason } => format!(
                "temporal background: computed {path} ({}) in {:.1} s: {reason}",
                self.what(),
                self.seconds
            ),
            Origin::Reused => format!(
                "temporal background: reusing {path} ({}): same frames, files and settings",
                self.what()
            ),
            Origin::Given => format!("temporal background: {path} ({})", self.what()),
        }
    }

    /// The entry in each output's provenance.
    pub fn provenance(&self) -> String {
        format!(
            "{} sha256:{} ({})",
            self.path.display(),
            self.sha256,
            self.what()
        )
    }
}

/// The decoding hook of a batch: a frame made grey, minus the background when there is one.
#[derive(Clone)]
pub struct FrameReader {
    grey: Grey,
    background: Option<Arc<(Image, PathBuf)>>,
}

impl FrameReader {
    pub fn new(grey: Grey, background: Option<(Image, PathBuf)>) -> FrameReader {
        FrameReader {
            grey,
            background: background.map(Arc::new),
        }
    }

    /// Reads `path`; a frame of another size than the background is an error naming both.
    pub fn read(&self, path: &Path) -> Result<Image> {
        let mut frame = read_image_as(path, self.grey)?;
        if let Some(bg) = &self.background {
            check_size(&bg.0, &bg.1, &frame, path)?;
            subtract(&mut frame, &bg.0);
        }
        Ok(frame)
    }
}

fn check_size(background: &Image, bg_path: &Path, frame: &Image, path: &Path) -> Result<()> {
    if (background.width, background.height) == (frame.width, frame.height) {
        return Ok(());
    }
    Err(Error::Mismatch(format!(
        "the temporal background {} but the frame {}",
        background.named_size(bg_path),
        frame.named_size(path)
    )))
}

/// The background of `project`, made, reused or read (a given file checked against frame
/// `probe`, the batch's first), before any pair is correlated; None without
/// `temporal_background`.
pub fn prepare(
    project: &Project,
    probe: usize,
    threads: Option<&Threads>,
) -> Result<Option<(Image, BackgroundReport)>> {
    let enhance = &project.settings.enhance;
    let start = Instant::now();
    let grey = enhance.grey;
    let (image, mut report) = match &enhance.temporal_background {
        None => return Ok(None),
        Some(TemporalSource::File(path)) => {
            let image = run_in(threads, || read_image_as(path, grey))?;
            // An unreadable frame fails its pairs later, as without a background.
            let frame_path = &project.frames[probe];
            if let Ok(frame) = run_in(threads, || read_image_as(frame_path, grey)) {
                check_size(&image, path, &frame, frame_path)?;
            }
            let report = BackgroundReport {
                path: path.clone(),
                origin: Origin::Given,
                mode: None,
                chosen: 0,
                frames: Vec::new(),
                skipped: Vec::new(),
                width: image.width,
                height: image.height,
                sha256: digest(&image),
                seconds: 0.0,
            };
            (image, report)
        }
        Some(TemporalSource::Computed(mode)) => computed(project, *mode, threads)?,
    };
    if matches!(report.origin, Origin::Computed { .. }) {
        report.seconds = start.elapsed().as_secs_f64();
    }
    Ok(Some((image, report)))
}

/// What a computed background is made from; a saved one is reused when this is unchanged.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Inputs {
    mode: String,
    frames: String,
    memory_mib: u64,
    grey: String,
    stamps: Vec<Stamp>,
}

/// A frame file as the background saw it (zeros for a file that is not there).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Stamp {
    frame: usize,
    path: String,
    bytes: u64,
    modified_ns: u64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Outcome {
    width: usize,
    height: usize,
    used: Vec<usize>,
    skipped: Vec<usize>,
    sha256: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Record {
    inputs: Inputs,
    outcome: Outcome,
}

fn stamp(frame: usize, path: &Path) -> Stamp {
    let meta = std::fs::metadata(path).ok();
    let modified_ns = meta
        .as_ref()
        .and_then(|m| m.modified().ok())
        .and_then(|t| t.duration_since(UNIX_EPOCH).ok())
        .map_or(0, |d| d.as_nanos() as u64);
    Stamp {
        frame,
        path: path.display().to_string(),
        bytes: meta.map_or(0, |m| m.len()),
        modified_ns,
    }
}

fn digest(image: &Image) -> String {
    sha256_hex(bytemuck::cast_slice(&image.data))
}

/// The saved background when its record matches `inputs`, else why it is made again.
fn saved(dir: &Path, inputs: &Inputs) -> std::result::Result<(Image, Outcome), String> {
    let text = std::fs::read_to_string(dir.join(RECORD_NAME))
        .map_err(|_| "no saved background".to_string())?;
    let record: Record =
        toml::from_str(&text).map_err(|_| "its record cannot be read".to_string())?;
    let old = &record.inputs;
    if (&old.mode, &old.frames, old.memory_mib, &old.grey)
        != (
            &inputs.mode,
            &inputs.frames,
            inputs.memory_mib,
            &inputs.grey,
        )
    {
        return Err("the settings changed".into());
    }
    if old.stamps != inputs.stamps {
        return Err("the frames changed (list, size or modification time)".into());
    }
    let image = read_image(&dir.join(BACKGROUND_NAME))
        .map_err(|_| "the saved image cannot be read".to_string())?;
    let o = &record.outcome;
    if (image.width, image.height) != (o.width, o.height) || digest(&image) != o.sha256 {
        return Err("the saved image does not match its record".into());
    }
    Ok((image, record.outcome))
}

fn computed(
    project: &Project,
    mode: TemporalMode,
    threads: Option<&Threads>,
) -> Result<(Image, BackgroundReport)> {
    let enhance = &project.settings.enhance;
    let chosen = match enhance.temporal_frames {
        Some(span) => span.frames(project.frames.len())?,
        None => (0..project.frames.len()).collect(),
    };
    let memory_mib = enhance.temporal_memory_mib.unwrap_or(DEFAULT_MEMORY_MIB);
    let inputs = Inputs {
        mode: mode.name().into(),
        frames: enhance
            .temporal_frames
            .map_or("all".into(), |s| s.to_string()),
        memory_mib,
        grey: format!("{:?}", enhance.grey),
        stamps: chosen
            .iter()
            .map(|&f| stamp(f, &project.frames[f]))
            .collect(),
    };
    let dir = &project.output.directory;
    let path = dir.join(BACKGROUND_NAME);
    let report = |origin, o: &Outcome| BackgroundReport {
        path: path.clone(),
        origin,
        mode: Some(mode),
        chosen: chosen.len(),
        frames: o.used.clone(),
        skipped: o.skipped.iter().map(|&f| (f, String::new())).collect(),
        width: o.width,
        height: o.height,
        sha256: o.sha256.clone(),
        seconds: 0.0,
    };
    let reason = match saved(dir, &inputs) {
        Ok((image, outcome)) => return Ok((image, report(Origin::Reused, &outcome))),
        Err(reason) => reason,
    };
    let limit = memory_mib.saturating_mul(1 << 20);
    let Pass {
        image,
        used,
        skipped,
    } = first_pass(project, mode, &chosen, limit, threads)?;
    let outcome = Outcome {
        width: image.width,
        height: image.height,
        used,
        skipped: skipped.iter().map(|(f, _)| *f).collect(),
        sha256: digest(&image),
    };
    let mut r = report(Origin::Computed { reason }, &outcome);
    r.skipped = skipped;
    let description = format!("tecpiv temporal background: {}", r.what());
    write_tiff_f32(&path, &image, Some(&description))?;
    let record = toml::to_string(&Record { inputs, outcome })
        .map_err(|e| Error::Settings(format!("temporal background record: {e}")))?;
    let record_path = dir.join(RECORD_NAME);
    write_atomically(&record_path, |w| {
        w.write_all(record.as_bytes())
            .map_err(|e| Error::io(&record_path, e))
    })?;
    Ok((image, r))
}

/// Bytes the first pass of `mode` holds for frames of `pixels`, `samples` of them kept for a
/// median: the accumulator and the frames being decoded and added (4 bytes per pixel each).
pub fn memory_bytes(mode: TemporalMode, pixels: usize, samples: usize) -> u64 {
    accumulator_bytes(mode, pixels, samples) + FRAMES_IN_FLIGHT * pixels as u64 * 4
}

/// How many of `chosen` frames of `width × height` go into the accumulator of `mode` within
/// `limit` bytes (all of them for min and mean), or an error naming the limit.
pub fn frames_within(
    mode: TemporalMode,
    chosen: usize,
    (width, height): (usize, usize),
    limit: u64,
) -> Result<usize> {
    let pixels = width * height;
    let frame = pixels as u64 * 4;
    let flight = FRAMES_IN_FLIGHT * frame;
    let keep = match mode {
        TemporalMode::Median => {
            let fit = (limit.saturating_sub(flight) / frame.max(1)) as usize;
            fit.min(chosen)
        }
        _ => chosen,
    };
    let least = match mode {
        TemporalMode::Median => keep.max(MIN_MEDIAN_FRAMES.min(chosen)),
        _ => keep,
    };
    let need = memory_bytes(mode, pixels, least);
    if need <= limit {
        return Ok(keep);
    }
    let mib = |b: u64| b.div_ceil(1 << 20);
    let held = match mode {
        TemporalMode::Median => format!("{least} frames kept for the median"),
        TemporalMode::Mean => "an f64 sum per pixel".into(),
        TemporalMode::Min => "an f32 minimum per pixel".into(),
    };
    Err(Error::Settings(format!(
        "temporal background '{}' of frames of {width}×{height}: needs {} MiB ({held} and \
         {FRAMES_IN_FLIGHT} frames being decoded and added, 4 bytes per pixel each), over the \
         limit enhance.temporal_memory_mib = {} MiB; raise the limit{}",
        mode.name(),
        mib(need),
        mib(limit),
        if mode == TemporalMode::Median {
            " or use \"min\" or \"mean\""
        } else {
            ""
        }
    )))
}

/// What the first pass made.
struct Pass {
    image: Image,
    used: Vec<usize>,
    /// Frames that could not be read, with the reason.
    skipped: Vec<(usize, String)>,
}

/// Streams the frames of `chosen` through the accumulator of `mode`.
fn first_pass(
    project: &Project,
    mode: TemporalMode,
    chosen: &[usize],
    limit: u64,
    threads: Option<&Threads>,
) -> Result<Pass> {
    let grey = project.settings.enhance.grey;
    let path_of = |f: usize| &project.frames[f];
    let first = run_in(threads, || read_image_as(path_of(chosen[0]), grey)).map_err(|e| {
        Error::Settings(format!(
            "temporal background: its first frame cannot be read: {e}"
        ))
    })?;
    let keep = frames_within(mode, chosen.len(), (first.width, first.height), limit)?;
    let frames: Vec<usize> = evenly_spaced(chosen.len(), keep)
        .into_iter()
        .map(|p| chosen[p])
        .collect();
    let mut acc = Accumulator::new(mode, first.width, first.height, frames.len());
    acc.add(&first)?;
    let rest = &frames[1..];
    let mut source = FrameSource::start_frames(
        &project.frames,
        rest,
        0,
        threads.cloned(),
        move |p: &Path| read_image_as(p, grey),
    );
    let (mut used, mut skipped) = (vec![frames[0]], Vec::new());
    for (pos, &f) in rest.iter().enumerate() {
        match source.frame(pos, f) {
            Ok(img) => {
                if (img.width, img.height) != (first.width, first.height) {
                    return Err(Error::Mismatch(format!(
                        "temporal background: {} but {}",
                        img.named_size(path_of(f)),
                        first.named_size(path_of(chosen[0]))
                    )));
                }
                run_in(threads, || acc.add(&img))?;
                used.push(f);
            }
            Err(reason) => skipped.push((f, reason)),
        }
    }
    drop(first);
    let image = run_in(threads, || acc.finish())?;
    Ok(Pass {
        image,
        used,
        skipped,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_memory_limit_decides_the_median_subsample_and_refuses_below_it() {
        let mib = 1u64 << 20;
        // 1024 × 1024 frames: 4 MiB each, 12 MiB in flight.
        let size = (1024, 1024);
        assert_eq!(
            frames_within(TemporalMode::Median, 300, size, 100 * mib).unwrap(),
            22
        );
        assert_eq!(
            frames_within(TemporalMode::Median, 10, size, 100 * mib).unwrap(),
            10
        );
        let err = frames_within(TemporalMode::Median, 300, size, 20 * mib)
            .unwrap_err()
            .to_string();
        assert!(err.contains("needs 24 MiB"), "{err}");
        assert!(
            err.contains("enhance.temporal_memory_mib = 20 MiB"),
            "{err}"
        );
        assert_eq!(
            frames_within(TemporalMode::Mean, 300, size, 20 * mib).unwrap(),
            300
        );
        let err = frames_within(TemporalMode::Mean, 300, size, 19 * mib)
            .unwrap_err()
            .to_string();
        assert!(err.contains("needs 20 MiB"), "{err}");
    }
}
