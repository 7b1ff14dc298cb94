//! CPU correlation benchmark on the DESIGN §5 cases, side by side with OpenPIV and fluidimage.
//!
//! `cargo bench --bench correlation` renders the pairs once (8-bit TIFF under
//! `target/bench-data/`), then times each case in a fresh child process so that its peak memory
//! (VmHWM) is its own. When a Python with `openpiv` and/or `fluidimage` is given in
//! `TECPIV_PEERS_PYTHON`, `benches/peers.py` runs them on the same files in the same run and the
//! table shows the ratios.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;
use tecpiv::correlate::{cpu::CpuEngine, CorrelationSettings, Engine};
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::image_io::{read_image, write_image, BitDepth};
use tecpiv::synth::{render_pair, Axis, Flow, ParticleSettings};

struct Case {
    name: &'static str,
    size: usize,
    window: usize,
    step: usize,
    repeats: usize,
}

const CASES: &[Case] = &[
    Case {
        name: "shear4000_w128_s32",
        size: 4000,
        window: 128,
        step: 32,
        repeats: 3,
    },
    Case {
        name: "shear1024_w32_s16",
        size: 1024,
        window: 32,
        step: 16,
        repeats: 10,
    },
];

fn flow(size: usize) -> Flow {
    // DESIGN §5 shear zone, scaled: centred, a quarter of the image wide, V_l = 0, V_r = 5 px.
    Flow::ShearZone {
        centre: size as f64 / 2.0,
        width: size as f64 / 4.0,
        v_left: 0.0,
        v_right: 5.0,
        axis: Axis::default(),
    }
}

fn peak_rss_mb() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|kb| kb.parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn frames(dir: &Path, case: &Case) -> (PathBuf, PathBuf) {
    (
        dir.join(format!("{}_a.tif", case.name)),
        dir.join(format!("{}_b.tif", case.name)),
    )
}

/// Child: correlate one case `repeats` times; print one JSON line.
fn run_case(dir: &Path, case: &Case) {
    let (pa, pb) = frames(dir, case);
    let (a, b) = (read_image(&pa).unwrap(), read_image(&pb).unwrap());
    let grid = Grid::new(&GridSpec::square(case.window, case.step), a.width, a.height).unwrap();
    let engine = CpuEngine::new();
    let settings = CorrelationSettings::default();
    let mut times = Vec::new();
    for _ in 0..case.repeats {
        let t = Instant::now();
        let field = engine.correlate(&a, &b, &grid, &settings).unwrap();
        times.push(t.elapsed().as_secs_f64());
        assert_eq!(field.len(), grid.len());
    }
    times.sort_by(f64::total_cmp);
    let s = times[times.len() / 2];
    println!(
        "{{\"tool\": \"tecpiv-cpu\", \"case\": \"{}\", \"vectors\": {}, \"seconds\": {s:.4}, \"vectors_per_s\": {:.0}, \"peak_mb\": {:.0}, \"threads\": {}}}",
        case.name,
        grid.len(),
        grid.len() as f64 / s,
        peak_rss_mb(),
        rayon::current_num_threads()
    );
}

fn field(line: &str, key: &str) -> Option<f64> {
    let rest = line.split(&format!("\"{key}\": ")).nth(1)?;
    rest.split([',', '}']).next()?.trim().parse().ok()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/bench-data");
    if let Some(i) = args.iter().position(|a| a == "--case") {
        let case = CASES
            .iter()
            .find(|c| c.name == args[i + 1])
            .expect("known case");
        run_case(&dir, case);
        return;
    }
    std::fs::create_dir_all(&dir).unwrap();
    let peers_python = std::env::var("TECPIV_PEERS_PYTHON").ok();
    let exe = std::env::current_exe().unwrap();
    let mut rows: Vec<(String, String)> = Vec::new();
    for case in CASES {
        let (pa, pb) = frames(&dir, case);
        if !pa.exists() || !pb.exists() {
            let (a, b) = render_pair(
                case.size,
                case.size,
                &ParticleSettings::default(),
                &flow(case.size),
                2026,
            );
            write_image(&pa, &a, BitDepth::U8).unwrap();
            write_image(&pb, &b, BitDepth::U8).unwrap();
        }
        let out = Command::new(&exe)
            .args(["--case", case.name])
            .output()
            .unwrap();
        let line = String::from_utf8_lossy(&out.stdout).trim().to_string();
        println!("{line}");
        rows.push((case.name.to_string(), line));
        if let Some(py) = &peers_python {
            let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/peers.py");
            for tool in ["openpiv", "fluidimage"] {
                let out = Command::new(py)
                    .arg(&script)
                    .args([tool, pa.to_str().unwrap(), pb.to_str().unwrap()])
                    .args([
                        case.window.to_string(),
                        case.step.to_string(),
                        case.name.to_string(),
                    ])
                    .output()
                    .unwrap();
                let text = String::from_utf8_lossy(&out.stdout).trim().to_string();
                if text.is_empty() {
                    eprintln!(
                        "{tool} on {}: {}",
                        case.name,
                        String::from_utf8_lossy(&out.stderr)
                    );
                    continue;
                }
                println!("{text}");
                rows.push((case.name.to_string(), text));
            }
        }
    }
    println!("\n| case | tool | vectors | s/pair | vectors/s | peak MB | time / tecpiv |");
    println!("|---|---|---|---|---|---|---|");
    for case in CASES {
        let ours = rows
            .iter()
            .find(|(c, l)| c == case.name && l.contains("tecpiv-cpu"))
            .and_then(|(_, l)| field(l, "seconds"));
        for (_, line) in rows.iter().filter(|(c, _)| c == case.name) {
            let tool = line
                .split("\"tool\": \"")
                .nth(1)
                .and_then(|t| t.split('"').next())
                .unwrap_or("?");
            let s = field(line, "seconds").unwrap_or(f64::NAN);
            println!(
                "| {} | {tool} | {:.0} | {s:.3} | {:.0} | {:.0} | {:.1}× |",
                case.name,
                field(line, "vectors").unwrap_or(f64::NAN),
                field(line, "vectors_per_s").unwrap_or(f64::NAN),
                field(line, "peak_mb").unwrap_or(f64::NAN),
                ours.map_or(f64::NAN, |o| s / o)
            );
        }
    }
}
