//! Peak memory of `tecpiv run` does not grow with the length of the series: the same
//! 4000×4000 8-bit frames as a 10-frame and a 300-frame project, one pass at w = 64, s = 64,
//! with the series and its cumulative fields at the end. Each run is a separate `tecpiv run`
//! process; its peak resident memory is what it reports itself (VmHWM, read from
//! /proc/self/status after the pairs and after the series), cross-checked by sampling
//! /proc/<pid>/status from here.
//!
//! The peak is reached when the reader decodes the next frame while both frames of the current
//! pair are held; whether a decode's transient buffers overlap that fully depends on the race
//! between reading and correlating, so a short series does not hit its worst case on every
//! run. The 10-frame series is therefore run several times (`TECPIV_BATCH_REPEATS`, default 5)
//! and its largest peak compared with the long series' peak.
//!
//! `cargo bench --bench batch_memory` (frames are synthesised once into
//! `target/bench-data/batch-4000/`, about 3 GB; `TECPIV_BATCH_FRAMES` changes the long
//! series' length).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use tecpiv::image_io::{write_image, BitDepth};
use tecpiv::synth::{render_series, Axis, Flow, ParticleSettings};

const SIZE: usize = 4000;

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-data/batch-4000")
}

fn frame_path(dir: &Path, i: usize) -> PathBuf {
    dir.join(format!("frames/frame_{i:04}.tif"))
}

/// DESIGN §5 shear zone, 2000 px wide, V_r = 5 px per pair; frames written once.
fn synthesise(dir: &Path, n: usize) {
    if (0..n).all(|i| frame_path(dir, i).is_file()) {
        return;
    }
    std::fs::create_dir_all(dir.join("frames")).unwrap();
    let flow = Flow::ShearZone {
        centre: SIZE as f64 / 2.0,
        width: 2000.0,
        v_left: 0.0,
        v_right: 5.0,
        axis: Axis::default(),
    };
    let settings = ParticleSettings {
        bits: 8,
        ..ParticleSettings::default()
    };
    let t = Instant::now();
    for (i, img) in render_series(SIZE, SIZE, &settings, &flow, 1, n)
        .unwrap()
        .enumerate()
    {
        write_image(&frame_path(dir, i), &img, BitDepth::U8).unwrap();
        if i % 25 == 0 {
            eprintln!(
                "synthesised frame {i}/{n} ({:.0} s)",
                t.elapsed().as_secs_f64()
            );
        }
    }
}

struct Measured {
    frames: usize,
    seconds: f64,
    after_pairs: f64,
    after_series: f64,
    sampled: f64,
}

fn reported(stderr: &str, what: &str) -> f64 {
    stderr
        .lines()
        .find(|l| l.contains(&format!("peak memory (VmHWM) after the {what}")))
        .and_then(|l| l.rsplit(": ").next())
        .and_then(|v| v.trim_end_matches(" MiB").parse().ok())
        .unwrap_or(f64::NAN)
}

fn run(dir: &Path, frames: usize) -> Measured {
    let name = format!("p{frames}");
    let out = dir.join(format!("results-{name}"));
    let _ = std::fs::remove_dir_all(&out);
    let list: Vec<String> = (0..frames)
        .map(|i| format!("\"frames/frame_{i:04}.tif\""))
        .collect();
    let project = dir.join(format!("{name}.toml"));
    std::fs::write(
        &project,
        format!(
            "dt = 1.0\n[images]\nlist = [{}]\n[piv]\nwindow = 64\nstep = 64\n\
             [output]\ndirectory = \"results-{name}\"\nseries = true\ncumulative = true\n",
            list.join(", ")
        ),
    )
    .unwrap();
    let t = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_tecpiv"))
        .args(["run", "--backend", "cpu"])
        .arg(&project)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let stderr_pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || std::io::read_to_string(stderr_pipe).unwrap());
    let mut sampled: f64 = 0.0;
    while child.try_wait().unwrap().is_none() {
        if let Some(m) = tecpiv::batch::peak_memory_mib_of(&pid.to_string()) {
            sampled = sampled.max(m);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let seconds = t.elapsed().as_secs_f64();
    let stderr = reader.join().unwrap();
    let status = child.wait().unwrap();
    assert!(status.success(), "{stderr}");
    let _ = std::fs::remove_dir_all(&out);
    Measured {
        frames,
        seconds,
        after_pairs: reported(&stderr, "pairs"),
        after_series: reported(&stderr, "series"),
        sampled,
    }
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        println!("batch_memory: bench");
        return;
    }
    let long: usize = std::env::var("TECPIV_BATCH_FRAMES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300);
    let dir = data_dir();
    synthesise(&dir, long);
    let repeats: usize = std::env::var("TECPIV_BATCH_REPEATS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(5);
    let mut results: Vec<Measured> = (0..repeats.max(1)).map(|_| run(&dir, 10)).collect();
    results.push(run(&dir, long));
    println!("| frames | pairs | s | pairs/s | peak MiB after pairs | after series | sampled |");
    println!("|---|---|---|---|---|---|---|");
    for m in &results {
        println!(
            "| {} | {} | {:.1} | {:.2} | {:.0} | {:.0} | {:.0} |",
            m.frames,
            m.frames - 1,
            m.seconds,
            (m.frames - 1) as f64 / m.seconds,
            m.after_pairs,
            m.after_series,
            m.sampled
        );
    }
    let peak = |m: &Measured| m.after_series.max(m.after_pairs).max(m.sampled);
    let (short, long) = results.split_at(results.len() - 1);
    let short_max = short.iter().map(peak).fold(0.0, f64::max);
    let short_min = short.iter().map(peak).fold(f64::INFINITY, f64::min);
    let long_peak = peak(&long[0]);
    println!(
        "peak memory: {}-frame {long_peak:.0} MiB; 10-frame {short_max:.0} MiB (largest of {}, \
         smallest {short_min:.0}); ratio {:.3} (target ≤ 1.10)",
        long[0].frames,
        short.len(),
        long_peak / short_max
    );
}
