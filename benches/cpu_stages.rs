//! Where the CPU engine's time goes: the stages of `correlate::cpu` (window extraction, forward
//! FFT, cross spectrum, inverse FFT, peak fit) timed one by one on one thread, for each window
//! size, on a DESIGN §5 shear-zone pair (2048², step a quarter of the window), next to the
//! whole engine on all threads. Square planes, transformed in place as the engine does.
//! `cargo bench --bench cpu_stages`.

use std::time::Instant;
use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::fft2d::Fft2dPlan;
use tecpiv::correlate::params::{extract_params_for, peak_params, plane_size};
use tecpiv::correlate::{CorrelationSettings, Engine};
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::kernels_cpu::cross_spectrum::{self, SpectrumParams};
use tecpiv::kernels_cpu::extract_windows::{self, WindowStats};
use tecpiv::kernels_cpu::peak_fit;
use tecpiv::kernels_cpu::Complex32;
use tecpiv::synth::{render_pair, Axis, Flow, ParticleSettings};

const STAGES: [&str; 5] = [
    "extract",
    "forward FFT",
    "cross spectrum",
    "inverse FFT",
    "peak fit",
];

fn main() {
    let size = 2048;
    let flow = Flow::ShearZone {
        centre: size as f64 / 2.0,
        width: size as f64 / 4.0,
        v_left: 0.0,
        v_right: 5.0,
        axis: Axis::default(),
    };
    let (a, b) = render_pair(size, size, &ParticleSettings::default(), &flow, 7);
    let settings = CorrelationSettings::default();
    println!(
        "shear {size}², stages on one thread (µs per window), engine on {} threads",
        rayon::current_num_threads()
    );
    println!(
        "| window | step | windows | {} | sum | engine µs/window (all threads) |",
        STAGES.join(" | ")
    );
    println!("|---|---|---|{}---|---|", "---|".repeat(STAGES.len()));
    for window in [32usize, 64, 128, 256] {
        let step = window / 4;
        let grid = Grid::new(&GridSpec::square(window, step), size, size).unwrap();
        let n = grid.len();
        let (px, py) = plane_size(&grid, &settings);
        let plan = Fft2dPlan::new(px, py);
        let ep = extract_params_for(&grid, &settings, 0, n, 0);
        let pp = peak_params(&grid, &settings, n);
        let m = px * py;
        let zero = Complex32::new(0.0, 0.0);
        let mut spectra = vec![zero; 2 * m];
        let mut packed = vec![zero; m];
        let mut scratch = vec![zero; plan.scratch_len()];
        let mut t = [0.0f64; 5];
        let mut lap = |k: usize, start: &mut Instant| {
            let now = Instant::now();
            t[k] += (now - *start).as_secs_f64();
            *start = now;
        };
        let mut checksum = 0.0f64;
        for pair in 0..n / 2 {
            let mut stats = [WindowStats::default(); 2];
            for (j, st) in stats.iter_mut().enumerate() {
                let mut clock = Instant::now();
                let spectrum = &mut spectra[j * m..(j + 1) * m];
                *st = extract_windows::extract_window(
                    &ep,
                    &a.data,
                    &b.data,
                    2 * pair + j,
                    [0, 0],
                    spectrum,
                );
                lap(0, &mut clock);
                plan.forward_in_place(spectrum, &mut scratch);
                lap(1, &mut clock);
            }
            let mut clock = Instant::now();
            let sp = SpectrumParams {
                nx: py as u32,
                ny: px as u32,
                n_windows: 2,
                _pad: 0,
            };
            let (s0, s1) = spectra.split_at(m);
            cross_spectrum::pack_pair(&sp, s0, Some(&s1[..m]), &mut packed);
            lap(2, &mut clock);
            plan.inverse_in_place(&mut packed, &mut scratch);
            lap(3, &mut clock);
            for (j, st) in stats.iter().enumerate() {
                checksum += f64::from(peak_fit::fit_window(&pp, &packed, st, j).dx);
            }
            lap(4, &mut clock);
        }
        let windows = (n / 2 * 2) as f64;
        let per: Vec<f64> = t.iter().map(|s| s / windows * 1e6).collect();
        let engine = CpuEngine::new();
        engine.correlate(&a, &b, &grid, &settings).unwrap();
        let start = Instant::now();
        let field = engine.correlate(&a, &b, &grid, &settings).unwrap();
        let whole = start.elapsed().as_secs_f64() / field.len() as f64 * 1e6;
        println!(
            "| {window} | {step} | {n} | {} | {:.1} | {whole:.1} |",
            per.iter()
                .map(|v| format!("{v:.1}"))
                .collect::<Vec<_>>()
                .join(" | "),
            per.iter().sum::<f64>()
        );
        std::hint::black_box(checksum);
    }
}
