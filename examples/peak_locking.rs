//! Peak locking of the sub-pixel fits, as BENCHMARKS.md reports it: one pass w = 32 s = 16
//! (`tecpiv piv`'s default offset where the estimate is large) on the validation report's
//! Rankine vortex or on uniform shifts, with 3 ± 0.5 px particles at 0.028 px⁻².
//!
//! `cargo run --release --example peak_locking -- rankine|uniform N FIT[,FIT…] [DIAMETER_SIGMA]`
//! (FIT: gauss3, gauss2d, smooth; N: the frame's side; DIAMETER_SIGMA: 0.5 px unless given).
//!
//! Rankine: the report's peak-locking statistic (worst bin of the fractional parts of the
//! measured u and v against the exact field's at the same vectors, in units of √(exact count)),
//! the bias b(t) per bin of the exact fractional part t, and that statistic's spread when the
//! error has no link with t: the grid of measured errors moved cyclically by 200 random
//! offsets (which keeps the correlation of neighbouring, overlapping windows) and added to the
//! exact field. Uniform: the mean error of u = 1 + t and v = −2 − t for ten values of t.

use tecpiv::accuracy::{compare, one_window_border};
use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::{self, CorrelationSettings, SubPixel};
use tecpiv::field::{Status, VectorField};
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::synth::{exact_field, try_render_pair, Flow, ParticleSettings};

const BINS: usize = 10;

fn bin(t: f64) -> usize {
    ((t.rem_euclid(1.0) * BINS as f64) as usize).min(BINS - 1)
}

/// Worst |measured − exact| bin count over √(exact count).
fn worst_sigma(measured: &[f64; BINS], exact: &[f64; BINS]) -> f64 {
    measured
        .iter()
        .zip(exact)
        .map(|(m, e)| (m - e).abs() / e.max(1.0).sqrt())
        .fold(0.0, f64::max)
}

/// The (u, v) error and exact displacement of each vector inside a window's border (None
/// where not valid), row by row, and the number of columns.
fn interior(field: &VectorField, flow: &Flow) -> (Vec<Option<[[f64; 2]; 2]>>, usize) {
    let exact = exact_field(flow, &field.grid);
    let g = &field.grid;
    let border = one_window_border(field);
    let mut out = vec![];
    for iy in border..g.ny - border {
        for ix in border..g.nx - border {
            let k = field.index(ix, iy);
            let (u, v) = (exact.u[k] as f64, exact.v[k] as f64);
            out.push(
                (field.status[k] == Status::Valid)
                    .then(|| [[field.u[k] as f64 - u, field.v[k] as f64 - v], [u, v]]),
            );
        }
    }
    (out, g.nx - 2 * border)
}

/// Histograms of the fractional parts of exact + error and of exact, the error read at the
/// vector `shift` places further on (cyclically).
fn histograms(vectors: &[Option<[[f64; 2]; 2]>], shift: usize) -> ([f64; BINS], [f64; BINS]) {
    let (mut m, mut x) = ([0.0; BINS], [0.0; BINS]);
    let n = vectors.len();
    for (k, v) in vectors.iter().enumerate() {
        let (Some([_, exact]), Some([error, _])) = (v, vectors[(k + shift) % n]) else {
            continue;
        };
        for c in 0..2 {
            m[bin(exact[c] + error[c])] += 1.0;
            x[bin(exact[c])] += 1.0;
        }
    }
    (m, x)
}

fn rankine(n: usize, fits: &[SubPixel], particles: &ParticleSettings) {
    let flow = Flow::rankine(
        (n as f64 / 2.0, n as f64 / 2.0),
        n as f64 * 1024.0 / 4000.0,
        5.0,
    );
    let (a, b) = try_render_pair(n, n, particles, &flow, 1).expect("render");
    let grid = Grid::new(&GridSpec::square(32, 16), a.width, a.height).expect("grid");
    for &subpixel in fits {
        let settings = CorrelationSettings {
            window_offset_where_large: true,
            subpixel,
            ..CorrelationSettings::default()
        };
        let field = correlate::run(&CpuEngine::new(), &a, &b, &grid, &settings).expect("piv");
        let e = compare(
            &field,
            &exact_field(&flow, &field.grid),
            one_window_border(&field),
        );
        let (vectors, nx) = interior(&field, &flow);
        let (m, x) = histograms(&vectors, 0);
        let mut bias = [(0.0, 0.0); BINS];
        for [error, exact] in vectors.iter().flatten() {
            for c in 0..2 {
                bias[bin(exact[c])].0 += error[c];
                bias[bin(exact[c])].1 += 1.0;
            }
        }
        // A cyclic shift of the row-major interior by a whole number of rows plus columns.
        let mut seed = 777u64;
        let mut null: Vec<f64> = (0..200)
            .map(|_| {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let shift = (seed >> 33) as usize % vectors.len();
                let (m, x) = histograms(&vectors, shift.max(nx + 1));
                worst_sigma(&m, &x)
            })
            .collect();
        null.sort_by(f64::total_cmp);
        println!(
            "rankine {n} {subpixel:?}: {} vectors, RMS {:.4} px, worst bin {:.2} σ; \
             no-link null median {:.2}, p95 {:.2}, p99 {:.2}, max {:.2} σ",
            e.count,
            e.rms,
            worst_sigma(&m, &x),
            null[100],
            null[190],
            null[198],
            null[199]
        );
        let b: Vec<String> = bias.iter().map(|(s, c)| format!("{:+.4}", s / c)).collect();
        println!("  b(t) px: {}", b.join(" "));
    }
}

fn uniform(n: usize, fits: &[SubPixel], particles: &ParticleSettings) {
    for &subpixel in fits {
        let (mut cells, mut worst_rms) = (vec![], 0.0f64);
        for i in 0..BINS {
            let t = (i as f64 + 0.5) / BINS as f64;
            let flow = Flow::Uniform {
                u: 1.0 + t,
                v: -2.0 - t,
            };
            let (a, b) = try_render_pair(n, n, particles, &flow, 10 + i as u64).expect("render");
            let grid = Grid::new(&GridSpec::square(32, 16), a.width, a.height).expect("grid");
            let settings = CorrelationSettings {
                subpixel,
                ..CorrelationSettings::default()
            };
            let field = correlate::run(&CpuEngine::new(), &a, &b, &grid, &settings).expect("piv");
            let e = compare(&field, &exact_field(&flow, &field.grid), 0);
            cells.push(format!("{:+.4}/{:+.4}", e.mean_u, e.mean_v));
            worst_rms = worst_rms.max(e.rms_u.max(e.rms_v));
        }
        println!(
            "uniform {n} {subpixel:?}, mean error u/v at t = 0.05 … 0.95: {}; RMS ≤ {worst_rms:.4} px",
            cells.join(" ")
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: peak_locking rankine|uniform N FIT[,FIT…] [DIAMETER_SIGMA]";
    let (Some(what), Some(n), Some(fits)) = (args.first(), args.get(1), args.get(2)) else {
        eprintln!("{usage}");
        std::process::exit(2);
    };
    let n: usize = n.parse().expect("N: a whole number");
    let fits: Vec<SubPixel> = fits
        .split(',')
        .map(|f| match f {
            "gauss3" => SubPixel::Gauss3,
            "gauss2d" => SubPixel::Gauss2d,
            "smooth" => SubPixel::Smooth,
            _ => panic!("'{f}': expected gauss3, gauss2d or smooth"),
        })
        .collect();
    let particles = ParticleSettings {
        density: 0.028,
        diameter_sigma: args
            .get(3)
            .map_or(0.5, |s| s.parse().expect("DIAMETER_SIGMA")),
        ..ParticleSettings::default()
    };
    match what.as_str() {
        "rankine" => rankine(n, &fits, &particles),
        "uniform" => uniform(n, &fits, &particles),
        _ => {
            eprintln!("{usage}");
            std::process::exit(2);
        }
    }
}
