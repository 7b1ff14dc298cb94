//! Beyond the paper: the GPU engine against the CPU engine on the same pair (the adapter is
//! whatever wgpu offers: a hardware GPU, or lavapipe on a machine without one).

use super::doc::{num, Bound, Section, Table};
use super::measure::{error, multi, pair, rankine, single, timed};
use super::Context;
use crate::engine::{Backend, EngineBuilder};
use crate::error::Result;
use crate::field::{Status, VectorField};

/// Largest |Δu|, |Δv| between two fields on one grid over the vectors valid in both, and how
/// many vectors differ in validity.
fn difference(a: &VectorField, b: &VectorField) -> (f64, usize) {
    let mut worst = 0.0f64;
    let mut status = 0;
    for k in 0..a.len() {
        match (a.status[k] == Status::Valid, b.status[k] == Status::Valid) {
            (true, true) => {
                worst = worst
                    .max((a.u[k] - b.u[k]).abs() as f64)
                    .max((a.v[k] - b.v[k]).abs() as f64)
            }
            (x, y) if x != y => status += 1,
            _ => {}
        }
    }
    (worst, status)
}

pub fn section(ctx: &Context) -> Result<Section> {
    let gpu = match EngineBuilder::new().backend(Backend::Gpu).build() {
        Ok(rt) => rt,
        Err(e) => {
            return Ok(Section::new(
                "GPU against CPU",
                format!("No GPU adapter could be opened here ({e}); nothing compared."),
            ))
        }
    };
    let info = gpu.engine().info();
    let software = info.adapter.to_lowercase().contains("llvmpipe");
    // Lavapipe is tens of times slower than the CPU engine: a small pair there.
    let n = if software {
        ctx.pick(512, 256)
    } else {
        ctx.pick(4000, 1024)
    };
    let flow = rankine(n);
    let (a, b) = pair(n, n, 0.028, &flow, 12)?;
    let mut s = Section::new(
        "GPU against CPU",
        format!(
            "The Rankine pair at {n}×{n} px on the GPU engine ({}, {}) and on the CPU engine \
             ({} threads): the largest difference of u or v over the vectors valid in both, \
             vectors whose validity differs, each engine's error against the exact vortex and \
             its time (the first GPU run includes compiling its kernels).",
            info.adapter,
            gpu.reason(),
            ctx.cpu.threads().count()
        ),
    );
    let mut t = Table::columns(
        "run | max |Δ| (px) | validity differs | GPU RMS (px) | CPU RMS (px) | GPU (s) | CPU (s)",
    );
    type Run = fn(
        &dyn crate::correlate::Engine,
        (&crate::image::Image, &crate::image::Image),
    ) -> Result<VectorField>;
    let runs: [(&str, &str, Run); 2] = [
        ("single pass w=32 s=16", "single", |e, p| {
            single(e, p, 32, 16)
        }),
        ("multi-pass 64→32, 50 %", "multipass", |e, p| {
            multi(e, p, &[64, 32], 50.0)
        }),
    ];
    for (name, key, run) in runs {
        let (g, tg) = gpu.install(|e| timed(|| run(e, (&a, &b))));
        let (c, tc) = ctx.cpu.install(|e| timed(|| run(e, (&a, &b))));
        let (g, c) = (g?, c?);
        let (worst, status) = difference(&g, &c);
        let (eg, ec) = (error(&g, &flow), error(&c, &flow));
        t.row(vec![
            name.into(),
            num(worst),
            status.to_string(),
            num(eg.rms),
            num(ec.rms),
            format!("{tg:.2}"),
            format!("{tc:.2}"),
        ]);
        s.check(
            &format!("gpu/{key}_max_difference_px"),
            worst,
            Bound::Below(0.01),
        );
        s.check(
            &format!("gpu/{key}_rms_ratio"),
            eg.rms / ec.rms,
            Bound::Within(0.95, 1.05),
        );
    }
    s.tables.push(t);
    Ok(s)
}
