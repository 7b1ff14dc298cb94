//! `tecpiv advise FRAME`: candidate settings measured on the frame's own texture moved by known
//! fields; a table, the recommendation, `--json`, and `--write-project`.

use super::backend::{runtime, BackendArgs};
use super::piv::PivArgs;
use super::ExitCode;
use crate::advise::{self, Advice, AdviseOptions, Candidate};
use crate::error::{Error, Result};
use crate::grid::Roi;
use crate::image_io::{read_image_as, Grey};
use crate::pipeline::PairSettings;
use clap::Parser;
use std::io::Write;
use std::path::PathBuf;

/// Measure candidate settings on warps of the frame itself and recommend the most accurate.
#[derive(clap::Args, Debug, Clone)]
pub struct AdviseArgs {
    /// A frame of the series (TIFF, PNG, JPEG, BMP, PGM, DNG).
    pub frame: PathBuf,
    /// Region the PIV will measure, half-open pixels x0,y0,x1,y1 [default: the whole frame].
    #[arg(long, value_parser = Roi::parse)]
    pub roi: Option<Roi>,
    /// Largest displacement expected between the frames of a pair (px).
    #[arg(long, value_name = "PX", default_value_t = 4.0)]
    pub max_displacement: f64,
    /// Largest acceptable vector spacing (px) [default: any].
    #[arg(long, value_name = "PX")]
    pub resolution: Option<f64>,
    /// Print the candidates and the recommendation as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write the recommendation as the [enhance] and [piv] tables of a project file (a new
    /// file; an existing one is not overwritten).
    #[arg(long, value_name = "P.toml")]
    pub write_project: Option<PathBuf>,
    /// Colour to grey when the frame is read, as `tecpiv piv --grey-from`.
    #[arg(long, value_name = "MODE", default_value = "luma")]
    pub grey_from: Grey,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// Worker threads [default: one per core].
    #[arg(long)]
    pub threads: Option<usize>,
}

/// `tecpiv piv` parsing `args` between two frame names and `-o`: the settings those arguments
/// run, by the command's own parser.
pub fn piv_settings(args: &[String]) -> Result<PairSettings> {
    #[derive(Parser)]
    struct Piv {
        #[command(flatten)]
        piv: PivArgs,
    }
    let line = ["piv", "a", "b", "-o", "out.nc"]
        .into_iter()
        .map(String::from)
        .chain(args.iter().cloned());
    let parsed = Piv::try_parse_from(line)
        .map_err(|e| Error::Settings(format!("tecpiv piv {}: {e}", args.join(" "))))?;
    parsed.piv.pair_settings()
}

/// `piv_settings` of a candidate's arguments.
pub fn candidate_settings(c: &Candidate) -> Result<PairSettings> {
    piv_settings(&c.args())
}

pub fn run(args: &AdviseArgs) -> Result<ExitCode> {
    let options = AdviseOptions {
        roi: args.roi,
        max_displacement: args.max_displacement,
        resolution: args.resolution,
    };
    options.check()?;
    if let Some(p) = args.write_project.as_ref().filter(|p| p.exists()) {
        return Err(Error::Settings(format!(
            "--write-project {}: the file exists; give a new name and copy its tables into \
             the project",
            p.display()
        )));
    }
    let rt = runtime(&args.backend, args.threads)?;
    let frame = rt
        .threads()
        .install(|| read_image_as(&args.frame, args.grey_from))?;
    let advice =
        rt.install(|engine| advise::advise(engine, &frame, &options, &candidate_settings))?;
    let Some(best) = advice.recommended() else {
        print_table(&advice, args);
        return Err(Error::Settings(format!(
            "{}: no candidate measured {:.0} % of its vectors on the test pairs (is the frame \
             textured, is --max-displacement right?)",
            args.frame.display(),
            100.0 * advise::MIN_VALID_FRACTION
        )));
    };
    if args.json {
        println!("{}", json(&advice));
    } else {
        print_table(&advice, args);
    }
    if let Some(path) = &args.write_project {
        let text = format!(
            "# tecpiv advise {}: RMS error {:.4} px on warps of the frame, {} px spacing\n{}",
            args.frame.display(),
            best.rms_px,
            best.step_px,
            best.candidate.project_block()
        );
        crate::image_io::atomic::write_atomically(path, |w| {
            w.write_all(text.as_bytes()).map_err(|e| Error::io(path, e))
        })?;
        eprintln!("wrote {}", path.display());
    }
    Ok(ExitCode::Success)
}

fn print_table(advice: &Advice, args: &AdviseArgs) {
    println!(
        "{}: {} test pairs ({} crops, displacements up to {} px); seconds per pair at the \
         region's size",
        args.frame.display(),
        advice.pairs,
        advice.crops.len(),
        args.max_displacement
    );
    println!(
        "{:>3}  {:<50} {:>9} {:>9} {:>7} {:>5} {:>9}",
        "", "settings", "rms px", "bias px", "valid", "step", "s/pair"
    );
    for (k, m) in advice.measured.iter().enumerate() {
        let mark = if advice.recommended == Some(k) {
            "->"
        } else {
            ""
        };
        println!(
            "{mark:>3}  {:<50} {:>9.4} {:>9.4} {:>6.1}% {:>5} {:>9.3}",
            m.candidate.label(),
            m.rms_px,
            m.bias_px,
            100.0 * m.valid_fraction,
            m.step_px,
            m.seconds
        );
    }
    if let Some(best) = advice.recommended() {
        println!(
            "recommended: tecpiv piv A B -o OUT {}",
            best.candidate.args().join(" ")
        );
    }
}

/// The advice as `{"candidates": [...], "recommended": {...}}` (usable candidates only: a
/// candidate that lost vectors has no RMS error to compare).
pub fn json(advice: &Advice) -> String {
    let candidates: Vec<serde_json::Value> = advice
        .measured
        .iter()
        .filter(|m| m.usable())
        .map(|m| {
            serde_json::json!({
                "args": m.candidate.args(),
                "rms_px": m.rms_px,
                "bias_px": m.bias_px,
                "step_px": m.step_px,
                "seconds": m.seconds,
            })
        })
        .collect();
    let recommended = advice.recommended().map(|m| {
        serde_json::json!({
            "args": m.candidate.args(),
            "rms_px": m.rms_px,
            "step_px": m.step_px,
        })
    });
    serde_json::json!({"candidates": candidates, "recommended": recommended}).to_string()
}
