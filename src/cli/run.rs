//! `tecpiv run project.toml [--shard K/N | --pairs A:B]` and `tecpiv cumulate project.toml`.

use super::backend::{runtime, BackendArgs};
use super::ExitCode;
use crate::batch::{self, parse_pairs, parse_shard, BatchOptions, Selection};
use crate::error::Result;
use crate::project::Project;
use std::path::PathBuf;

/// A batch over the pairs of a project file.
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// Project file (see `tecpiv init`).
    pub project: PathBuf,
    /// Run shard K of N (1 ≤ K ≤ N): the K-th of N contiguous blocks of pairs, e.g. one per
    /// Slurm array task. The series is then made by `tecpiv cumulate`.
    #[arg(long, value_name = "K/N", value_parser = parse_shard, conflicts_with = "pairs")]
    pub shard: Option<Selection>,
    /// Run pairs A to B−1 (0-based, half-open; `A:` to the end).
    #[arg(long, value_name = "A:B", value_parser = parse_pairs)]
    pub pairs: Option<Selection>,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// Worker threads for every stage: decoding, enhancement, correlation, deformation and
    /// post-processing [default: one per core].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Do not write the series file at the end, even when the whole batch ran.
    #[arg(long)]
    pub no_series: bool,
    /// No progress line (failures and the summary are still printed).
    #[arg(long, short)]
    pub quiet: bool,
}

/// Builds the series file of a project from its per-pair files (after a sharded run).
#[derive(clap::Args, Debug, Clone)]
pub struct CumulateArgs {
    /// Project file.
    pub project: PathBuf,
}

pub fn run(args: &RunArgs) -> Result<ExitCode> {
    let project = Project::load(&args.project)?;
    let selection = args.shard.or(args.pairs).unwrap_or_default();
    let total = project.pairs().len();
    let range = selection.range(total)?;
    let rt = runtime(&args.backend, args.threads)?;
    eprintln!(
        "{}: {} frames, {} pairs; running pairs {}..{} on {} ({})",
        args.project.display(),
        project.frames.len(),
        total,
        range.start,
        range.end,
        rt.engine().info().engine,
        rt.reason()
    );
    let options = BatchOptions {
        selection,
        progress: !args.quiet,
        threads: Some(rt.threads().clone()),
    };
    let report = batch::run(&project, rt.engine(), options)?;
    eprintln!("{}", report.summary());
    if let Some(mib) = batch::peak_memory_mib() {
        eprintln!("peak memory (VmHWM) after the pairs: {mib:.0} MiB");
    }
    if report.selected > 0 && report.failed.len() == report.selected {
        let first = &report.failed[0];
        return Err(crate::Error::Settings(format!(
            "every one of the {} pairs failed, so no series was made; the first, pair {}-{}: {}",
            report.selected, first.pair.a, first.pair.b, first.reason
        )));
    }
    let mut code = ExitCode::partial_if(!report.failed.is_empty());
    // Only a run over the whole series writes it; after shards, `tecpiv cumulate` does.
    let series = project.output.series && !args.no_series && selection == Selection::All;
    let stale = !project.output.directory.join(batch::SERIES_NAME).is_file();
    if series && (!report.computed.is_empty() || stale) {
        code = code.max(rt.threads().install(|| cumulate(&project))?);
        if let Some(mib) = batch::peak_memory_mib() {
            eprintln!("peak memory (VmHWM) after the series: {mib:.0} MiB");
        }
    }
    Ok(code)
}

/// Writes the series and prints what it found; [`ExitCode::Partial`] when pairs were missing.
fn cumulate(project: &Project) -> Result<ExitCode> {
    let r = batch::cumulate(project)?;
    for (p, reason) in &r.missing {
        eprintln!("tecpiv: series: pair {}-{} missing: {reason}", p.a, p.b);
    }
    for p in &r.bridged {
        eprintln!(
            "series: frames {}-{} stepped over by pair {}-{} (bad frames in between)",
            p.a, p.b, p.a, p.b
        );
    }
    let extra = match &r.cumulative {
        Some(c) => format!(
            " with cumulative fields ({} Eulerian vectors short of an increment, {} material \
             points not followed to the end)",
            c.eulerian_incomplete, c.lagrangian_stopped
        ),
        None => String::new(),
    };
    eprintln!(
        "series: {} ({} time steps, {} missing){extra}",
        r.path.display(),
        r.frames,
        r.missing.len()
    );
    match &r.region {
        Some(crate::project::FollowRegion::Rectangle([x0, y0, x1, y1])) => eprintln!(
            "series: followed rectangle at the last frame [{x0:.2}, {y0:.2}, {x1:.2}, {y1:.2}] px"
        ),
        Some(crate::project::FollowRegion::Polygon(p)) => {
            let (x0, y0, x1, y1) = p.bounds();
            eprintln!(
                "series: followed polygon at the last frame: {} vertices within \
                 [{x0:.2}, {y0:.2}, {x1:.2}, {y1:.2}] px",
                p.vertices().len()
            )
        }
        None => {}
    }
    Ok(ExitCode::partial_if(!r.missing.is_empty()))
}

pub fn run_cumulate(args: &CumulateArgs) -> Result<ExitCode> {
    cumulate(&Project::load(&args.project)?)
}
