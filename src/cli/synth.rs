//! `tecpiv synth`: synthetic particle images of a known flow, and the exact field beside them.
//!
//! Writes `frame_0000.tif`, `frame_0001.tif`, … (8- or 16-bit grey TIFF), `exact.csv` (or
//! `.nc`) with the exact per-pair displacement on the chosen grid (the same for every pair,
//! since a flow is the same map each step), for a series of more than two frames also
//! `exact_cumulative.csv` (Lagrangian, frame 0 to the last frame), and `synth.toml` with every
//! setting, so that a run can be repeated exactly.

use super::{parse, ExitCode};
use crate::error::{Error, Result};
use crate::grid::{Grid, GridSpec};
use crate::image_io::atomic::write_atomically;
use crate::image_io::{write_image_described, BitDepth};
use crate::output::write_field;
use crate::synth::{
    exact_cumulative_field, exact_field, render_series, Axis, Flow, Jitter, ParticleSettings,
    DEFAULT_JITTER_LENGTH,
};
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Which flow to impose.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FlowKind {
    /// The same displacement (--u, --v) everywhere.
    Uniform,
    /// Rankine vortex (--centre, --radius, --max-displacement).
    Rankine,
    /// Shear zone with an erf profile (--centre, --zone-width, --v-left, --v-right, --axis).
    Shear,
    /// Solid-body rotation (--centre, --angle).
    Rotation,
    /// Fault: slip along its trace, --v-left on one side and --v-right on the other, changing
    /// linearly over --zone-width (default 0: a step); the trace through --centre, --angle
    /// degrees counter-clockwise from vertical.
    Fault,
}

/// Coordinate a shear zone varies across.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum AxisArg {
    /// v(x): a vertical zone, displacement along y.
    X,
    /// u(y): a horizontal zone, displacement along x.
    Y,
}

/// File format of the exact field.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ExactFormat {
    Csv,
    Nc,
}

/// Synthesise particle images of a known flow (DESIGN §5 test cases) and its exact field.
#[derive(clap::Args, Debug, Clone)]
pub struct SynthArgs {
    /// Flow to impose.
    #[arg(long, value_enum, default_value = "rankine")]
    pub flow: FlowKind,
    /// Image size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "1024x1024", value_parser = parse::size)]
    pub size: (usize, usize),
    /// Number of frames: 2 is a pair; more is a series advected frame after frame with no
    /// particles injected.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub frames: u32,
    /// Output directory (created if missing).
    #[arg(short = 'o', long = "output", default_value = "synth")]
    pub output: PathBuf,
    /// Seed of all random numbers: the same seed gives bit-identical images.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,

    /// Particles per square pixel (paper range 0.001–1).
    #[arg(long, default_value_t = 0.028, allow_negative_numbers = true)]
    pub density: f64,
    /// Mean particle diameter in pixels (at e⁻² of the peak, σ = diameter / 4).
    #[arg(long, default_value_t = 3.0, allow_negative_numbers = true)]
    pub diameter: f64,
    /// Standard deviation of the particle diameter in pixels.
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    pub diameter_sigma: f64,
    /// Smallest particle peak intensity, fraction of full scale.
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    pub peak_min: f64,
    /// Largest particle peak intensity, fraction of full scale.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub peak_max: f64,
    /// Background level, fraction of full scale.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub background: f64,
    /// Standard deviation of Gaussian noise, grey levels of the bit depth.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub noise: f64,
    /// Bit depth of the frames: 8 or 16.
    #[arg(long, default_value_t = 8, value_parser = parse::bits)]
    pub bits: u32,
    /// Own motion of every particle on top of the flow (grain-scale decorrelation): a random
    /// field, new every pair, with standard deviation SIGMA px per component and Gaussian
    /// correlation of length LENGTH px [default length 3]; the exact field stays the flow's.
    #[arg(long, value_name = "SIGMA[,LENGTH]", value_parser = parse_jitter)]
    pub jitter: Option<Jitter>,

    /// Uniform flow: displacement along x (right), pixels per pair.
    #[arg(long, default_value_t = 2.37, allow_negative_numbers = true)]
    pub u: f64,
    /// Uniform flow: displacement along y (down), pixels per pair.
    #[arg(long, default_value_t = -1.61, allow_negative_numbers = true)]
    pub v: f64,
    /// Centre X,Y in pixels of the vortex or the rotation; for a shear zone its X (axis x) or
    /// Y (axis y) is the zone's centre [default: the image centre].
    #[arg(long, value_parser = parse::number_pair, allow_negative_numbers = true)]
    pub centre: Option<(f64, f64)>,
    /// Rankine vortex: core radius in pixels [default: 0.256 × the smaller image side, the
    /// paper's 1024 px at 4000 px].
    #[arg(long, allow_negative_numbers = true)]
    pub radius: Option<f64>,
    /// Rankine vortex: displacement at r = radius, pixels per pair (positive turns
    /// counter-clockwise on screen).
    #[arg(long, default_value_t = 5.0, allow_negative_numbers = true)]
    pub max_displacement: f64,
    /// Shear zone: width in pixels over which 95 % of the change happens [default: half the
    /// image side across the zone, the paper's 2000 px at 4000 px]; fault: width of its
    /// linear ramp [default: 0, a step].
    #[arg(long, allow_negative_numbers = true)]
    pub zone_width: Option<f64>,
    /// Shear zone: displacement on the side of smaller x (or y), pixels per pair; fault: slip
    /// on the side of smaller x at angle 0.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub v_left: f64,
    /// Shear zone: displacement on the side of larger x (or y), pixels per pair; fault: slip
    /// on the other side.
    #[arg(long, default_value_t = 5.0, allow_negative_numbers = true)]
    pub v_right: f64,
    /// Shear zone: the coordinate the displacement varies across.
    #[arg(long, value_enum, default_value = "x")]
    pub axis: AxisArg,
    /// Rotation: angle per pair in degrees, counter-clockwise on screen [default: 5 px of
    /// displacement at half the smaller image side]; fault: angle of its trace from vertical,
    /// counter-clockwise on screen [default: 0].
    #[arg(long, allow_negative_numbers = true)]
    pub angle: Option<f64>,

    /// Window size in pixels of the grid of the exact field.
    #[arg(long, default_value_t = 32)]
    pub window: usize,
    /// Step in pixels of the grid of the exact field.
    #[arg(long, default_value_t = 16)]
    pub step: usize,
    /// Format of the exact field: csv or nc (NetCDF, pivpy/xarray layout).
    #[arg(long, value_enum, default_value = "csv")]
    pub exact_format: ExactFormat,
}

impl SynthArgs {
    /// The particles, the flow and the grid of the exact field, checked (sizes against memory)
    /// before anything is rendered.
    pub fn checked(&self) -> Result<(ParticleSettings, Flow, Grid)> {
        let (width, height) = self.size;
        let settings = self.particle_settings();
        let flow = self.flow();
        settings.validate()?;
        flow.validate()?;
        let size = format!("--size {width}x{height}");
        crate::limits::check_pixels(&size, width, height)?;
        crate::limits::check_memory(
            &size,
            crate::synth::memory_estimate(width, height, &settings, &flow),
        )?;
        let grid = Grid::new(&GridSpec::square(self.window, self.step), width, height)?;
        Ok((settings, flow, grid))
    }

    /// The particle settings these arguments ask for.
    pub fn particle_settings(&self) -> ParticleSettings {
        ParticleSettings {
            diameter: self.diameter,
            diameter_sigma: self.diameter_sigma,
            density: self.density,
            peak_min: self.peak_min,
            peak_max: self.peak_max,
            background: self.background,
            noise: self.noise,
            bits: self.bits,
            jitter: self.jitter,
        }
    }

    /// The flow these arguments ask for, with defaults scaled to the image size.
    pub fn flow(&self) -> Flow {
        let (w, h) = (self.size.0 as f64, self.size.1 as f64);
        // Pixel centres run from 0 to w − 1: the middle is at (w − 1) / 2.
        let (cx, cy) = self.centre.unwrap_or(((w - 1.0) / 2.0, (h - 1.0) / 2.0));
        let short = w.min(h);
        match self.flow {
            FlowKind::Uniform => Flow::Uniform {
                u: self.u,
                v: self.v,
            },
            FlowKind::Rankine => Flow::Rankine {
                cx,
                cy,
                radius: self.radius.unwrap_or(0.256 * short),
                max_displacement: self.max_displacement,
            },
            FlowKind::Shear => {
                let (axis, centre, across) = match self.axis {
                    AxisArg::X => (Axis::X, cx, w),
                    AxisArg::Y => (Axis::Y, cy, h),
                };
                Flow::ShearZone {
                    centre,
                    width: self.zone_width.unwrap_or(across / 2.0),
                    v_left: self.v_left,
                    v_right: self.v_right,
                    axis,
                }
            }
            FlowKind::Rotation => Flow::SolidRotation {
                cx,
                cy,
                angle_rad: self
                    .angle
                    .map(f64::to_radians)
                    .unwrap_or(5.0 / (short / 2.0).max(1.0)),
            },
            FlowKind::Fault => Flow::Fault {
                cx,
                cy,
                angle_rad: self.angle.unwrap_or(0.0).to_radians(),
                width: self.zone_width.unwrap_or(0.0),
                slip_left: self.v_left,
                slip_right: self.v_right,
            },
        }
    }
}

/// `SIGMA` or `SIGMA,LENGTH` in pixels.
fn parse_jitter(text: &str) -> std::result::Result<Jitter, String> {
    let (sigma, length) = match text.split_once(',') {
        Some((s, l)) => (s, Some(l)),
        None => (text, None),
    };
    let number = |t: &str| {
        t.trim()
            .parse::<f64>()
            .map_err(|_| format!("'{text}': expected SIGMA or SIGMA,LENGTH in pixels"))
    };
    let jitter = Jitter {
        sigma: number(sigma)?,
        length: length
            .map(number)
            .transpose()?
            .unwrap_or(DEFAULT_JITTER_LENGTH),
    };
    jitter.validate().map_err(|e| e.to_string())?;
    Ok(jitter)
}

/// Everything that defines a run, written as `synth.toml`.
#[derive(Serialize)]
struct Record<'a> {
    tool_version: &'a str,
    width: usize,
    height: usize,
    frames: u32,
    seed: u64,
    window: usize,
    step: usize,
    particles: &'a ParticleSettings,
    flow: &'a Flow,
}

pub fn run(args: &SynthArgs) -> Result<ExitCode> {
    let (width, height) = args.size;
    let (settings, flow, grid) = args.checked()?;
    let depth = if args.bits == 16 {
        BitDepth::U16
    } else {
        BitDepth::U8
    };
    let dir = &args.output;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;

    let record = Record {
        tool_version: crate::VERSION,
        width,
        height,
        frames: args.frames,
        seed: args.seed,
        window: args.window,
        step: args.step,
        particles: &settings,
        flow: &flow,
    };
    let toml_text = toml::to_string(&record).map_err(|e| Error::Output {
        path: dir.join("synth.toml"),
        reason: e.to_string(),
    })?;
    write_text(&dir.join("synth.toml"), &toml_text)?;

    let ext = match args.exact_format {
        ExactFormat::Csv => "csv",
        ExactFormat::Nc => "nc",
    };
    let mut exact = exact_field(&flow, &grid);
    exact.provenance.settings = toml_text.clone();
    write_field(&dir.join(format!("exact.{ext}")), &exact)?;
    let pairs = args.frames.saturating_sub(1) as usize;
    if pairs > 1 {
        let mut cumulative = exact_cumulative_field(&flow, &grid, pairs);
        cumulative.provenance.settings = toml_text.clone();
        write_field(&dir.join(format!("exact_cumulative.{ext}")), &cumulative)?;
    }

    let series = render_series(
        width,
        height,
        &settings,
        &flow,
        args.seed,
        args.frames as usize,
    )?;
    let started = std::time::Instant::now();
    let mut written = 0;
    for (k, frame) in series.enumerate() {
        let path = frame_path(dir, k);
        let description = format!(
            "tecpiv {} synthetic frame {k}, seed {}: {flow:?}",
            crate::VERSION,
            args.seed
        );
        write_image_described(&path, &frame, depth, Some(&description))?;
        written += 1;
    }
    eprintln!(
        "tecpiv synth: {written} frame(s) of {width}×{height} ({} bit) and the exact field on {}×{} vectors in {} ({:.1} s)",
        args.bits,
        grid.nx,
        grid.ny,
        dir.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(ExitCode::Success)
}

/// `frame_0000.tif`, `frame_0001.tif`, …
pub fn frame_path(dir: &Path, k: usize) -> PathBuf {
    dir.join(format!("frame_{k:04}.tif"))
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    write_atomically(path, |w| {
        w.write_all(text.as_bytes()).map_err(|e| Error::io(path, e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::exit_code;
    use crate::image_io::read_image;
    use crate::output::read_field;
    use clap::Parser;

    #[derive(Parser)]
    struct Wrap {
        #[command(flatten)]
        args: SynthArgs,
    }

    fn parse(line: &[&str]) -> SynthArgs {
        Wrap::try_parse_from(std::iter::once("synth").chain(line.iter().copied()))
            .unwrap()
            .args
    }

    #[test]
    fn defaults_scale_the_paper_cases_to_the_image() {
        let a = parse(&["--size", "4000x4000"]);
        assert_eq!(
            a.flow(),
            Flow::Rankine {
                cx: 1999.5,
                cy: 1999.5,
                radius: 1024.0,
                max_displacement: 5.0
            }
        );
        let a = parse(&["--size", "4000x2000", "--flow", "shear"]);
        assert_eq!(
            a.flow(),
            Flow::ShearZone {
                centre: 1999.5,
                width: 2000.0,
                v_left: 0.0,
                v_right: 5.0,
                axis: Axis::X
            }
        );
        let a = parse(&["--flow", "uniform", "--u", "-0.3", "--v", "0.25"]);
        assert_eq!(a.flow(), Flow::Uniform { u: -0.3, v: 0.25 });
        let a = parse(&["--flow", "rotation", "--angle", "-2", "--centre", "10,-4.5"]);
        assert_eq!(
            a.flow(),
            Flow::SolidRotation {
                cx: 10.0,
                cy: -4.5,
                angle_rad: -(2.0f64.to_radians())
            }
        );
        assert_eq!(a.particle_settings(), ParticleSettings::default());
        let a = parse(&["--size", "256x128", "--flow", "fault", "--v-right", "3"]);
        assert_eq!(
            a.flow(),
            Flow::Fault {
                cx: 127.5,
                cy: 63.5,
                angle_rad: 0.0,
                width: 0.0,
                slip_left: 0.0,
                slip_right: 3.0
            }
        );
        assert!(Wrap::try_parse_from(["synth", "--bits", "12"]).is_err());
        assert!(Wrap::try_parse_from(["synth", "--size", "0x10"]).is_err());
    }

    #[test]
    fn writes_frames_that_round_trip_and_the_exact_field() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("run");
        let a = parse(&[
            "--flow",
            "shear",
            "--size",
            "96x64",
            "--frames",
            "3",
            "--bits",
            "16",
            "--noise",
            "3",
            "--seed",
            "5",
            "--window",
            "16",
            "--step",
            "8",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_eq!(exit_code(run(&a)), 0);
        let expected: Vec<_> = render_series(96, 64, &a.particle_settings(), &a.flow(), 5, 3)
            .unwrap()
            .collect();
        for (k, frame) in expected.iter().enumerate() {
            assert_eq!(
                &read_image(&frame_path(&out, k)).unwrap(),
                frame,
                "frame {k}"
            );
        }
        assert!(!frame_path(&out, 3).exists());
        let grid = Grid::new(&GridSpec::square(16, 8), 96, 64).unwrap();
        let field = read_field(&out.join("exact.csv")).unwrap();
        let truth = exact_field(&a.flow(), &grid);
        assert_eq!((field.grid.nx, field.grid.ny), (grid.nx, grid.ny));
        for k in 0..grid.len() {
            assert!(
                (field.u[k] - truth.u[k]).abs() < 1e-6 && (field.v[k] - truth.v[k]).abs() < 1e-6
            );
        }
        let cumulative = read_field(&out.join("exact_cumulative.csv")).unwrap();
        let truth = exact_cumulative_field(&a.flow(), &grid, 2);
        assert!((cumulative.v[20] - truth.v[20]).abs() < 1e-6);
        let record = std::fs::read_to_string(out.join("synth.toml")).unwrap();
        assert!(record.contains("type = \"shear_zone\"") && record.contains("noise = 3.0"));
    }

    #[test]
    fn bad_settings_fail_before_anything_is_written() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("none");
        let o = out.to_str().unwrap();
        for line in [
            vec!["--size", "20x20", "-o", o],
            vec!["--density", "0", "-o", o],
            vec!["--flow", "shear", "--zone-width", "-5", "-o", o],
            vec!["--flow", "fault", "--zone-width", "-1", "-o", o],
        ] {
            assert_eq!(exit_code(run(&parse(&line))), 2, "{line:?}");
            assert!(!out.exists(), "{line:?} left {}", out.display());
        }
    }
}
