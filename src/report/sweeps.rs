//! Error against window size, overlap and particle density (paper §4) on the Rankine vortex,
//! and the multi-pass against overlap.

use super::doc::{num, Bound, Section, Table};
use super::measure::{error, multi, pair, rankine, single, timed};
use super::plot::{Curve, Plot};
use super::Context;
use crate::accuracy::ErrorStats;
use crate::error::Result;
use crate::field::VectorField;
use crate::grid::GridSpec;

fn size(ctx: &Context) -> usize {
    ctx.pick(4000, 1024)
}

/// Runs `run` on the CPU pool: the field's error against the vortex and the seconds.
fn measure(
    ctx: &Context,
    n: usize,
    run: impl FnOnce() -> Result<VectorField> + Send,
) -> Result<(ErrorStats, f64)> {
    let (field, secs) = ctx.cpu.install(|_| timed(run));
    Ok((error(&field?, &rankine(n)), secs))
}

fn intro(n: usize, what: &str) -> String {
    format!(
        "The Rankine vortex scaled to {n}×{n} px (radius {:.0} px, 5 px at the radius), \
         particles 3 ± 0.5 px; {what} RMS error against the exact vortex at each run's own \
         vectors, a window's border excluded.",
        n as f64 * 1024.0 / 4000.0
    )
}

pub fn window_section(ctx: &Context) -> Result<Section> {
    let n = size(ctx);
    let windows: Vec<usize> = ctx.pick(vec![16, 24, 32, 48, 64, 96, 128], vec![16, 32, 64]);
    let (a, b) = pair(n, n, 0.028, &rankine(n), 2)?;
    let mut s = Section::new(
        "Error against window size",
        intro(n, "single passes at 50 % overlap and the default multi-pass ending at the same window (passes halving from 128 px);"),
    );
    let mut t = Table::columns("window (px) | single pass RMS (px) | invalid | multi-pass RMS (px) | single (s) | multi (s)");
    let (mut one, mut many) = (Vec::new(), Vec::new());
    let engine = ctx.cpu.engine();
    for &w in &windows {
        let step = GridSpec::step_from_overlap(w, 50.0)?;
        let (e1, t1) = measure(ctx, n, || single(engine, (&a, &b), w, step))?;
        let passes: Vec<usize> =
            std::iter::successors(Some(128), |p| (p / 2 >= w).then_some(p / 2))
                .filter(|&p| p >= w)
                .collect();
        let (e2, t2) = measure(ctx, n, || multi(engine, (&a, &b), &passes, 50.0))?;
        t.row(vec![
            w.to_string(),
            num(e1.rms),
            e1.invalid.to_string(),
            num(e2.rms),
            format!("{t1:.2}"),
            format!("{t2:.2}"),
        ]);
        one.push(e1.rms);
        many.push(e2.rms);
        s.check(
            &format!("window/{w}_multipass_rms"),
            e2.rms,
            Bound::Below(0.05),
        );
    }
    s.tables.push(t);
    let x: Vec<f64> = windows.iter().map(|&w| w as f64).collect();
    let title = format!("Rankine {n}²: error against window size");
    let mut fig = Plot::new(&title, x, "final window (px)");
    fig.panel("RMS error (px)");
    fig.add(Curve::solid("single pass, 50 %", one));
    fig.add(Curve::solid("multi-pass, 50 %", many));
    ctx.draw(&mut s, "error_vs_window", &fig)?;
    s.paper = Some("w = 128 with 75 % overlap recommended; w = 64 the lower limit at 0.028 px⁻² (single pass).".into());
    Ok(s)
}

pub fn overlap_section(ctx: &Context) -> Result<Section> {
    let n = size(ctx);
    let overlaps = [0.0, 25.0, 50.0, 75.0];
    let (a, b) = pair(n, n, 0.028, &rankine(n), 3)?;
    let mut s = Section::new(
        "Error against overlap",
        intro(n, "single passes at w = 64 and the multi-pass 128 → 64 → 32 at overlaps 0, 25, 50 and 75 %;"),
    );
    let mut t = Table::columns(
        "overlap | single w=64 RMS (px) | multi-pass RMS (px) | single (s) | multi (s)",
    );
    let (mut one, mut many) = (Vec::new(), Vec::new());
    let engine = ctx.cpu.engine();
    for &o in &overlaps {
        let step = GridSpec::step_from_overlap(64, o)?;
        let (e1, t1) = measure(ctx, n, || single(engine, (&a, &b), 64, step))?;
        let (e2, t2) = measure(ctx, n, || multi(engine, (&a, &b), &[128, 64, 32], o))?;
        t.row(vec![
            format!("{o} %"),
            num(e1.rms),
            num(e2.rms),
            format!("{t1:.2}"),
            format!("{t2:.2}"),
        ]);
        s.check(
            &format!("overlap/{o}_multipass_rms"),
            e2.rms,
            Bound::Below(0.04),
        );
        one.push(e1.rms);
        many.push(e2.rms);
    }
    s.tables.push(t);
    let title = format!("Rankine {n}²: error against overlap");
    let mut fig = Plot::new(&title, overlaps.to_vec(), "overlap (%)");
    fig.panel("RMS error (px)");
    fig.add(Curve::solid("single pass w=64", one));
    fig.add(Curve::solid("multi-pass 128→64→32", many));
    ctx.draw(&mut s, "error_vs_overlap", &fig)?;
    s.paper = Some("multi-pass against overlap; 75 % recommended (no number stated).".into());
    Ok(s)
}

pub fn density_section(ctx: &Context) -> Result<Section> {
    let n = size(ctx);
    let densities: Vec<f64> = ctx.pick(
        vec![
            0.001, 0.002, 0.003, 0.004, 0.006, 0.008, 0.016, 0.028, 0.064, 0.128, 0.28, 0.5, 1.0,
        ],
        vec![0.001, 0.002, 0.004, 0.008, 0.028, 0.28, 1.0],
    );
    let mut s = Section::new(
        "Error against particle density",
        intro(n, "single passes at w = 64, 50 % overlap, particle densities from 0.001 to 1 px⁻²; the threshold is the lowest density whose error is within twice the plateau's (the median error of the densities 0.008 … 0.28);"),
    );
    let mut t = Table::columns(
        "density (px⁻²) | particles per window | RMS error (px) | invalid vectors | time (s)",
    );
    let mut rms = Vec::new();
    let engine = ctx.cpu.engine();
    for (i, &d) in densities.iter().enumerate() {
        let (a, b) = pair(n, n, d, &rankine(n), 40 + i as u64)?;
        let (e, secs) = measure(ctx, n, || single(engine, (&a, &b), 64, 32))?;
        t.row(vec![
            num(d),
            format!("{:.1}", d * 4096.0),
            num(e.rms),
            e.invalid.to_string(),
            format!("{secs:.2}"),
        ]);
        rms.push(e.rms);
    }
    let mut plateau: Vec<f64> = densities
        .iter()
        .zip(&rms)
        .filter(|(d, _)| (0.008..=0.28).contains(*d))
        .map(|(_, r)| *r)
        .collect();
    plateau.sort_by(f64::total_cmp);
    let plateau = plateau[plateau.len() / 2];
    let threshold = densities
        .iter()
        .zip(&rms)
        .find(|(_, &r)| r <= 2.0 * plateau)
        .map_or(f64::NAN, |(d, _)| *d);
    s.tables.push(t);
    s.text.push_str(&format!(
        " Plateau {}, threshold {} px⁻².",
        num(plateau),
        num(threshold)
    ));
    s.check("density/threshold", threshold, Bound::Within(0.002, 0.008));
    s.check(
        "density/plateau_rms",
        plateau,
        Bound::Below(ctx.pick(0.05, 0.1)),
    );
    let x: Vec<f64> = densities.iter().map(|d| d.log10()).collect();
    let title = format!("Rankine {n}²: error against particle density");
    let mut fig = Plot::new(&title, x, "log10 density (px⁻²)");
    fig.panel("RMS error (px)");
    fig.add(Curve::solid("single pass w=64, 50 %", rms));
    let twice = vec![2.0 * plateau; densities.len()];
    fig.add(Curve::dashed("twice the plateau", twice));
    ctx.draw(&mut s, "error_vs_density", &fig)?;
    s.paper = Some(
        "densities 0.001 … 1 px⁻²; the error rises below a threshold near 4×10⁻³ px⁻².".into(),
    );
    Ok(s)
}
