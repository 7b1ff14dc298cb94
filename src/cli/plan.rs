//! `tecpiv plan`: the traffic model of a GPU run (`plan::traffic`) for a frame size, windows and
//! a device, as a table or JSON; nothing is correlated and no GPU is needed.

use super::parse;
use super::ExitCode;
use crate::correlate::multipass::{self, Pass, Predictors};
use crate::error::{require, Error, Result};
use crate::grid::{Grid, GridSpec};
use crate::kernels_cpu::correlate_fused;
use crate::plan::traffic::{self, Kernels, Stage};
use crate::plan::{ChunkPlan, DeviceLimits};
use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum KernelArg {
    /// The fused kernel where the windows and --workgroup-storage allow, as the engine picks.
    Auto,
    Fused,
    Unfused,
}

#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// Frame size, `N` or `WxH` (px).
    #[arg(long, value_name = "WxH", value_parser = parse::size)]
    pub size: (usize, usize),
    /// Window (px) of a single pass.
    #[arg(long, value_name = "PX", required_unless_present = "passes")]
    pub window: Option<usize>,
    /// Step (px) of the single pass or of the last pass [default: half the window].
    #[arg(long, value_name = "PX")]
    pub step: Option<usize>,
    /// Window sizes of a multi-pass run, e.g. `128,64,32`, scheduled as `tecpiv piv --passes`
    /// does (predicting passes without overlap); frame B deformed on the device before each
    /// refinement.
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub passes: Vec<usize>,
    /// Device memory bandwidth in bytes/s (3350e9: an H100 SXM's HBM3).
    #[arg(long, value_name = "B", default_value_t = 3350e9)]
    pub bandwidth: f64,
    /// Host-device bandwidth in bytes/s (25e9: PCIe 4.0 ×16 in practice).
    #[arg(long, value_name = "B", default_value_t = 25e9)]
    pub host_bandwidth: f64,
    /// Correlation kernels.
    #[arg(long, value_enum, default_value_t = KernelArg::Auto)]
    pub kernels: KernelArg,
    /// Workgroup memory of the device, bytes (NVIDIA: 49152).
    #[arg(long, value_name = "BYTES", default_value_t = 49152)]
    pub workgroup_storage: u32,
    /// Storage-binding limit of the device, bytes; sizes the chunks and decides whether a
    /// frame is deformed on the device.
    #[arg(long, value_name = "BYTES", default_value_t = 2 << 30)]
    pub binding_limit: u64,
    /// One JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// One stage with its bandwidth-bound times.
#[derive(Debug, Serialize)]
struct TimedStage {
    #[serde(flatten)]
    stage: Stage,
    seconds: f64,
    host_seconds: f64,
}

#[derive(Debug, Serialize)]
struct PassModel {
    window: usize,
    step: usize,
    vectors: usize,
    chunks: usize,
    kernels: Kernels,
    stages: Vec<TimedStage>,
    /// Device traffic of the correlation kernels per vector, and the bytes of its two windows.
    kernel_bytes_per_vector: f64,
    window_pair_bytes: u64,
}

#[derive(Debug, Serialize)]
struct Model {
    width: usize,
    height: usize,
    bandwidth: f64,
    host_bandwidth: f64,
    passes: Vec<PassModel>,
    /// Bandwidth-bound seconds per pair: device memory, and host-device transfers.
    seconds: f64,
    host_seconds: f64,
}

pub fn run(args: &PlanArgs) -> Result<ExitCode> {
    let model = model(args)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&model).map_err(|e| Error::Settings(e.to_string()))?
        );
    } else {
        print!("{}", table(&model));
    }
    Ok(ExitCode::Success)
}

fn check_positive(name: &str, v: f64) -> Result<()> {
    require(v.is_finite() && v > 0.0, || {
        format!("{name} {v}: must be a positive number of bytes/s")
    })
}

fn model(args: &PlanArgs) -> Result<Model> {
    check_positive("--bandwidth", args.bandwidth)?;
    check_positive("--host-bandwidth", args.host_bandwidth)?;
    let (width, height) = args.size;
    let limits = DeviceLimits {
        max_storage_buffer_binding_size: args.binding_limit,
        max_buffer_size: args.binding_limit,
        max_compute_workgroup_storage_size: args.workgroup_storage,
        ..DeviceLimits::webgpu_default()
    };
    let step_of = |w: usize| args.step.unwrap_or(w / 2).max(1);
    let passes = match (args.window, args.passes.as_slice()) {
        (_, [_, ..]) => {
            let items: Vec<_> = args.passes.iter().map(|&w| (w, None)).collect();
            multipass::schedule(&items, Predictors::Coarse, |w| Ok(step_of(w)))?
        }
        (Some(w), []) => vec![Pass {
            window: (w, w),
            step: (step_of(w), step_of(w)),
        }],
        (None, []) => return Err(Error::Settings("give --window or --passes".into())),
    };
    let mut out = Vec::new();
    for (i, pass) in passes.iter().enumerate() {
        let (w, s) = (pass.window.0, pass.step.0);
        let grid = Grid::new(&GridSpec::square(w, s), width, height)?;
        let plan = ChunkPlan::new(&grid, &limits, None)?;
        let fused_fits = correlate_fused::supports(w, w)
            && correlate_fused::workgroup_bytes(w, w) <= args.workgroup_storage as u64;
        let kernels = match args.kernels {
            KernelArg::Auto if fused_fits => Kernels::Fused,
            KernelArg::Auto | KernelArg::Unfused => Kernels::Unfused,
            KernelArg::Fused if correlate_fused::supports(w, w) => Kernels::Fused,
            KernelArg::Fused => {
                return Err(Error::Settings(format!(
                    "--kernels fused: {w} px windows exceed the fused kernel's {} values",
                    correlate_fused::MAX_PLANE_VALUES
                )))
            }
        };
        let mut stages = Vec::new();
        if i > 0 {
            let previous = Grid::new(
                &GridSpec::square(passes[i - 1].window.0, passes[i - 1].step.0),
                width,
                height,
            )?;
            stages.push(traffic::deformation(
                width,
                height,
                previous.len(),
                1,
                args.binding_limit,
            ));
        }
        let correlation = traffic::correlation(&grid, &plan, kernels, false);
        let kernel_bytes: u64 = correlation
            .iter()
            .filter(|s| s.name != "upload" && s.name != "read-back")
            .map(Stage::device_bytes)
            .sum();
        stages.extend(correlation);
        out.push(PassModel {
            window: w,
            step: s,
            vectors: grid.len(),
            chunks: plan.chunks.len(),
            kernels,
            kernel_bytes_per_vector: kernel_bytes as f64 / grid.len() as f64,
            window_pair_bytes: 2 * (w * w) as u64 * 4,
            stages: stages
                .into_iter()
                .map(|stage| TimedStage {
                    seconds: traffic::bound_seconds(&stage, args.bandwidth),
                    host_seconds: stage.host_bytes as f64 / args.host_bandwidth,
                    stage,
                })
                .collect(),
        });
    }
    let sum = |f: fn(&TimedStage) -> f64| out.iter().flat_map(|p| &p.stages).map(f).sum();
    Ok(Model {
        width,
        height,
        bandwidth: args.bandwidth,
        host_bandwidth: args.host_bandwidth,
        seconds: sum(|s| s.seconds),
        host_seconds: sum(|s| s.host_seconds),
        passes: out,
    })
}

fn table(m: &Model) -> String {
    let mb = |b: u64| b as f64 / 1e6;
    let mut t = format!(
        "{}×{} px, device memory at {:.0} GB/s, host at {:.0} GB/s\n",
        m.width,
        m.height,
        m.bandwidth / 1e9,
        m.host_bandwidth / 1e9
    );
    for (i, p) in m.passes.iter().enumerate() {
        t += &format!(
            "\npass {} of {}: w={} s={}, {} vectors in {} chunks, {} kernels\n",
            i + 1,
            m.passes.len(),
            p.window,
            p.step,
            p.vectors,
            p.chunks,
            serde_json::to_string(&p.kernels)
                .unwrap_or_default()
                .trim_matches('"')
        );
        t += &format!(
            "{:<16} {:>10} {:>11} {:>11} {:>9} {:>9} {:>10} {:>9}\n",
            "stage",
            "dispatches",
            "read MB",
            "written MB",
            "host MB",
            "GFLOP",
            "memory ms",
            "host ms"
        );
        for s in &p.stages {
            let st = &s.stage;
            t += &format!(
                "{:<16} {:>10} {:>11.2} {:>11.2} {:>9.2} {:>9.3} {:>10.3} {:>9.3}\n",
                st.name,
                st.dispatches,
                mb(st.read_bytes),
                mb(st.write_bytes),
                mb(st.host_bytes),
                st.flops / 1e9,
                s.seconds * 1e3,
                s.host_seconds * 1e3
            );
        }
        t += &format!(
            "correlation kernels: {:.0} B per vector in device memory; its two windows: {} B\n",
            p.kernel_bytes_per_vector, p.window_pair_bytes
        );
    }
    t += &format!(
        "\nper pair, bound by bandwidth: {:.3} ms in device memory, {:.3} ms host-device\n",
        m.seconds * 1e3,
        m.host_seconds * 1e3
    );
    t
}
