//! The temporal background's first pass over 300 16-bit frames of 1600×1250 (2 Mpixel): min,
//! mean and median, the median also under a 1024-MiB limit (an even subsample), and the reuse
//! of a saved one. Each case runs in a process of its own (this binary started again), so that
//! its peak resident memory (VmHWM) is its own. Also prints the memory bound of each mode for
//! 50-Mpixel frames (8192×6144) at the default limit.
//!
//! `cargo bench --bench temporal` (frames are written once into
//! `target/bench-data/temporal-2mp/`, about 1.2 GB).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;
use tecpiv::batch::background::{frames_within, memory_bytes, prepare, Origin, DEFAULT_MEMORY_MIB};
use tecpiv::batch::peak_memory_mib;
use tecpiv::enhance::TemporalMode;
use tecpiv::image_io::{write_image, BitDepth};
use tecpiv::project::Project;

#[path = "common/texture.rs"]
mod texture;

const FRAMES: usize = 300;
const W: usize = 1600;
const H: usize = 1250;

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-data/temporal-2mp")
}

/// Frame i is the texture seen through a window moved by i px: every pixel changes.
fn synthesise(dir: &Path) {
    let frames = dir.join("frames");
    let path = |i: usize| frames.join(format!("f{i:04}.tif"));
    if (0..FRAMES).all(|i| path(i).is_file()) {
        return;
    }
    std::fs::create_dir_all(&frames).unwrap();
    let wide = texture::synthetic(W + FRAMES, H);
    for i in 0..FRAMES {
        let data = (0..W * H)
            .map(|k| wide.data[(k / W) * wide.width + k % W + i])
            .collect();
        let img = tecpiv::image::Image::from_vec(W, H, data).unwrap();
        write_image(&path(i), &img, BitDepth::U16).unwrap();
    }
}

/// One case in this process: a project of `enhance` lines, its first pass timed.
fn one(dir: &Path, name: &str, enhance: &str) {
    let project = dir.join(format!("{name}.toml"));
    std::fs::write(
        &project,
        format!(
            "[images]\nglob = \"frames/*.tif\"\n[enhance]\n{enhance}\n[piv]\nwindow = 64\n\
             [output]\ndirectory = \"out_{name}\"\n"
        ),
    )
    .unwrap();
    let project = Project::load(&project).unwrap();
    std::fs::create_dir_all(&project.output.directory).unwrap();
    let start = Instant::now();
    let (_, report) = prepare(&project, 0, None).unwrap().unwrap();
    let s = start.elapsed().as_secs_f64();
    let how = match report.origin {
        Origin::Reused => "reused",
        _ => "computed",
    };
    println!(
        "{name:<16} {how:<8} {:>3} frames {s:>7.2} s {:>7.1} ms/frame  peak {:>6.0} MiB",
        report.frames.len(),
        1e3 * s / FRAMES as f64,
        peak_memory_mib().unwrap_or(f64::NAN)
    );
}

fn main() {
    let dir = data_dir();
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--one") {
        one(&dir, &args[i + 1], &args[i + 2]);
        return;
    }
    synthesise(&dir);
    println!(
        "{FRAMES} frames of {W}×{H} ({:.1} Mpixel, 16-bit TIFF), {} threads",
        (W * H) as f64 / 1e6,
        rayon::current_num_threads()
    );
    // The second median finds the first one's saved background.
    let cases = [
        ("min", "temporal_background = \"min\""),
        ("mean", "temporal_background = \"mean\""),
        ("median", "temporal_background = \"median\""),
        ("median", "temporal_background = \"median\""),
        (
            "median_1024MiB",
            "temporal_background = \"median\"\ntemporal_memory_mib = 1024",
        ),
    ];
    for (name, _) in cases {
        let _ = std::fs::remove_dir_all(dir.join(format!("out_{name}")));
    }
    for (name, enhance) in cases {
        let status = Command::new(std::env::current_exe().unwrap())
            .args(["--one", name, enhance])
            .status()
            .unwrap();
        assert!(status.success());
    }
    let mib = |b: u64| b as f64 / (1u64 << 20) as f64;
    let (w, h) = (8192, 6144);
    let limit = DEFAULT_MEMORY_MIB << 20;
    let median = frames_within(TemporalMode::Median, FRAMES, (w, h), limit).unwrap();
    println!(
        "bound for {w}×{h} (50 Mpixel): min {:.0} MiB, mean {:.0} MiB, median {:.0} MiB \
         ({median} of {FRAMES} frames within the default {DEFAULT_MEMORY_MIB} MiB; all {FRAMES} \
         would need {:.0} MiB)",
        mib(memory_bytes(TemporalMode::Min, w * h, 0)),
        mib(memory_bytes(TemporalMode::Mean, w * h, 0)),
        mib(memory_bytes(TemporalMode::Median, w * h, median)),
        mib(memory_bytes(TemporalMode::Median, w * h, FRAMES)),
    );
}
