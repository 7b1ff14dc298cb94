//! `tecpiv bench-case`: times the correlation of one pair on one engine and prints one JSON line
//! (adapter, seconds per pair, vectors/s, peak memory), or lists the GPU adapters. It is what
//! `benches/device.sh` runs on a machine that has only the release binary: frames are read
//! before the clock starts, so the time is the pair's correlation (and, with `--passes`, every
//! pass's deformation and validation) alone.

use super::backend::{self, BackendArgs};
use super::ExitCode;
use crate::correlate::multipass::{MultipassSettings, Predictors};
use crate::error::{Error, Result};
use crate::grid::GridSpec;
use crate::image_io::read_pair;
use crate::pipeline::{PairSettings, Pipeline};
use crate::postprocess::PostSettings;
use crate::validate::{Filter, ValidationSettings};
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct BenchCaseArgs {
    /// Print one JSON line per GPU adapter (name, backend, device type, driver) and exit.
    #[arg(long)]
    pub list_adapters: bool,
    /// The pair's two frames (e.g. from `tecpiv synth`).
    #[arg(num_args = 2, value_names = ["FRAME_A", "FRAME_B"], required_unless_present = "list_adapters")]
    pub frames: Vec<PathBuf>,
    /// Name of the case, copied into the JSON line.
    #[arg(long, default_value = "pair")]
    pub case: String,
    /// Window of a single pass (px).
    #[arg(long, default_value_t = 32)]
    pub window: usize,
    /// Step of a single pass (px).
    #[arg(long, default_value_t = 16)]
    pub step: usize,
    /// Multi-pass windows, e.g. 128,64,32 (replaces --window/--step), with validation of each
    /// predictor and of the result by the normalised median test.
    #[arg(long, value_delimiter = ',', value_name = "W,W,…")]
    pub passes: Vec<usize>,
    /// Overlap of the multi-pass windows (%).
    #[arg(long, default_value_t = 50.0)]
    pub overlap: f64,
    /// Timed runs after one warm-up run; the median is printed.
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Threads for the CPU stages (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
    #[command(flatten)]
    pub backend: BackendArgs,
}

pub fn run(args: &BenchCaseArgs) -> Result<ExitCode> {
    if args.list_adapters {
        return list_adapters();
    }
    if args.repeats == 0 {
        return Err(Error::Settings("--repeats must be at least 1".into()));
    }
    let settings = pair_settings(args)?;
    let pipeline = Pipeline::new(settings)?;
    let runtime = backend::runtime(&args.backend, args.threads)?;
    let (a, b) = read_pair(&args.frames[0], &args.frames[1])?;
    pipeline.check_frame(a.width, a.height, &args.frames[0].display().to_string())?;
    let mut times = Vec::with_capacity(args.repeats);
    let mut vectors = 0;
    for k in 0..=args.repeats {
        let start = Instant::now();
        let (field, _) = runtime.install(|engine| pipeline.process(engine, (&a, &b)))?;
        if k > 0 {
            times.push(start.elapsed().as_secs_f64());
        }
        vectors = field.len();
    }
    times.sort_by(f64::total_cmp);
    let seconds = times[times.len() / 2];
    let info = runtime.engine().info();
    let line = serde_json::json!({
        "case": args.case,
        "engine": info.engine,
        "adapter": info.adapter,
        "width": a.width,
        "height": a.height,
        "vectors": vectors,
        "seconds_per_pair": round(seconds, 4),
        "vectors_per_s": round(vectors as f64 / seconds, 0),
        "host_peak_mb": crate::batch::peak_memory_mib().map(|m| round(m, 0)),
        "repeats": args.repeats,
        "threads": runtime.threads().count(),
    });
    println!("{line}");
    Ok(ExitCode::Success)
}

fn round(v: f64, digits: i32) -> f64 {
    let s = 10f64.powi(digits);
    (v * s).round() / s
}

/// A single pass at --window/--step, or the multi-pass of --passes, both validated by the
/// normalised median test as `tecpiv piv` does by default.
fn pair_settings(args: &BenchCaseArgs) -> Result<PairSettings> {
    let multipass = if args.passes.is_empty() {
        None
    } else {
        Some(MultipassSettings::from_windows(
            &args.passes,
            args.overlap,
            Predictors::Coarse,
        )?)
    };
    Ok(PairSettings {
        grid: GridSpec::square(args.window, args.step),
        multipass,
        correlation: Default::default(),
        enhance: Default::default(),
        post: PostSettings {
            validation: ValidationSettings {
                filters: vec![Filter::median_default()],
            },
            ..PostSettings::default()
        },
        dt: None,
        calibration: None,
        uniform_px_per_mm: None,
    })
}

#[cfg(feature = "gpu")]
fn list_adapters() -> Result<ExitCode> {
    for a in crate::gpu::list_adapters() {
        let line = serde_json::json!({
            "adapter": a.name,
            "backend": format!("{:?}", a.backend),
            "device_type": format!("{:?}", a.device_type),
            "driver": a.driver,
        });
        println!("{line}");
    }
    Ok(ExitCode::Success)
}

#[cfg(not(feature = "gpu"))]
fn list_adapters() -> Result<ExitCode> {
    Ok(ExitCode::Success)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: BenchCaseArgs,
    }

    #[test]
    fn multi_pass_settings_from_the_windows() {
        let c = Cli::parse_from(["x", "a.tif", "b.tif", "--passes", "128,64,32"]);
        let s = pair_settings(&c.args).unwrap();
        let m = s.multipass.unwrap();
        assert_eq!(m.passes.first().unwrap().window, (128, 128));
        assert_eq!(m.passes.last().unwrap().window, (32, 32));
        assert_eq!(m.passes.last().unwrap().step, (16, 16));
        let c = Cli::parse_from(["x", "a.tif", "b.tif", "--window", "128", "--step", "32"]);
        let s = pair_settings(&c.args).unwrap();
        assert!(s.multipass.is_none());
        assert_eq!(s.grid, GridSpec::square(128, 32));
        assert!(Cli::try_parse_from(["x", "a.tif"]).is_err());
        assert!(Cli::try_parse_from(["x", "--list-adapters"]).is_ok());
    }
}
