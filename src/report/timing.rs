//! Time per pair against CPU threads and against image size (paper §4: time against cores).

use super::doc::{Section, Table};
use super::measure::{pair, rankine, single, timed};
use super::plot::{Curve, Plot};
use super::Context;
use crate::correlate::cpu::CpuEngine;
use crate::error::Result;
use crate::field::VectorField;
use crate::image::Image;

/// The fastest of `repeats` runs (the least disturbed by other work on the machine).
fn best(repeats: usize, mut run: impl FnMut() -> Result<VectorField>) -> Result<(usize, f64)> {
    let mut fastest = f64::INFINITY;
    let mut vectors = 0;
    for _ in 0..repeats {
        let (field, secs) = timed(&mut run);
        vectors = field?.len();
        fastest = fastest.min(secs);
    }
    Ok((vectors, fastest))
}

pub fn cores_section(ctx: &Context) -> Result<Section> {
    let n = ctx.pick(4000, 1024);
    let (a, b): (Image, Image) = pair(n, n, 0.028, &rankine(n), 9)?;
    let most = std::thread::available_parallelism().map_or(1, |c| c.get());
    let mut threads: Vec<usize> = std::iter::successors(Some(1), |t| Some(t * 2))
        .take_while(|&t| t < most)
        .collect();
    threads.push(most);
    let mut s = Section::new(
        "Time against cores",
        format!(
            "One pass at w = 128, s = 32 (the paper's settings) on the {n}×{n} Rankine pair, the \
             CPU engine on 1 … {most} threads; the fastest of three runs each."
        ),
    );
    let mut t = Table::new(&["threads", "vectors", "s/pair", "vectors/s", "speed-up"]);
    let mut times = Vec::new();
    for &th in &threads {
        let engine = CpuEngine::with_threads(th);
        let (vectors, secs) = best(3, || single(&engine, (&a, &b), 128, 32))?;
        let base = *times.first().unwrap_or(&secs);
        t.row(vec![
            th.to_string(),
            vectors.to_string(),
            format!("{secs:.3}"),
            format!("{:.0}", vectors as f64 / secs),
            format!("{:.2}×", base / secs),
        ]);
        times.push(secs);
    }
    s.tables.push(t);
    if threads.len() >= 2 {
        let x: Vec<f64> = threads.iter().map(|&t| t as f64).collect();
        let ideal: Vec<f64> = x.iter().map(|t| times[0] / t).collect();
        let title = format!("Time against threads, {n}² pair");
        let mut fig = Plot::new(&title, x, "CPU threads");
        fig.panel("s per pair");
        fig.add(Curve::solid("tecpiv CPU", times));
        fig.add(Curve::dashed("ideal", ideal));
        ctx.draw(&mut s, "time_vs_cores", &fig)?;
    }
    s.paper = Some("TecPIV's time per pair falls with the cores used (MATLAB parallel pool); ~150 s for the 8000² pair on 12 cores.".into());
    Ok(s)
}

pub fn size_section(ctx: &Context) -> Result<Section> {
    let sizes: Vec<usize> = ctx.pick(vec![500, 1000, 2000, 4000], vec![256, 512, 1024]);
    let mut s = Section::new(
        "Time against image size",
        format!(
            "One pass at w = 64, s = 32 on Rankine pairs of each size, the CPU engine on {} \
             threads; the fastest of three runs each.",
            ctx.cpu.threads().count()
        ),
    );
    let mut t = Table::columns("size (px) | Mpixel | vectors | s/pair | vectors/s | s per Mpixel");
    let mut per_mpx = Vec::new();
    let engine = ctx.cpu.engine();
    for &n in &sizes {
        let (a, b) = pair(n, n, 0.028, &rankine(n), 10)?;
        let (vectors, secs) = ctx
            .cpu
            .install(|_| best(3, || single(engine, (&a, &b), 64, 32)))?;
        let mpx = (n * n) as f64 / 1e6;
        t.row(vec![
            format!("{n}²"),
            format!("{mpx:.2}"),
            vectors.to_string(),
            format!("{secs:.3}"),
            format!("{:.0}", vectors as f64 / secs),
            format!("{:.3}", secs / mpx),
        ]);
        per_mpx.push(secs / mpx);
    }
    s.tables.push(t);
    let x: Vec<f64> = sizes.iter().map(|&n| (n * n) as f64 / 1e6).collect();
    let mut fig = Plot::new("Time against image size", x, "Mpixel");
    fig.panel("s per Mpixel");
    fig.add(Curve::solid("tecpiv CPU, w=64 s=32", per_mpx));
    ctx.draw(&mut s, "time_vs_size", &fig)?;
    Ok(s)
}
