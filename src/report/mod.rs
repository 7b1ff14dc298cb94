//! The validation report (`tecpiv validate`): the TecPIV paper's synthetic tests (§4) and the
//! cases beyond it, each measured against its analytic field, written as `index.md` with
//! figures, tables, the paper's numbers and, given a Python with OpenPIV (and fluidimage), the
//! peers' numbers on the same images.
//!
//! Every section is a function of the [`Context`]: the full run uses the paper's sizes, the
//! quick run reduced ones. Checked numbers carry their bound ([`Check`]), so the report states
//! what each was held to and the quick run's test asserts the same bounds.

mod cumulative;
mod doc;
mod fault;
mod gpu;
mod large;
mod machine;
mod measure;
mod peers;
mod plot;
mod rankine;
mod shear;
mod sweeps;
mod texture;
mod timing;

pub use doc::{Bound, Check, Section, Table};

use crate::engine::{Backend, EngineBuilder, Runtime};
use crate::error::{Error, Result};
use crate::image_io::atomic::write_atomically;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What to run and where to write it.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Reduced sizes (the test suite's run) instead of the paper's.
    pub quick: bool,
    /// A Python with `openpiv` (and `fluidimage`): OpenPIV windef's (and fluidimage's) numbers
    /// on the same images.
    pub peers: Option<PathBuf>,
    /// Directory of `index.md` and the figures.
    pub dir: PathBuf,
    /// CPU threads (default: all cores).
    pub threads: Option<usize>,
    /// Only the sections whose title contains one of these (all when empty).
    pub only: Vec<String>,
}

/// What every section works with.
pub struct Context {
    pub quick: bool,
    pub dir: PathBuf,
    /// The CPU engine and its pool.
    pub cpu: Runtime,
    pub peers: Option<peers::Peers>,
}

impl Context {
    /// `full` in the full run, `quick` in the quick one.
    pub fn pick<T>(&self, full: T, quick: T) -> T {
        if self.quick {
            quick
        } else {
            full
        }
    }

    /// Writes a figure into the report's directory and returns its file name.
    pub fn figure(&self, name: &str, canvas: &crate::render::canvas::Canvas) -> Result<String> {
        let file = format!("{name}.png");
        canvas.write_png(&self.dir.join(&file), name)?;
        Ok(file)
    }

    /// The peers' runs on the pair (none without `--peers`).
    pub fn peer_runs(
        &self,
        name: &str,
        pair: (&crate::image::Image, &crate::image::Image),
        windows: &[usize],
        overlap: f64,
    ) -> Result<Vec<peers::PeerRun>> {
        match &self.peers {
            Some(p) => p.run(name, pair, windows, overlap),
            None => Ok(Vec::new()),
        }
    }

    /// Draws `plot`, writes it as `name`.png and lists it in `s`.
    pub fn draw(&self, s: &mut Section, name: &str, plot: &plot::Plot) -> Result<()> {
        s.figures.push(self.figure(name, &plot.canvas()?)?);
        Ok(())
    }
}

/// The report's sections and the seconds each took.
pub struct Report {
    pub header: String,
    pub sections: Vec<Section>,
}

impl Report {
    pub fn checks(&self) -> impl Iterator<Item = &Check> {
        self.sections.iter().flat_map(|s| &s.checks)
    }

    /// The checks that did not hold.
    pub fn failed(&self) -> Vec<&Check> {
        self.checks().filter(|c| !c.passed()).collect()
    }

    pub fn check(&self, name: &str) -> Option<&Check> {
        self.checks().find(|c| c.name == name)
    }

    pub fn markdown(&self) -> String {
        let mut out = self.header.clone();
        for s in &self.sections {
            s.markdown(&mut out);
        }
        out
    }
}

type SectionFn = fn(&Context) -> Result<Section>;

/// The sections in the report's order.
const SECTIONS: [(&str, SectionFn); 14] = [
    ("Rankine vortex", rankine::section),
    ("Shear zones", shear::section),
    ("Error against window size", sweeps::window_section),
    ("Error against overlap", sweeps::overlap_section),
    ("Error against particle density", sweeps::density_section),
    ("Cumulative strain", cumulative::section),
    ("Followed polygon", cumulative::polygon_section),
    ("Very large pair", large::section),
    ("Time against cores", timing::cores_section),
    ("Time against image size", timing::size_section),
    ("Fault", fault::fault_section),
    ("Narrow shear zones", fault::narrow_section),
    ("Real texture", texture::section),
    ("GPU against CPU", gpu::section),
];

/// Runs the sections and writes `index.md` after each (so an interrupted run leaves the
/// finished ones).
pub fn run(options: &Options) -> Result<Report> {
    std::fs::create_dir_all(&options.dir).map_err(|e| Error::io(&options.dir, e))?;
    let cpu = EngineBuilder::new()
        .backend(Backend::Cpu)
        .threads(options.threads)
        .build()?;
    let peers = match &options.peers {
        Some(python) => Some(peers::Peers::new(python, &options.dir)?),
        None => None,
    };
    let ctx = Context {
        quick: options.quick,
        dir: options.dir.clone(),
        cpu,
        peers,
    };
    let started = Instant::now();
    let mut report = Report {
        header: String::new(),
        sections: Vec::new(),
    };
    for (title, section) in SECTIONS {
        if !options.only.is_empty() && !options.only.iter().any(|o| title.contains(o.as_str())) {
            continue;
        }
        let start = Instant::now();
        let mut s = section(&ctx)?;
        s.seconds = start.elapsed().as_secs_f64();
        eprintln!("validate: {title}: {:.1} s", s.seconds);
        report.sections.push(s);
        report.header = machine::header(&ctx, started.elapsed().as_secs_f64());
        write_index(&options.dir.join("index.md"), &report.markdown())?;
    }
    if let Some(p) = &ctx.peers {
        p.clean()?;
    }
    Ok(report)
}

fn write_index(path: &Path, text: &str) -> Result<()> {
    write_atomically(path, |w| {
        w.write_all(text.as_bytes()).map_err(|e| Error::io(path, e))
    })
}
