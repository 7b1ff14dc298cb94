//! A streaming batch over the pairs of a [`Project`]: frames are decoded on a reader thread
//! while the previous pair is correlated, each frame once for both of its pairs; each pair's
//! field is written atomically under a deterministic name; finished pairs are skipped on a
//! rerun; a frame that cannot be read fails its pairs and the batch goes on.
//!
//! Scale-out: a [`Selection`] (`--shard K/N`, `--pairs A:B`) takes a deterministic part of the
//! pair list, so that a job array spreads one batch over nodes writing into one directory;
//! [`cumulate`] then builds the series file from the per-pair files.

mod cumulate;
mod progress;
mod reader;
mod select;
mod store;

pub use cumulate::{cumulate, CumulateReport};
pub use progress::{human, peak_memory_mib, Progress};
pub use reader::FrameSource;
pub use select::{parse_pairs, parse_shard, Selection};
pub use store::{Store, SERIES_NAME};

use crate::correlate::Engine;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::output::write_field_as;
use crate::pipeline::Pipeline;
use crate::project::{Pair, Project};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Decoded frames queued besides the one the reader holds: none, so that the next frame is
/// decoded while a pair is correlated and at most three frames are in memory.
const READ_AHEAD: usize = 0;

/// A pair that produced no result, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct PairFailure {
    pub pair: Pair,
    pub reason: String,
}

/// What a batch did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BatchReport {
    /// Pairs in the selection.
    pub selected: usize,
    /// Pairs correlated and written by this run.
    pub computed: Vec<Pair>,
    /// Pairs already finished by an earlier run.
    pub skipped: Vec<Pair>,
    pub failed: Vec<PairFailure>,
    /// Frames that could not be read, with the reason (naming the file).
    pub bad_frames: Vec<(PathBuf, String)>,
    /// Temporary files of killed runs removed.
    pub stale_removed: usize,
    pub seconds: f64,
}

impl BatchReport {
    /// Human summary, several lines.
    pub fn summary(&self) -> String {
        let rate = self.computed.len() as f64 / self.seconds.max(1e-9);
        let mut s = format!(
            "batch: {} pairs selected: {} computed ({rate:.2} pairs/s in {}), {} already \
             finished, {} failed",
            self.selected,
            self.computed.len(),
            human(self.seconds),
            self.skipped.len(),
            self.failed.len()
        );
        for (path, reason) in &self.bad_frames {
            s.push_str(&format!("\n  bad frame {}: {reason}", path.display()));
        }
        for f in &self.failed {
            s.push_str(&format!(
                "\n  failed pair {}-{}: {}",
                f.pair.a, f.pair.b, f.reason
            ));
        }
        s
    }
}

/// Options of a batch run besides the project.
#[derive(Clone, Copy, Debug, Default)]
pub struct BatchOptions {
    pub selection: Selection,
    /// Print the progress line and failures on stderr.
    pub progress: bool,
}

/// Runs the selected pairs of `project` on `engine`, writing one file per pair. Errors only
/// for what stops the whole batch (settings, output directory); a pair's failure is in the
/// report.
pub fn run(project: &Project, engine: &dyn Engine, options: BatchOptions) -> Result<BatchReport> {
    let start = Instant::now();
    let all = project.pairs();
    let range = options.selection.range(all.len())?;
    let selected = &all[range];
    let store = Store::new(project);
    store.prepare(project)?;
    let mut report = BatchReport {
        selected: selected.len(),
        ..BatchReport::default()
    };
    report.stale_removed = store.remove_stale_temporaries(selected)?;
    let (skipped, pending): (Vec<Pair>, Vec<Pair>) =
        selected.iter().partition(|&&p| store.is_finished(p));
    report.skipped = skipped;

    // Made before any frame is read, so that a bad calibration stops the batch at once.
    let mut pipelines = Pipelines::new(project, pending.first().copied())?;
    let mut frames = FrameSource::start(&project.frames, &pending, READ_AHEAD);
    let mut progress = Progress::new(pending.len(), options.progress);
    let mut bad_reported = std::collections::HashSet::new();
    for (pos, &pair) in pending.iter().enumerate() {
        let (a, b) = frames.pair(pos, pair);
        let path = store.pair_path(pair);
        let outcome = match (a, b) {
            (Ok(a), Ok(b)) => pipelines
                .get(project, pair)
                .and_then(|p| run_pair(project, p, engine, pair, (&a, &b), &path))
                .map_err(|e| e.to_string()),
            (a, b) => {
                let mut reasons = Vec::new();
                for (f, r) in [(pair.a, a), (pair.b, b)] {
                    if let Err(reason) = r {
                        if bad_reported.insert(f) {
                            report
                                .bad_frames
                                .push((project.frames[f].clone(), reason.clone()));
                        }
                        reasons.push(format!("bad frame {f}: {reason}"));
                    }
                }
                Err(reasons.join("; "))
            }
        };
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        match outcome {
            Ok(()) => report.computed.push(pair),
            Err(reason) => {
                progress.message(&format!(
                    "tecpiv: pair {}-{} ({name}) failed: {reason}",
                    pair.a, pair.b
                ));
                report.failed.push(PairFailure { pair, reason });
            }
        }
        progress.update(pos + 1, report.failed.len(), &name);
    }
    report.seconds = start.elapsed().as_secs_f64();
    Ok(report)
}

/// The pipeline of the current pair: pairs as far apart as the last share it (one for a
/// consecutive series), so the calibration is loaded once.
struct Pipelines {
    gap: usize,
    pipeline: Option<Pipeline>,
}

impl Pipelines {
    fn new(project: &Project, first: Option<Pair>) -> Result<Pipelines> {
        let mut p = Pipelines {
            gap: 0,
            pipeline: None,
        };
        if let Some(pair) = first {
            p.get(project, pair)?;
        }
        Ok(p)
    }

    fn get(&mut self, project: &Project, pair: Pair) -> Result<&Pipeline> {
        let gap = pair.b - pair.a;
        if self.pipeline.is_none() || gap != self.gap {
            self.pipeline = Some(Pipeline::new(project.pair_settings(pair))?);
            self.gap = gap;
        }
        Ok(self.pipeline.as_ref().expect("set above"))
    }
}

/// Correlates one pair and writes its file.
fn run_pair(
    project: &Project,
    pipeline: &Pipeline,
    engine: &dyn Engine,
    pair: Pair,
    (a, b): (&Image, &Image),
    path: &Path,
) -> Result<()> {
    let (fa, fb) = (&project.frames[pair.a], &project.frames[pair.b]);
    if (a.width, a.height) != (b.width, b.height) {
        return Err(Error::Mismatch(format!(
            "{} is {}×{} but {} is {}×{}",
            fa.display(),
            a.width,
            a.height,
            fb.display(),
            b.width,
            b.height
        )));
    }
    pipeline.check_frame(a.width, a.height, &fa.display().to_string())?;
    let (mut field, _report) = pipeline.process(engine, (a, b))?;
    field.provenance.input_files = vec![fa.display().to_string(), fb.display().to_string()];
    write_field_as(path, &field, project.output.format)
}
