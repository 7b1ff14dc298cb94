//! A streaming batch over the pairs of a [`Project`]: frames are decoded on a reader thread
//! while the previous pair is correlated, each frame once for both of its pairs; each pair's
//! field is written atomically under a deterministic name; finished pairs are skipped on a
//! rerun; a frame that cannot be read fails its pairs and the batch goes on, and where it
//! sits inside a chain of pairs a [`bridge`] pair steps over it.
//!
//! Scale-out: a [`Selection`] (`--shard K/N`, `--pairs A:B`) takes a deterministic part of the
//! pair list, so that a job array spreads one batch over nodes writing into one directory;
//! [`cumulate`] then builds the series file from the per-pair files.

pub mod background;
pub mod bridge;
mod cumulate;
pub mod masks;
mod progress;
mod reader;
mod select;
mod store;

pub use background::{BackgroundReport, FrameReader};
pub use cumulate::{cumulate, CumulateReport};
pub use masks::{Follower, Masker};
pub use progress::{human, peak_memory_mib, peak_memory_mib_of, Progress};
pub use reader::FrameSource;
pub(crate) use select::parse_span;
pub use select::{parse_pairs, parse_shard, Selection};
pub use store::{Store, SERIES_NAME};

use crate::correlate::Engine;
use crate::engine::{run_in, Threads};
use crate::error::{Error, Result};
use crate::field::VectorField;
use crate::image::Image;
use crate::output::write_field_as;
use crate::pipeline::{PairSettings, Pipeline};
use crate::postprocess::PostSettings;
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
    /// Pairs correlated and written by this run, bridges included.
    pub computed: Vec<Pair>,
    /// Pairs already finished by an earlier run.
    pub skipped: Vec<Pair>,
    pub failed: Vec<PairFailure>,
    /// Pairs over bad frames written by this run or an earlier one (see [`bridge`]).
    pub bridged: Vec<Pair>,
    /// Frames that could not be read, with the reason (naming the file).
    pub bad_frames: Vec<(PathBuf, String)>,
    /// Temporary files of killed runs removed.
    pub stale_removed: usize,
    /// The temporal background subtracted from the frames, when the project has one and
    /// pairs were left to compute.
    pub background: Option<BackgroundReport>,
    pub seconds: f64,
}

impl BatchReport {
    /// Human summary, several lines.
    pub fn summary(&self) -> String {
        let rate = self.computed.len() as f64 / self.seconds.max(1e-9);
        let mut s = self
            .background
            .as_ref()
            .map(|b| format!("{}\n", b.line()))
            .unwrap_or_default();
        s += &format!(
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
        for p in &self.bridged {
            s.push_str(&format!(
                "\n  bridged frames {}-{} by pair {}-{}",
                p.a, p.b, p.a, p.b
            ));
        }
        s
    }
}

/// Options of a batch run besides the project.
#[derive(Clone, Debug, Default)]
pub struct BatchOptions {
    pub selection: Selection,
    /// Print the progress line and failures on stderr.
    pub progress: bool,
    /// The pool that decodes and computes every pair (`None`: the caller's).
    pub threads: Option<Threads>,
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
    let masker = project.mask.as_ref().map(Masker::new).transpose()?;
    let background = match pending.first() {
        Some(first) => background::prepare(project, first.a, options.threads.as_ref())?,
        None => None,
    };
    let with_background;
    let project = match &background {
        Some((_, r)) => {
            if options.progress {
                eprintln!("{}", r.line());
            }
            let mut p = project.clone();
            p.settings.enhance.temporal_background_used = Some(r.provenance());
            with_background = p;
            // Its settings now name the background, for the provenance.
            pipelines = Pipelines::new(&with_background, pending.first().copied())?;
            &with_background
        }
        None => project,
    };
    let reader = FrameReader::new(
        project.settings.enhance.grey,
        background.map(|(image, r)| {
            report.background = Some(r.clone());
            (image, r.path)
        }),
    );
    let mut worker = Worker {
        project,
        store: &store,
        engine,
        pipelines,
        masker,
        threads: options.threads.clone(),
    };
    let mut frames = FrameSource::start_with(
        &project.frames,
        &pending,
        READ_AHEAD,
        options.threads.clone(),
        {
            let reader = reader.clone();
            move |path| reader.read(path)
        },
    );
    let mut progress = Progress::new(pending.len(), options.progress);
    let mut bad_reported = std::collections::HashSet::new();
    for (pos, &pair) in pending.iter().enumerate() {
        let (a, b) = frames.pair(pos, pair);
        let path = store.pair_path(pair);
        let outcome = match (a, b) {
            (Ok(a), Ok(b)) => worker.compute(pair, (&a, &b)),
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
    drop(frames);

    // Pairs over the bad frames, each frame read again (bad frames are rare).
    let lost: Vec<bool> = selected
        .iter()
        .map(|p| report.failed.iter().any(|f| f.pair == *p))
        .collect();
    for b in bridge::over_bad_frames(selected, &lost, |f| bad_reported.contains(&f)) {
        let pair = b.pair;
        if !store.is_finished(pair) {
            report.stale_removed += store.remove_stale_temporaries(&[pair])?;
            let read = |f: usize| {
                run_in(options.threads.as_ref(), || reader.read(&project.frames[f]))
                    .map_err(|e| e.to_string())
            };
            let outcome = read(pair.a).and_then(|a| {
                let b = read(pair.b)?;
                worker.compute(pair, (&a, &b))
            });
            if let Err(reason) = outcome {
                progress.message(&format!(
                    "tecpiv: pair {}-{} over bad frames failed: {reason}",
                    pair.a, pair.b
                ));
                report.failed.push(PairFailure { pair, reason });
                continue;
            }
            report.computed.push(pair);
        }
        report.bridged.push(pair);
    }
    report.seconds = start.elapsed().as_secs_f64();
    Ok(report)
}

/// What every pair of a run is computed with.
struct Worker<'a> {
    project: &'a Project,
    store: &'a Store,
    engine: &'a dyn Engine,
    pipelines: Pipelines,
    masker: Option<Masker>,
    threads: Option<Threads>,
}

impl Worker<'_> {
    /// Correlates, post-processes and writes one pair whose frames were read.
    fn compute(&mut self, pair: Pair, (a, b): (&Image, &Image)) -> std::result::Result<(), String> {
        let (project, engine, store) = (self.project, self.engine, self.store);
        let (pipelines, masker) = (&mut self.pipelines, &mut self.masker);
        run_in(self.threads.as_ref(), || {
            pipelines.get(project, pair).and_then(|p| {
                check_pair(project, p, pair, (a, b))?;
                let field = p.process(engine, masker.as_mut(), (a, b))?;
                write_pair(project, field, pair, &store.pair_path(pair))
            })
        })
        .map_err(|e| e.to_string())
    }
}

/// The pipeline of the current pair: pairs as far apart as the last share it (one for a
/// consecutive series), so the calibration is loaded once.
struct Pipelines {
    gap: usize,
    current: Option<PairPipeline>,
}

impl Pipelines {
    fn new(project: &Project, first: Option<Pair>) -> Result<Pipelines> {
        let mut p = Pipelines {
            gap: 0,
            current: None,
        };
        if let Some(pair) = first {
            p.get(project, pair)?;
        }
        Ok(p)
    }

    fn get(&mut self, project: &Project, pair: Pair) -> Result<&PairPipeline> {
        let gap = pair.b - pair.a;
        if self.current.is_none() || gap != self.gap {
            let masked = project.mask.is_some();
            self.current = Some(PairPipeline::new(project.pair_settings(pair), masked)?);
            self.gap = gap;
        }
        Ok(self.current.as_ref().expect("set above"))
    }
}

/// The pair pipeline, with a second one without post-processing where a static mask must go
/// in between correlation and validation (so that replacement never fills masked vectors and
/// no filter or derivative uses them).
struct PairPipeline {
    full: Pipeline,
    correlation_only: Option<Pipeline>,
}

impl PairPipeline {
    fn new(settings: PairSettings, masked: bool) -> Result<PairPipeline> {
        let bare = masked.then(|| PairSettings {
            post: PostSettings::default(),
            ..settings.clone()
        });
        Ok(PairPipeline {
            full: Pipeline::new(settings)?,
            correlation_only: bare.map(Pipeline::new).transpose()?,
        })
    }

    fn check_frame(&self, width: usize, height: usize, name: &str) -> Result<()> {
        self.full.check_frame(width, height, name)
    }

    /// The field of one pair, masked by `mask` when given.
    fn process(
        &self,
        engine: &dyn Engine,
        mask: Option<&mut Masker>,
        frames: (&Image, &Image),
    ) -> Result<VectorField> {
        let (Some(mask), Some(bare)) = (mask, &self.correlation_only) else {
            return Ok(self.full.process(engine, frames)?.0);
        };
        let (mut field, mut report) = bare.process_pixels(engine, frames)?;
        mask.apply(&mut field)?;
        let settings = self.full.settings();
        let mut post = settings.post.clone();
        if settings.calibration.is_some() {
            // Derivatives in board axes come with the conversion to mm.
            post.derivatives = None;
        }
        post.apply(&mut field)?;
        self.full.to_physical(&mut field, &mut report)?;
        field.provenance.settings = toml::to_string(settings).unwrap_or_default();
        Ok(field)
    }
}

/// Checks the frames of one pair before it is processed.
fn check_pair(
    project: &Project,
    pipeline: &PairPipeline,
    pair: Pair,
    (a, b): (&Image, &Image),
) -> Result<()> {
    let (fa, fb) = (&project.frames[pair.a], &project.frames[pair.b]);
    if (a.width, a.height) != (b.width, b.height) {
        return Err(Error::Mismatch(format!(
            "{} but {}",
            a.named_size(fa),
            b.named_size(fb)
        )));
    }
    pipeline.check_frame(a.width, a.height, &fa.display().to_string())
}

/// Writes one pair's field under its deterministic name.
fn write_pair(project: &Project, mut field: VectorField, pair: Pair, path: &Path) -> Result<()> {
    let (fa, fb) = (&project.frames[pair.a], &project.frames[pair.b]);
    field.provenance.input_files = vec![fa.display().to_string(), fb.display().to_string()];
    write_field_as(path, &field, project.output.format)
}
