//! `tecpiv demo`: the whole chain on built-in defaults, with its error against the exact field.

use super::backend::{runtime, BackendArgs};
use super::ExitCode;
use crate::accuracy::{compare, one_window_border};
use crate::correlate::{self, CorrelationSettings};
use crate::error::Result;
use crate::grid::{Grid, GridSpec};
use crate::image_io::{write_image, BitDepth};
use crate::output::write_field;
use crate::synth::{exact_field, try_render_pair, Flow, ParticleSettings};
use std::path::PathBuf;
use std::time::Instant;

/// A Rankine vortex (DESIGN §5, scaled to `--size`): centre in the middle, radius a quarter of
/// the image, 5 px maximum displacement; particles 3 ± 0.5 px at 0.028 px⁻².
#[derive(clap::Args, Debug, Clone)]
pub struct DemoArgs {
    /// Image size in pixels (square).
    #[arg(long, default_value_t = 1024)]
    pub size: usize,
    /// Interrogation window in pixels.
    #[arg(long, default_value_t = 32)]
    pub window: usize,
    /// Step between windows in pixels.
    #[arg(long, default_value_t = 16)]
    pub step: usize,
    /// Seed of the synthetic particles.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Directory for the frames, the measured and the exact field.
    #[arg(short, long, default_value = "tecpiv-demo")]
    pub output: PathBuf,
    #[command(flatten)]
    pub backend: BackendArgs,
}

pub fn run(args: &DemoArgs) -> Result<ExitCode> {
    let n = args.size as f64;
    let flow = Flow::rankine((n / 2.0, n / 2.0), n / 4.0, 5.0);
    let grid = Grid::new(
        &GridSpec::square(args.window, args.step),
        args.size,
        args.size,
    )?;
    let start = Instant::now();
    let (a, b) = try_render_pair(
        args.size,
        args.size,
        &ParticleSettings::default(),
        &flow,
        args.seed,
    )?;
    let render_s = start.elapsed().as_secs_f64();
    std::fs::create_dir_all(&args.output).map_err(|e| crate::Error::io(&args.output, e))?;
    let dir = &args.output;
    write_image(&dir.join("frame_a.tif"), &a, BitDepth::U8)?;
    write_image(&dir.join("frame_b.tif"), &b, BitDepth::U8)?;

    let rt = runtime(&args.backend, None)?;
    let engine = rt.engine();
    let settings = CorrelationSettings {
        window_offset: true,
        ..CorrelationSettings::default()
    };
    let start = Instant::now();
    let mut field = rt.install(|engine| correlate::run(engine, &a, &b, &grid, &settings))?;
    let piv_s = start.elapsed().as_secs_f64();
    field.provenance.input_files = vec!["frame_a.tif".into(), "frame_b.tif".into()];
    field.provenance.settings = toml::to_string(&settings).unwrap_or_default();
    let exact = exact_field(&flow, &grid);
    write_field(&dir.join("field.nc"), &field)?;
    write_field(&dir.join("field.csv"), &field)?;
    write_field(&dir.join("exact.csv"), &exact)?;

    let error = compare(&field, &exact, one_window_border(&field));
    let info = engine.info();
    println!(
        "Rankine vortex {0}×{0}, radius {1} px, max displacement 5 px; window {2}, step {3}",
        args.size,
        args.size / 4,
        args.window,
        args.step
    );
    println!(
        "rendered in {render_s:.2} s; correlated {} vectors in {piv_s:.3} s on {} ({}; {})",
        field.len(),
        info.engine,
        info.adapter,
        rt.reason()
    );
    println!("error against the exact field (border of one window excluded): {error}");
    println!(
        "wrote {}/{{frame_a.tif, frame_b.tif, field.nc, field.csv, exact.csv}}",
        dir.display()
    );
    Ok(ExitCode::Success)
}
