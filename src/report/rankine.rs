//! Rankine vortex (paper §4): the error of the paper's single pass and of the default
//! multi-pass, the profile through the centre against the exact vortex, the speed ring by
//! ring, and peak locking: the histogram of the fractional part of the measured displacement
//! against that of the exact one at the same vectors.

use super::doc::{num, Bound, Section, Table};
use super::measure::{error, multi, pair, rankine, single, timed};
use super::plot::{bin_centres, histogram, lines, Curve};
use super::Context;
use crate::accuracy::{one_window_border, ring_speed_errors};
use crate::error::Result;
use crate::field::{Status, VectorField};
use crate::synth::{exact_field, Flow};

const BINS: usize = 10;

/// One of the section's runs on the CPU engine.
type Run<'a> = Box<dyn Fn() -> Result<VectorField> + Sync + 'a>;

/// Per component (u and v) of the valid vectors inside a window's border: the fractional
/// part (in [0, 1)) of the measured and of the exact displacement, and the error.
struct Components {
    measured: Vec<f64>,
    exact: Vec<f64>,
    error: Vec<f64>,
}

fn components(field: &VectorField, flow: &Flow) -> Components {
    let exact = exact_field(flow, &field.grid);
    let g = &field.grid;
    let border = one_window_border(field);
    let mut c = Components {
        measured: vec![],
        exact: vec![],
        error: vec![],
    };
    for iy in border..g.ny - border {
        for ix in border..g.nx - border {
            let k = field.index(ix, iy);
            if field.status[k] != Status::Valid {
                continue;
            }
            for (got, want) in [(field.u[k], exact.u[k]), (field.v[k], exact.v[k])] {
                c.measured.push((got as f64).rem_euclid(1.0));
                c.exact.push((want as f64).rem_euclid(1.0));
                c.error.push(got as f64 - want as f64);
            }
        }
    }
    c
}

/// The mean error per bin of the exact fractional part: the sub-pixel bias b(t) (NaN in an
/// empty bin).
fn bias(c: &Components) -> Vec<f64> {
    let mut sums = [(0.0, 0usize); BINS];
    for (t, e) in c.exact.iter().zip(&c.error) {
        let b = ((t * BINS as f64) as usize).min(BINS - 1);
        sums[b].0 += e;
        sums[b].1 += 1;
    }
    sums.iter()
        .map(|&(s, n)| if n > 0 { s / n as f64 } else { f64::NAN })
        .collect()
}

/// The largest departure of a bin's count from the exact count, in units of the counting
/// error √(exact count).
fn worst_sigma(measured: &[f64], exact: &[f64]) -> f64 {
    measured
        .iter()
        .zip(exact)
        .map(|(m, e)| (m - e).abs() / e.max(1.0).sqrt())
        .fold(0.0, f64::max)
}

pub fn section(ctx: &Context) -> Result<Section> {
    let n = ctx.pick(4000, 1024);
    let flow = rankine(n);
    let radius = n as f64 * 1024.0 / 4000.0;
    let (frames, render_s) = timed(|| pair(n, n, 0.028, &flow, 1));
    let (a, b) = frames?;
    let mut s = Section::new(
        "Rankine vortex",
        format!(
            "The paper's vortex at {n}×{n} px: centre ({c}, {c}), radius {r} px, 5 px at the \
             radius, particles 3 ± 0.5 px at 0.028 px⁻² (seed 1, rendered in {render_s:.1} s). \
             The paper's single pass (w = 128, 75 % overlap), a single pass at w = 32 and the \
             default multi-pass `--passes 128,64,32 --overlap 50`, each against the exact \
             vortex at its own vectors (a window's border excluded). Peak locking: the \
             fractional parts of u and v of the valid vectors, counted in {BINS} bins, against \
             the same counts of the exact field at the same vectors; a measurement locked to \
             whole pixels would pile counts into the outer bins, beyond the counting error \
             √N of a bin. That test grows stricter with N: at the paper's size (over 10⁵ \
             components) a bias of a few thousandths of a pixel that depends on the \
             fractional part shows beyond the counting error, so the mean error per bin of \
             the exact fractional part, the bias b(t), gives its size in pixels (classic \
             peak locking of a 3-point fit on small particles is some hundredths of a pixel; \
             bounded where the run's RMS error is below 0.1 px, elsewhere the window's \
             smoothing of the vortex, which varies with the displacement, dominates it). \
             The ring speed is the mean measured over the mean exact speed in rings 64 px \
             wide, from a quarter of the radius out (closer in the speed is below 1.25 px).",
            c = n / 2,
            r = radius
        ),
    );
    let engine = ctx.cpu.engine();
    let runs: [(&str, Run); 3] = [
        (
            "single pass w=128 s=32",
            Box::new(|| single(engine, (&a, &b), 128, 32)),
        ),
        (
            "single pass w=32 s=16",
            Box::new(|| single(engine, (&a, &b), 32, 16)),
        ),
        (
            "multi-pass 128→64→32, 50 %",
            Box::new(|| multi(engine, (&a, &b), &[128, 64, 32], 50.0)),
        ),
    ];
    let mut table = Table::new(&[
        "run",
        "vectors",
        "RMS error (px)",
        "mean u (px)",
        "mean v (px)",
        "max (px)",
        "worst 64-px ring speed",
        "peak-locking worst bin (σ)",
        "largest bias b(t) (px)",
        "time (s)",
    ]);
    let mut hist = Vec::new();
    let mut fields = Vec::new();
    for (name, run) in &runs {
        let (field, secs) = ctx.cpu.install(|_| timed(run));
        let field = field?;
        let e = error(&field, &flow);
        let rings = ring_speed_errors(
            &field,
            &exact_field(&flow, &field.grid),
            (n as f64 / 2.0, n as f64 / 2.0),
            64.0,
            one_window_border(&field),
        );
        // Inside a quarter of the radius the speed is below 1.25 px, where a relative error
        // says little.
        let worst_ring = rings
            .iter()
            .filter(|r| r.0 >= radius / 4.0)
            .map(|r| r.1)
            .fold(0.0f64, |w, x| if x.abs() > w.abs() { x } else { w });
        let c = components(&field, &flow);
        let b = bias(&c);
        let worst_bias = b.iter().fold(0.0f64, |w, x| w.max(x.abs()));
        let (hm, hx) = (
            histogram(c.measured.iter().copied(), 0.0, 1.0, BINS),
            histogram(c.exact.iter().copied(), 0.0, 1.0, BINS),
        );
        let sigma = worst_sigma(&hm, &hx);
        let total: f64 = hx.iter().sum();
        let (hm, hx): (Vec<f64>, Vec<f64>) = (
            hm.iter().map(|c| c / total).collect(),
            hx.iter().map(|c| c / total).collect(),
        );
        table.row(vec![
            name.to_string(),
            e.count.to_string(),
            num(e.rms),
            num(e.mean_u),
            num(e.mean_v),
            num(e.max),
            format!("{:+.2} %", 100.0 * worst_ring),
            num(sigma),
            num(worst_bias),
            format!("{secs:.2}"),
        ]);
        let key = if name.starts_with("multi") {
            "multipass"
        } else if name.contains("128") {
            "single128"
        } else {
            "single32"
        };
        s.check(
            &format!("rankine/{key}_peak_locking_sigma"),
            sigma,
            Bound::Below(4.0),
        );
        // Where the window does not resolve the vortex (an RMS error of 0.1 px or more) its
        // smoothing error varies with the displacement and so with t: no bias to bound there.
        if e.rms < 0.1 {
            s.check(
                &format!("rankine/{key}_bias_px"),
                worst_bias,
                Bound::Below(0.01),
            );
        }
        match key {
            "multipass" => {
                s.check("rankine/multipass_rms", e.rms, Bound::Below(0.03));
                s.check(
                    "rankine/multipass_worst_ring",
                    worst_ring.abs(),
                    Bound::Below(0.01),
                );
            }
            "single32" => s.check("rankine/single32_rms", e.rms, Bound::Below(0.1)),
            // The quick run's vortex is four times tighter than the paper's: a 128 px window
            // averages over more of its curvature and kink.
            _ => s.check(
                "rankine/single128_rms",
                e.rms,
                Bound::Below(ctx.pick(0.1, 0.25)),
            ),
        }
        hist.push((name.to_string(), hm, hx, b));
        fields.push(field);
    }
    for run in ctx.peer_runs("rankine", (&a, &b), &[128, 64, 32], 50.0)? {
        let (rms, count) = run.error(&flow, 64.0);
        table.row(vec![
            format!("{} 128→64→32, 50 %", run.label),
            count.to_string(),
            num(rms),
            "".into(),
            "".into(),
            "".into(),
            "".into(),
            "".into(),
            "".into(),
            format!("{:.2}", run.seconds),
        ]);
    }
    s.tables.push(table);

    // Profile of v along the row of vectors nearest the centre (the multi-pass).
    let field = fields.last().expect("three runs");
    let g = &field.grid;
    let iy = (0..g.ny)
        .min_by(|&i, &j| {
            (g.y(i) - n as f64 / 2.0)
                .abs()
                .total_cmp(&(g.y(j) - n as f64 / 2.0).abs())
        })
        .unwrap_or(0);
    let exact = exact_field(&flow, g);
    let xs = g.xs();
    let pick = |f: &VectorField, k: usize| {
        if f.status[k] == Status::Valid {
            f.v[k] as f64
        } else {
            f64::NAN
        }
    };
    let measured: Vec<f64> = (0..g.nx)
        .map(|ix| pick(field, field.index(ix, iy)))
        .collect();
    let truth: Vec<f64> = (0..g.nx)
        .map(|ix| exact.v[exact.index(ix, iy)] as f64)
        .collect();
    let diff: Vec<f64> = measured.iter().zip(&truth).map(|(m, t)| m - t).collect();
    let fig = lines(
        &xs,
        "x (px)",
        vec![
            (
                "v (px)",
                vec![
                    Curve::solid("multi-pass", measured),
                    Curve::dashed("exact", truth),
                ],
            ),
            ("error (px)", vec![Curve::solid("measured − exact", diff)]),
        ],
        &format!("Rankine vortex {n}²: v along y = {:.0} px", g.y(iy)),
    )?;
    s.figures.push(ctx.figure("rankine_profile", &fig)?);

    let centres = bin_centres(0.0, 1.0, BINS);
    let curves: Vec<Curve> = hist
        .iter()
        .map(|(name, hm, _, _)| Curve::solid(name.clone(), hm.clone()))
        .chain(std::iter::once(Curve::dashed(
            "exact, multi-pass vectors",
            hist.last().map(|h| h.2.clone()).unwrap_or_default(),
        )))
        .collect();
    let ratio: Vec<Curve> = hist
        .iter()
        .map(|(name, hm, hx, _)| {
            Curve::solid(
                name.clone(),
                hm.iter().zip(hx).map(|(m, x)| m / x).collect(),
            )
        })
        .collect();
    let biases: Vec<Curve> = hist
        .iter()
        .map(|(name, _, _, b)| Curve::solid(name.clone(), b.clone()))
        .collect();
    let fig = lines(
        &centres,
        "fractional part of the displacement (px)",
        vec![
            ("fraction of the components", curves),
            ("measured / exact", ratio),
            ("mean error b(t) (px)", biases),
        ],
        "Peak locking: fractional displacement, u and v",
    )?;
    s.figures.push(ctx.figure("rankine_peak_locking", &fig)?);
    s.paper = Some(
        "no peak locking: the histogram of fractional displacements is flat, within its \
         counting error (no number stated)."
            .into(),
    );
    Ok(s)
}
