//! Peak locking of the sub-pixel fits, as BENCHMARKS.md reports it: one pass w = 32 s = 16
//! (`tecpiv piv`'s default offset where the estimate is large) on the validation report's
//! Rankine vortex or on uniform shifts, with 3 ± 0.5 px particles at 0.028 px⁻².
//!
//! `cargo run --release --example peak_locking -- rankine|uniform N FIT[,FIT…] [DIAMETER_SIGMA]`
//! (FIT: gauss3, gauss2d, smooth; N: the frame's side; DIAMETER_SIGMA: 0.5 px unless given).
//!
//! Rankine: the report's peak-locking statistic (worst bin of the fractional parts of the
//! measured u and v against the exact field's at the same vectors, in units of √(exact count)),
//! the bias b(t) per bin of the exact fractional part t, and a null with no link between the
//! error and t: the errors of the valid components, in row order, moved cyclically by 200
//! offsets (neighbours stay neighbours, so the correlation of overlapping windows is kept) and
//! added to the exact displacements; the worst bin is also given against that null's mean and
//! spread per bin. Uniform: the mean error of u = 1 + t and v = −2 − t for ten values of t.

use tecpiv::accuracy::{compare, one_window_border};
use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::{self, CorrelationSettings, SubPixel};
use tecpiv::field::{Status, VectorField};
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::synth::{exact_field, try_render_pair, Flow, ParticleSettings};

const BINS: usize = 10;
/// Shifts of the error list in the null.
const NULL_DRAWS: usize = 200;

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

/// Per component (u and v in turn) of the valid vectors inside a window's border, row by
/// row: the exact displacement and the error.
fn interior(field: &VectorField, flow: &Flow) -> Vec<(f64, f64)> {
    let exact = exact_field(flow, &field.grid);
    let g = &field.grid;
    let border = one_window_border(field);
    let mut out = vec![];
    for iy in border..g.ny - border {
        for ix in border..g.nx - border {
            let k = field.index(ix, iy);
            if field.status[k] == Status::Valid {
                for (got, want) in [(field.u[k], exact.u[k]), (field.v[k], exact.v[k])] {
                    out.push((want as f64, got as f64 - want as f64));
                }
            }
        }
    }
    out
}

/// Histogram of the fractional parts of exact + error, the error read `shift` components
/// further on (cyclically).
fn histogram(c: &[(f64, f64)], shift: usize) -> [f64; BINS] {
    let mut h = [0.0; BINS];
    for (i, (exact, _)) in c.iter().enumerate() {
        h[bin(exact + c[(i + shift) % c.len()].1)] += 1.0;
    }
    h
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
        let c = interior(&field, &flow);
        let m = histogram(&c, 0);
        let mut x = [0.0; BINS];
        let mut bias = [(0.0, 0.0); BINS];
        for &(exact, error) in &c {
            x[bin(exact)] += 1.0;
            bias[bin(exact)].0 += error;
            bias[bin(exact)].1 += 1.0;
        }
        // The null: even shifts (u stays with u) spread over the list; neighbours stay
        // neighbours, so the correlation of overlapping windows is kept.
        let draws: Vec<[f64; BINS]> = (1..=NULL_DRAWS)
            .map(|j| histogram(&c, 2 * (j * (c.len() / 2) / (NULL_DRAWS + 1)).max(1)))
            .collect();
        let mut null_worst: Vec<f64> = draws.iter().map(|d| worst_sigma(d, &x)).collect();
        null_worst.sort_by(f64::total_cmp);
        let mut against_null: f64 = 0.0;
        let (mut offsets, mut spreads) = (vec![], vec![]);
        for b in 0..BINS {
            let mean = draws.iter().map(|d| d[b]).sum::<f64>() / NULL_DRAWS as f64;
            let sd = (draws.iter().map(|d| (d[b] - mean).powi(2)).sum::<f64>() / NULL_DRAWS as f64)
                .sqrt();
            against_null = against_null.max((m[b] - mean).abs() / sd.max(1.0));
            offsets.push(format!("{:+.2}", (mean - x[b]) / x[b].sqrt()));
            spreads.push(format!("{:.2}", sd / x[b].sqrt()));
        }
        let pick = |q: f64| null_worst[((NULL_DRAWS - 1) as f64 * q) as usize];
        println!(
            "rankine {n} {subpixel:?}: {} vectors, RMS {:.4} px, worst bin {:.2} σ (√N), \
             {against_null:.2} σ against the null; the null's own worst bin (√N): median {:.2}, \
             p95 {:.2}, p99 {:.2}, max {:.2}",
            e.count,
            e.rms,
            worst_sigma(&m, &x),
            pick(0.5),
            pick(0.95),
            pick(0.99),
            pick(1.0)
        );
        println!(
            "  null mean − exact count per bin (√N): {}",
            offsets.join(" ")
        );
        println!("  null spread per bin (√N): {}", spreads.join(" "));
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
