//! Beyond the paper: a fault (a true step of the displacement) and erf shear zones narrower
//! than the windows, by the default multi-pass.

use super::doc::{list, num, Bound, Section, Table};
use super::measure::{multi, pair, timed};
use super::plot::{Curve, Plot};
use super::Context;
use crate::accuracy::{column_profile, one_window_border, step_response};
use crate::error::Result;
use crate::synth::{Axis, Flow};

/// Passes of both cases: 64 → 32 → 32 at 75 % (final window 32, step 8).
const PASSES: [usize; 3] = [64, 32, 32];

pub fn fault_section(ctx: &Context) -> Result<Section> {
    let (w, h) = ctx.pick((1024, 512), (384, 256));
    let (low, high, centre) = (-1.2, 1.8, w as f64 / 2.0 + 0.3);
    let flow = Flow::Fault {
        cx: centre,
        cy: h as f64 / 2.0,
        angle_rad: 0.0,
        width: 0.0,
        slip_left: low,
        slip_right: high,
    };
    let (a, b) = pair(w, h, 0.028, &flow, 61)?;
    let engine = ctx.cpu.engine();
    let (field, secs) = ctx
        .cpu
        .install(|_| timed(|| multi(engine, (&a, &b), &PASSES, 75.0)));
    let field = field?;
    let profile = column_profile(&field, one_window_border(&field));
    let r = step_response(&profile, low, high, centre);
    let mut s = Section::new(
        "Fault",
        format!(
            "A strike-slip step of 3 px (v from {low} to {high} px) at x = {centre}, off the \
             pixel grid, {w}×{h} px, passes 64 → 32 → 32 at 75 % ({secs:.1} s): overshoot on \
             either side as a fraction of the jump and the 10–90 % rise of the along-strike \
             mean profile (the window, 32 px, bounds the rise from below at about 0.8 of it)."
        ),
    );
    let mut t = Table::columns("code | overshoot below | overshoot above | 10–90 % rise (px)");
    t.row(vec![
        "tecpiv".into(),
        format!("{:.2} %", 100.0 * r.overshoot_low),
        format!("{:.2} %", 100.0 * r.overshoot_high),
        format!("{:.1}", r.rise_10_90),
    ]);
    s.check(
        "fault/overshoot",
        r.overshoot_low.max(r.overshoot_high),
        Bound::Below(0.01),
    );
    s.check("fault/rise_px", r.rise_10_90, Bound::Below(24.0));
    let mut curves = vec![Curve::solid(
        "tecpiv",
        profile.iter().map(|p| p.1).collect(),
    )];
    let x: Vec<f64> = profile.iter().map(|p| p.0).collect();
    for run in ctx.peer_runs("fault", (&a, &b), &PASSES, 75.0)? {
        let p = run.column_profile(64.0);
        let pr = step_response(&p, low, high, centre);
        t.row(vec![
            run.label.clone(),
            format!("{:.2} %", 100.0 * pr.overshoot_low),
            format!("{:.2} %", 100.0 * pr.overshoot_high),
            format!("{:.1}", pr.rise_10_90),
        ]);
    }
    curves.push(Curve::dashed(
        "exact",
        x.iter()
            .map(|&x| flow.displacement(x, h as f64 / 2.0).1)
            .collect(),
    ));
    s.tables.push(t);
    let mut fig = Plot::new("Fault: along-strike mean profile", x, "x (px)");
    fig.curves("mean v (px)", curves);
    ctx.draw(&mut s, "fault_profile", &fig)?;
    Ok(s)
}

pub fn narrow_section(ctx: &Context) -> Result<Section> {
    let (w, h) = ctx.pick((1024, 512), (512, 256));
    let widths: Vec<f64> = ctx.pick(
        vec![8.0, 16.0, 32.0, 64.0, 128.0, 256.0],
        vec![16.0, 64.0, 256.0],
    );
    let centre = w as f64 / 2.0 + 0.3;
    let mut s = Section::new(
        "Narrow shear zones",
        format!(
            "Erf zones (v from 0 to 3 px) {} px wide at x = {centre}, {w}×{h} px, passes \
             64 → 32 → 32 at 75 %: the peak shear strain dv/dx of the along-strike mean profile \
             against the exact peak. A zone narrower than the window is smoothed by it: the \
             window's box bounds what any correlation can resolve.",
            list(&widths)
        ),
    );
    let mut header = "zone width (px) | peak strain exact | measured | error".to_string();
    for (code, _) in ctx.peers.iter().flat_map(|p| &p.codes) {
        header += &format!(" | {0} measured | {0} error", code.name());
    }
    let mut t = Table::columns(&header);
    let engine = ctx.cpu.engine();
    for (i, &zw) in widths.iter().enumerate() {
        let flow = Flow::ShearZone {
            centre,
            width: zw,
            v_left: 0.0,
            v_right: 3.0,
            axis: Axis::X,
        };
        let (a, b) = pair(w, h, 0.028, &flow, 70 + i as u64)?;
        let field = ctx
            .cpu
            .install(|_| multi(engine, (&a, &b), &PASSES, 75.0))?;
        let peak = |p: &[(f64, f64)]| {
            p.windows(2)
                .map(|q| (q[1].1 - q[0].1) / (q[1].0 - q[0].0))
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let exact = flow.gradient(centre, 0.0).dv_dx;
        let got = peak(&column_profile(&field, one_window_border(&field)));
        let mut row = vec![
            format!("{zw}"),
            num(exact),
            num(got),
            format!("{:+.1} %", 100.0 * (got / exact - 1.0)),
        ];
        if zw >= 64.0 {
            s.check(
                &format!("narrow/{zw}_peak_strain"),
                (got / exact - 1.0).abs(),
                Bound::Below(0.1),
            );
        }
        for run in ctx.peer_runs(&format!("narrow_{zw}"), (&a, &b), &PASSES, 75.0)? {
            let pg = peak(&run.column_profile(64.0));
            row.push(num(pg));
            row.push(format!("{:+.1} %", 100.0 * (pg / exact - 1.0)));
        }
        t.row(row);
    }
    s.tables.push(t);
    Ok(s)
}
