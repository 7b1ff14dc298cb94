//! Shear zones (paper §4): erf profiles v(x) of decreasing width across a square image, their
//! measured width and position from the along-strike mean profile, and the peak shear strain.

use super::doc::{list, num, Bound, Section, Table};
use super::measure::{error, multi, pair, timed};
use super::plot::{Curve, Plot};
use super::Context;
use crate::accuracy::{column_profile, crossing, one_window_border};
use crate::error::Result;
use crate::synth::{Axis, Flow};

/// Final window of the passes (128 → 64 → 32 at 75 %: a step of 8 px).
const WINDOW: f64 = 32.0;

/// 1.96·2: a zone's width (95 % of the change) in standard deviations of its Gaussian
/// strain.
const WIDTH_SIGMAS: f64 = 3.919_927_969_080_108;

/// The width expected of a zone of `width` px measured through a box of `WINDOW` px: the
/// variances of the Gaussian strain and of the box add.
pub fn windowed_width(width: f64) -> f64 {
    let sigma = width / WIDTH_SIGMAS;
    WIDTH_SIGMAS * (sigma * sigma + WINDOW * WINDOW / 12.0).sqrt()
}

pub fn section(ctx: &Context) -> Result<Section> {
    let n = ctx.pick(4000, 1024);
    let widths: Vec<f64> = ctx.pick(
        vec![2000.0, 1000.0, 500.0, 250.0, 125.0, 60.0, 30.0],
        vec![500.0, 250.0, 125.0, 60.0, 30.0],
    );
    let (v_left, v_right) = (0.0, 5.0);
    let centre = n as f64 / 2.0;
    let mut s = Section::new(
        "Shear zones",
        format!(
            "The paper's shear zone at {n}×{n} px: v(x) an erf profile from {v_left} to \
             {v_right} px centred at x = {centre}, 95 % of the change within the zone's width \
             w_sz, u = 0; widths {}. Passes 128 → 64 → 32 at 75 % overlap (final window 32 px, \
             step 8). The along-strike mean of v per column of vectors gives the position (its \
             50 % crossing) and the width (between the 2.5 % and 97.5 % crossings); a window \
             of w px widens a zone as a box filter does, to √(w_sz² + 3.92²·w²/12) (the \
             \"windowed width\"). Peak strain: the largest slope of the profile against the \
             exact dv/dx at the centre.",
            list(&widths)
        ),
    );
    let mut table = Table::columns("w_sz (px) | position error (px) | measured width (px) | width error | windowed width (px) | vs windowed | peak strain error | RMS error (px) | time (s)");
    let mut x_axis = Vec::new();
    let (mut curves, mut errors) = (Vec::new(), Vec::new());
    let engine = ctx.cpu.engine();
    for (i, &w) in widths.iter().enumerate() {
        let flow = Flow::ShearZone {
            centre,
            width: w,
            v_left,
            v_right,
            axis: Axis::X,
        };
        let (a, b) = pair(n, n, 0.028, &flow, 20 + i as u64)?;
        let (field, secs) = ctx
            .cpu
            .install(|_| timed(|| multi(engine, (&a, &b), &[128, 64, 32], 75.0)));
        let field = field?;
        let profile = column_profile(&field, one_window_border(&field));
        let at = |level: f64, near: f64| {
            crossing(&profile, v_left, v_right, level, near).unwrap_or(f64::NAN)
        };
        let position = at(0.5, centre);
        let width = at(0.975, centre + w / 2.0) - at(0.025, centre - w / 2.0);
        let slope = profile
            .windows(2)
            .map(|p| (p[1].1 - p[0].1) / (p[1].0 - p[0].0))
            .fold(f64::NEG_INFINITY, f64::max);
        let exact_slope = flow.gradient(centre, centre).dv_dx;
        let windowed = windowed_width(w);
        let e = error(&field, &flow);
        let (pe, we, wwe, se) = (
            position - centre,
            width / w - 1.0,
            width / windowed - 1.0,
            slope / exact_slope - 1.0,
        );
        table.row(vec![
            format!("{w}"),
            format!("{pe:+.2}"),
            format!("{width:.1}"),
            format!("{:+.1} %", 100.0 * we),
            format!("{windowed:.1}"),
            format!("{:+.1} %", 100.0 * wwe),
            format!("{:+.1} %", 100.0 * se),
            num(e.rms),
            format!("{secs:.1}"),
        ]);
        s.check(
            &format!("shear/{w}_position_px"),
            pe.abs(),
            Bound::Below(1.0),
        );
        s.check(
            &format!("shear/{w}_width_vs_windowed"),
            wwe.abs(),
            Bound::Below(0.1),
        );
        if w >= 4.0 * WINDOW {
            s.check(&format!("shear/{w}_width"), we.abs(), Bound::Below(0.05));
        }
        for run in ctx.peer_runs(&format!("shear_{w}"), (&a, &b), &[128, 64, 32], 75.0)? {
            let (rms, _) = run.error(&flow, 64.0);
            let p = run.column_profile(64.0);
            let at = |level: f64, near: f64| {
                crossing(&p, v_left, v_right, level, near).unwrap_or(f64::NAN)
            };
            let width = at(0.975, centre + w / 2.0) - at(0.025, centre - w / 2.0);
            table.row(vec![
                format!("{w}, {}", run.label),
                format!("{:+.2}", at(0.5, centre) - centre),
                format!("{width:.1}"),
                format!("{:+.1} %", 100.0 * (width / w - 1.0)),
                format!("{windowed:.1}"),
                format!("{:+.1} %", 100.0 * (width / windowed - 1.0)),
                "".into(),
                num(rms),
                format!("{:.1}", run.seconds),
            ]);
        }
        if x_axis.is_empty() {
            x_axis = profile.iter().map(|p| p.0).collect();
        }
        if profile.len() == x_axis.len() {
            curves.push(Curve::solid(
                format!("{w} px"),
                profile.iter().map(|p| p.1).collect(),
            ));
            errors.push(Curve::solid(
                format!("{w} px"),
                profile
                    .iter()
                    .map(|&(x, v)| v - flow.displacement(x, centre).1)
                    .collect(),
            ));
        }
    }
    s.tables.push(table);
    let title = format!("Shear zones {n}²: along-strike mean profiles");
    let mut fig = Plot::new(&title, x_axis, "x (px)");
    fig.curves("mean v (px)", curves);
    fig.curves("measured − exact (px)", errors);
    ctx.draw(&mut s, "shear_profiles", &fig)?;
    s.paper = Some(
        "4000² px, zones 2000 … 30 px wide, V_l = 0, V_r = 5 px; the width and position are \
         recovered within bounds (no number stated)."
            .into(),
    );
    Ok(s)
}
