//! Cross-backend benchmark of whole pairs: the DESIGN.md §5 cases on the CPU engine and on every
//! GPU adapter present, side by side in one run (the machines are shared and noisy, so compare
//! ratios from the same run).
//!
//! `cargo bench --bench gpu -- [--quick] [--case NAME] [--repeat N] [--software]`
//!
//! `--quick` runs only a 1024² pair; software adapters (lavapipe) run only cases of at most a
//! few hundred 128² windows unless `--software` is given, since they need ~20 ms per window.

use std::time::Instant;
use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::{CorrelationSettings, Engine};
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::image::Image;
use tecpiv::synth::{render_pair, Axis, Flow, ParticleSettings};

struct Case {
    name: &'static str,
    width: usize,
    height: usize,
    density: f64,
    flow: Flow,
    window: usize,
    step: usize,
}

fn cases() -> Vec<Case> {
    let shear = |centre: f64, width: f64| Flow::ShearZone {
        centre,
        width,
        v_left: 0.0,
        v_right: 5.0,
        axis: Axis::X,
    };
    vec![
        Case {
            name: "quick-1024-w64",
            width: 1024,
            height: 1024,
            density: 0.028,
            flow: Flow::rankine((512.0, 512.0), 256.0, 5.0),
            window: 64,
            step: 32,
        },
        Case {
            name: "rankine-4000-w128",
            width: 4000,
            height: 4000,
            density: 0.028,
            flow: Flow::rankine((2000.0, 2000.0), 1024.0, 5.0),
            window: 128,
            step: 32,
        },
        Case {
            name: "shear-4000-w64",
            width: 4000,
            height: 4000,
            density: 0.028,
            flow: shear(2000.0, 500.0),
            window: 64,
            step: 32,
        },
        Case {
            name: "large-8000-w128",
            width: 8000,
            height: 8000,
            density: 0.28,
            flow: shear(4000.0, 2000.0),
            window: 128,
            step: 32,
        },
        Case {
            name: "dslr-8688x5792-w128",
            width: 8688,
            height: 5792,
            density: 0.028,
            flow: shear(4344.0, 2000.0),
            window: 128,
            step: 32,
        },
    ]
}

/// Peak resident memory of this process so far, in MiB (Linux; 0 elsewhere).
fn peak_rss_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<f64>().ok())
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// Device memory a GPU plan allocates for a grid (`None` for the CPU).
type DeviceBytes = Box<dyn Fn(&Grid) -> Option<u64>>;

struct Backend {
    label: String,
    engine: Box<dyn Engine>,
    software: bool,
    /// Device memory the plan allocates for a grid (GPU only).
    device_bytes: DeviceBytes,
}

fn backends() -> Vec<Backend> {
    let mut out = vec![Backend {
        label: "cpu".into(),
        engine: Box::new(CpuEngine::new()),
        software: false,
        device_bytes: Box::new(|_| None),
    }];
    #[cfg(feature = "gpu")]
    for adapter in tecpiv::gpu::list_adapters() {
        let request = tecpiv::gpu::AdapterRequest::named(adapter.name.clone());
        match tecpiv::gpu::GpuEngine::new(&request) {
            Ok(engine) => {
                let engine = std::sync::Arc::new(engine);
                let planner = engine.clone();
                out.push(Backend {
                    label: format!("gpu: {}", adapter.name),
                    engine: Box::new(Shared(engine)),
                    software: !adapter.is_hardware(),
                    device_bytes: Box::new(move |g| planner.plan(g).ok().map(|p| p.device_bytes())),
                });
            }
            Err(e) => eprintln!("skipping adapter {adapter}: {e}"),
        }
    }
    out
}

/// An `Arc`ed engine is an engine.
#[cfg(feature = "gpu")]
struct Shared(std::sync::Arc<tecpiv::gpu::GpuEngine>);

#[cfg(feature = "gpu")]
impl Engine for Shared {
    fn info(&self) -> tecpiv::correlate::EngineInfo {
        self.0.info()
    }

    fn correlate_checked(
        &self,
        job: &tecpiv::correlate::Job<'_>,
    ) -> tecpiv::Result<tecpiv::field::VectorField> {
        self.0.correlate_checked(job)
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let flag = |f: &str| args.iter().any(|a| a == f);
    let value = |f: &str| {
        args.iter()
            .position(|a| a == f)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let repeat: usize = value("--repeat")
        .and_then(|v| v.parse().ok())
        .unwrap_or(3)
        .max(1);
    let only = value("--case");
    let software_all = flag("--software");
    let selected: Vec<Case> = cases()
        .into_iter()
        .filter(|c| match &only {
            Some(name) => c.name.contains(name.as_str()),
            None => !flag("--quick") || c.name.starts_with("quick"),
        })
        .collect();

    let backends = backends();
    for b in &backends {
        let info = b.engine.info();
        println!("backend {}: {} ({})", b.label, info.engine, info.adapter);
    }
    println!(
        "{:<22} {:<44} {:>8} {:>10} {:>12} {:>8} {:>10} {:>10}",
        "case", "backend", "vectors", "s/pair", "vectors/s", "vs cpu", "device MiB", "host MiB"
    );
    let settings = CorrelationSettings::default();
    for case in &selected {
        let particles = ParticleSettings {
            density: case.density,
            ..ParticleSettings::default()
        };
        let t = Instant::now();
        let (a, b) = render_pair(case.width, case.height, &particles, &case.flow, 1);
        eprintln!(
            "{}: rendered in {:.1} s",
            case.name,
            t.elapsed().as_secs_f64()
        );
        let grid = Grid::new(&GridSpec::square(case.window, case.step), a.width, a.height)
            .expect("benchmark grid");
        let work = grid.len() * case.window * case.window;
        let mut cpu_seconds = None;
        for backend in &backends {
            if backend.software && !software_all && work > 400 * 128 * 128 {
                println!(
                    "{:<22} {:<44} {:>8} skipped (software adapter; --software runs it)",
                    case.name,
                    backend.label,
                    grid.len()
                );
                continue;
            }
            let seconds = time_pair(backend.engine.as_ref(), (&a, &b), &grid, &settings, repeat);
            let Some(s) = seconds else { continue };
            if backend.label == "cpu" {
                cpu_seconds = Some(s);
            }
            let ratio = cpu_seconds.map_or("-".to_string(), |c| format!("{:.1}×", c / s));
            let device = (backend.device_bytes)(&grid).map_or("-".to_string(), |b| {
                format!("{:.0}", b as f64 / (1 << 20) as f64)
            });
            println!(
                "{:<22} {:<44} {:>8} {:>10.3} {:>12.0} {:>8} {:>10} {:>10.0}",
                case.name,
                backend.label,
                grid.len(),
                s,
                grid.len() as f64 / s,
                ratio,
                device,
                peak_rss_mib()
            );
        }
    }
}

/// Best of `repeat` timed runs after one warm-up; `None` (with a message) when the engine fails.
fn time_pair(
    engine: &dyn Engine,
    pair: (&Image, &Image),
    grid: &Grid,
    settings: &CorrelationSettings,
    repeat: usize,
) -> Option<f64> {
    if let Err(e) = engine.correlate(pair.0, pair.1, grid, settings) {
        eprintln!("{}: {e}", engine.info().adapter);
        return None;
    }
    let mut best = f64::INFINITY;
    for _ in 0..repeat {
        let t = Instant::now();
        let field = engine.correlate(pair.0, pair.1, grid, settings).ok()?;
        best = best.min(t.elapsed().as_secs_f64());
        std::hint::black_box(field);
    }
    Some(best)
}
