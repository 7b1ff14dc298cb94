//! Figure of a 50-Mpixel view: an 8688×5792 synthetic particle image (a full-frame DSLR)
//! under 47,704 vectors (w = 128, s = 32) of a Rankine vortex with their derivatives, drawn
//! 2000 px wide with exy in colour and arrows, written as PNG.
//!
//! Prints the time of each figure (best and median of several) and the process's peak
//! resident memory (VmHWM) before and after, in one run. Target: ≤ 3 s and ≤ 1 GB.
//!
//! `cargo bench --bench render [-- --width 2000 --runs 5]`

use std::time::Instant;
use tecpiv::derivatives;
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::render::{render, render_to_png, RenderSettings};
use tecpiv::synth::{exact_field, render_series, Flow, ParticleSettings};

const WIDTH: usize = 8688;
const HEIGHT: usize = 5792;

/// A `/proc/self/status` value in MiB (Linux), or NaN elsewhere.
fn status_mib(key: &str) -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(key))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn arg(args: &[String], name: &str, default: usize) -> usize {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let width = arg(&args, "--width", 2000);
    let runs = arg(&args, "--runs", 5).max(1);

    let flow = Flow::rankine((WIDTH as f64 / 2.0, HEIGHT as f64 / 2.0), 1024.0, 5.0);
    let t = Instant::now();
    let image = render_series(WIDTH, HEIGHT, &ParticleSettings::default(), &flow, 1, 1)
        .expect("valid synthetic settings")
        .next()
        .expect("one frame");
    let grid = Grid::new(&GridSpec::square(128, 32), WIDTH, HEIGHT).expect("grid fits");
    let mut field = exact_field(&flow, &grid);
    derivatives::compute(&mut field, None, None).expect("derivatives");
    println!(
        "setup: {WIDTH}×{HEIGHT} image ({:.1} Mpixel), {} vectors ({}×{}), {:.1} s",
        (WIDTH * HEIGHT) as f64 / 1e6,
        field.len(),
        grid.nx,
        grid.ny,
        t.elapsed().as_secs_f64()
    );
    let setup_peak = status_mib("VmHWM:");
    // Restart the peak count from the current resident set (Linux: clear_refs 5), so the
    // figure's own peak is seen apart from the synthesis of the image.
    let reset = std::fs::write("/proc/self/clear_refs", "5").is_ok();
    let before = status_mib("VmRSS:");
    println!(
        "peak RSS of the setup {setup_peak:.0} MiB; resident before rendering {before:.0} MiB (image alone {:.0} MiB)",
        (WIDTH * HEIGHT * 4) as f64 / 1048576.0
    );

    let dir = tempfile::tempdir().expect("temporary directory");
    let out = dir.path().join("figure.png");
    let settings = RenderSettings {
        show: "exy".into(),
        width,
        ..RenderSettings::default()
    };
    let mut in_memory = Vec::new();
    for _ in 0..runs {
        let t = Instant::now();
        let fig = render(&field, Some(&image), &settings).expect("figure");
        in_memory.push(t.elapsed().as_secs_f64());
        drop(fig);
    }
    in_memory.sort_by(f64::total_cmp);
    let mut times = Vec::new();
    for _ in 0..runs {
        let t = Instant::now();
        let fig = render_to_png(&field, Some(&image), &settings, &out).expect("figure");
        times.push(t.elapsed().as_secs_f64());
        if times.len() == 1 {
            let plan = fig.vectors.expect("arrows");
            println!(
                "figure: {}×{} px, plot {}×{}, arrows every {}×{} vectors, PNG {:.1} MiB",
                fig.canvas.width(),
                fig.canvas.height(),
                fig.plot.w,
                fig.plot.h,
                plan.stride.0,
                plan.stride.1,
                std::fs::metadata(&out).map_or(0.0, |m| m.len() as f64 / 1048576.0)
            );
        }
    }
    times.sort_by(f64::total_cmp);
    let after = status_mib("VmHWM:");
    println!(
        "render {WIDTH}×{HEIGHT} + {} vectors at {width} px wide ({} threads): in memory best {:.3} s, median {:.3} s; with PNG written best {:.3} s, median {:.3} s ({runs} runs each)",
        field.len(),
        rayon::current_num_threads(),
        in_memory[0],
        in_memory[in_memory.len() / 2],
        times[0],
        times[times.len() / 2],
    );
    let peak = if reset { after } else { after.max(setup_peak) };
    println!(
        "peak RSS (VmHWM) while rendering: {peak:.0} MiB (+{:.0} MiB over the inputs held){}",
        peak - before,
        if reset {
            ""
        } else {
            " (could not reset the peak: includes the setup)"
        }
    );
    let ok = times[times.len() / 2] <= 3.0 && peak <= 1024.0 && setup_peak <= 1024.0;
    println!(
        "target ≤ 3 s and ≤ 1 GiB: {}",
        if ok { "met" } else { "NOT met" }
    );
}
