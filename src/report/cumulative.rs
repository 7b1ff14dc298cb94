//! Cumulative series (paper §4): a shear zone measured pair by pair, its Eulerian and
//! Lagrangian sums and finite strain after two lengths of series against the analytic ones
//! (simple shear: F = [[1, γ], [0, 1]], whose polar decomposition is known in closed form),
//! and a polygon followed through a Rankine vortex against the exactly advected vertices.

use super::doc::{num, Bound, Section, Table};
use super::measure::timed;
use super::plot::{Curve, Plot};
use super::Context;
use crate::correlate::multipass::{
    self, Deformation, Interpolation as Deform, MultipassSettings, Pass,
};
use crate::correlate::{CorrelationSettings, Engine};
use crate::cumulative::{Cumulative, SeriesOptions};
use crate::error::{Error, Result};
use crate::field::VectorField;
use crate::image::Image;
use crate::roi::{AdvectedPolygon, Polygon};
use crate::synth::{render_series, Axis, Flow, ParticleSettings};

/// Two passes (64 px on the final grid, then 24 px at a 16 px step), the last repeated six
/// times without a tolerance: a converged increment leaves no oscillation of a coarser
/// predictor to sum over the series (docs/time-series.md).
fn converged() -> MultipassSettings {
    MultipassSettings {
        passes: vec![
            Pass {
                window: (64, 64),
                step: (16, 16),
            },
            Pass {
                window: (24, 24),
                step: (16, 16),
            },
        ],
        deformation: Deformation::SecondFrame,
        interpolation: Deform::Bspline,
        max_repeats: 6,
        tolerance: 0.0,
        ..Default::default()
    }
}

/// 5 px particles at 0.045 px⁻²: the deformation's sub-pixel bias, the same in every pair of a
/// steady flow and so summed, is half that of 3 px particles (docs/time-series.md).
fn particles() -> ParticleSettings {
    ParticleSettings {
        diameter: 5.0,
        density: 0.045,
        ..ParticleSettings::default()
    }
}

/// Calls `each(pair, increment)` for the pairs of a rendered series, correlated as they come.
fn increments(
    ctx: &Context,
    (w, h): (usize, usize),
    flow: &Flow,
    pairs: usize,
    seed: u64,
    mut each: impl FnMut(usize, VectorField) -> Result<()>,
) -> Result<()> {
    let mut series = render_series(w, h, &particles(), flow, seed, pairs + 1)?;
    let mut prev: Image = series
        .next()
        .ok_or_else(|| Error::Settings("empty series".into()))?;
    let settings = converged();
    for (i, b) in series.enumerate() {
        let inc = ctx.cpu.install(|engine: &dyn Engine| {
            multipass::run(
                engine,
                &prev,
                &b,
                &settings,
                &CorrelationSettings::default(),
            )
        })?;
        each(i + 1, inc.0)?;
        prev = b;
    }
    Ok(())
}

/// Max and RMS of `errors`.
fn max_rms(errors: &[f64]) -> (f64, f64) {
    let max = errors.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len().max(1) as f64).sqrt();
    (max, rms)
}

/// Polar decomposition of simple shear γ: the principal stretch s1 = γ/2 + √(1 + γ²/4)
/// (s2 = 1/s1) and the rotation −atan(γ/2) (radians from +x towards +y).
fn simple_shear_polar(gamma: f64) -> (f64, f64) {
    (
        gamma / 2.0 + (1.0 + gamma * gamma / 4.0).sqrt(),
        -(gamma / 2.0).atan(),
    )
}

/// Errors of one snapshot after `n` pairs, each relative to its largest exact value (the
/// rotation in degrees): Eulerian and Lagrangian displacement, Eulerian shear strain,
/// Lagrangian F_xy, s1 and rotation; and per row of vectors the mean measured and exact
/// Eulerian u and Lagrangian F_xy (NaN without vectors).
struct Snapshot {
    errors: [(f64, f64); 6],
    rows: [Vec<f64>; 4],
    ys: Vec<f64>,
    counts: (usize, usize),
}

fn snapshot(last: &VectorField, flow: &Flow, n: usize, v_max: f64) -> Result<Snapshot> {
    let g = last.grid;
    let nf = n as f64;
    let u_of = |y: f64| flow.displacement(0.0, y).0;
    let slope = |y: f64| flow.gradient(0.0, y).du_dy;
    let g_max = nf * slope((g.image_height as f64 - 1.0) / 2.0);
    let get = |name: &str| {
        last.extra(name)
            .map(|e| &e.values)
            .ok_or_else(|| Error::Settings(format!("series field without {name}")))
    };
    let (u_eul, v_eul, exy) = (get("u_eul")?, get("v_eul")?, get("eul_exy")?);
    let (u_lag, v_lag, f_xy) = (get("u_lag")?, get("v_lag")?, get("f_xy")?);
    let (s1, rot, tracked) = (get("s1")?, get("rotation")?, get("tracked_pairs")?);
    let inner = |k: usize| g.inside(k, 2);
    // Eulerian: windows the particle-free gap behind the inflow edge (N·u of the window's
    // fastest, bottom row) has not reached.
    let eul: Vec<usize> = (0..g.len())
        .filter(|&k| {
            let (c0, r0) = g.window_origin(k);
            inner(k) && c0 as f64 >= nf * u_of((r0 + g.window_y - 1) as f64)
        })
        .collect();
    // Lagrangian: points followed through every pair, with their four neighbours.
    let lag: Vec<usize> = (0..g.len())
        .filter(|&k| {
            inner(k)
                && [k, k - 1, k + 1, k - g.nx, k + g.nx]
                    .iter()
                    .all(|&j| tracked[j] as usize == n)
        })
        .collect();
    if eul.len() < 20 || lag.len() < 20 {
        return Err(Error::Settings(format!(
            "cumulative series: {} Eulerian and {} Lagrangian vectors to compare",
            eul.len(),
            lag.len()
        )));
    }
    let y = |k: usize| g.y(k / g.nx);
    let of = |keep: &[usize], f: &dyn Fn(usize) -> f64| {
        max_rms(&keep.iter().map(|&k| f(k)).collect::<Vec<_>>())
    };
    let disp = |u: &[f32], v: &[f32], k: usize| {
        (f64::from(u[k]) - nf * u_of(y(k))).hypot(f64::from(v[k])) / (nf * v_max)
    };
    let (s1_max, _) = simple_shear_polar(g_max);
    let errors = [
        of(&eul, &|k| disp(u_eul, v_eul, k)),
        of(&lag, &|k| disp(u_lag, v_lag, k)),
        of(&eul, &|k| {
            (2.0 * f64::from(exy[k]) - nf * slope(y(k))) / g_max
        }),
        of(&lag, &|k| (f64::from(f_xy[k]) - nf * slope(y(k))) / g_max),
        of(&lag, &|k| {
            (f64::from(s1[k]) - simple_shear_polar(nf * slope(y(k))).0) / (s1_max - 1.0)
        }),
        of(&lag, &|k| {
            f64::from(rot[k]) - simple_shear_polar(nf * slope(y(k))).1.to_degrees()
        }),
    ];
    let row_mean = |keep: &[usize], f: &dyn Fn(usize) -> f64| -> Vec<f64> {
        (0..g.ny)
            .map(|iy| {
                let v: Vec<f64> = keep
                    .iter()
                    .filter(|&&k| k / g.nx == iy)
                    .map(|&k| f(k))
                    .collect();
                if v.is_empty() {
                    f64::NAN
                } else {
                    v.iter().sum::<f64>() / v.len() as f64
                }
            })
            .collect()
    };
    let rows = [
        row_mean(&eul, &|k| f64::from(u_eul[k])),
        (0..g.ny).map(|iy| nf * u_of(g.y(iy))).collect(),
        row_mean(&lag, &|k| f64::from(f_xy[k])),
        (0..g.ny).map(|iy| nf * slope(g.y(iy))).collect(),
    ];
    Ok(Snapshot {
        errors,
        rows,
        ys: g.ys(),
        counts: (eul.len(), lag.len()),
    })
}

pub fn section(ctx: &Context) -> Result<Section> {
    let (w, h) = ctx.pick((2048, 384), (768, 256));
    let (first, pairs) = ctx.pick((100, 300), (20, 40));
    let (v_left, v_right) = (0.0, 5.0);
    let flow = Flow::ShearZone {
        centre: (h as f64 - 1.0) / 2.0,
        width: h as f64,
        v_left,
        v_right,
        axis: Axis::Y,
    };
    let grid_of = |f: &VectorField| f.grid;
    let mut state: Option<Cumulative> = None;
    let mut snaps = Vec::new();
    let (result, secs) = timed(|| {
        increments(ctx, (w, h), &flow, pairs, 11, |i, inc| {
            let st = state
                .get_or_insert_with(|| Cumulative::new(&grid_of(&inc), &SeriesOptions::default()));
            let out = st.push(inc)?;
            if i == first || i == pairs {
                snaps.push((i, snapshot(&out, &flow, i, v_right)?));
            }
            Ok(())
        })
    });
    result?;
    let mut s = Section::new(
        "Cumulative strain",
        format!(
            "The paper's shear-zone series: a {w}×{h} px frame, u(y) an erf profile from {v_left} \
             to {v_right} px per pair across the whole height (displacement along x), \
             particles 5 ± 0.5 px at 0.045 px⁻² advected frame after frame with none \
             injected, so a particle-free gap N·u(y) wide opens on the left. Each pair by the \
             converged multi-pass (64 px, then 24 px at a 16 px step, six repeats); the \
             increments summed on the grid (Eulerian) and along material points (Lagrangian), \
             after {first} and {pairs} pairs ({secs:.0} s in all). Truth: after N pairs every \
             point has moved N·u(y) (the flow is along x), the shear strain is N·du/dy, and the \
             Lagrangian deformation gradient is simple shear F = [[1, γ], [0, 1]] with \
             γ = N·du/dy, whose polar decomposition F = R·U has s1 = γ/2 + √(1 + γ²/4) and a \
             rotation of −atan(γ/2). Errors relative to the largest exact value (N·V_r, the \
             peak γ, s1 − 1 at the peak), the rotation in degrees; Eulerian vectors outside \
             the gap, Lagrangian points followed throughout, two vectors from the edges."
        ),
    );
    let mut t = Table::columns("pairs | vectors (Eulerian / Lagrangian) | Eulerian displacement max / RMS | Lagrangian displacement | Eulerian shear strain | Lagrangian F_xy | Lagrangian s1 | rotation max / RMS (°)");
    let pct = |(m, r): (f64, f64)| format!("{:.2} % / {:.2} %", 100.0 * m, 100.0 * r);
    for (n, snap) in &snaps {
        let e = &snap.errors;
        t.row(vec![
            n.to_string(),
            format!("{} / {}", snap.counts.0, snap.counts.1),
            pct(e[0]),
            pct(e[1]),
            pct(e[2]),
            pct(e[3]),
            pct(e[4]),
            format!("{} / {}", num(e[5].0), num(e[5].1)),
        ]);
        let bounds = [
            ("eulerian_displacement_max", e[0].0, 0.01),
            ("lagrangian_displacement_max", e[1].0, 0.01),
            ("eulerian_strain_rms", e[2].1, 0.01),
            ("lagrangian_fxy_rms", e[3].1, 0.015),
            ("lagrangian_s1_rms", e[4].1, 0.015),
            ("rotation_rms_deg", e[5].1, 0.5),
        ];
        for (what, value, below) in bounds {
            s.check(
                &format!("cumulative/{n}_{what}"),
                value,
                Bound::Below(below),
            );
        }
    }
    s.tables.push(t);
    if let Some((_, snap)) = snaps.first() {
        let title = format!("Shear-zone series {w}×{h}: row means");
        let mut fig = Plot::new(&title, snap.ys.clone(), "y (px)");
        let panels = [
            ("cumulative u (px)", ["Eulerian", "exact"]),
            ("shear strain", ["Lagrangian F_xy", "exact γ"]),
        ];
        for (p, (y_title, labels)) in panels.into_iter().enumerate() {
            fig.panel(y_title);
            for (n, snap) in &snaps {
                let row = |i: usize| snap.rows[2 * p + i].clone();
                fig.add(Curve::solid(format!("{}, {n} pairs", labels[0]), row(0)));
                fig.add(Curve::dashed(format!("{}, {n} pairs", labels[1]), row(1)));
            }
        }
        ctx.draw(&mut s, "cumulative_strain", &fig)?;
    }
    s.paper = Some("series of 300 frames, particles advected and none injected, so a gap grows behind; cumulative displacement and strain after 100 and 300 pairs (no number stated).".into());
    Ok(s)
}

pub fn polygon_section(ctx: &Context) -> Result<Section> {
    let n = ctx.pick(1024, 512);
    let pairs = ctx.pick(50, 12);
    let r = n as f64 / 4.0;
    let flow = Flow::rankine((n as f64 / 2.0, n as f64 / 2.0), r, 3.0);
    // A pentagon across the core's edge, off the pixel grid, densified so that its edges
    // follow the shear.
    let c = n as f64 / 2.0;
    let start = Polygon::new(vec![
        (c + 0.3 * r, c - 0.2 * r),
        (c + 1.45 * r, c - 0.35 * r),
        (c + 1.6 * r, c + 0.55 * r),
        (c + 0.9 * r, c + 1.1 * r),
        (c + 0.25 * r, c + 0.6 * r),
    ])?
    .densified(8.0)?;
    let mut followed = AdvectedPolygon::new(&start);
    let (result, secs) = timed(|| {
        increments(ctx, (n, n), &flow, pairs, 5, |_, inc| {
            followed.advance(&inc)
        })
    });
    result?;
    let now = followed.polygon()?;
    // Per vertex: the distance from its exact position, and the exact path's length.
    let (errors, paths): (Vec<f64>, Vec<f64>) = start
        .vertices()
        .iter()
        .zip(now.vertices())
        .map(|(&(x, y), &(px, py))| {
            let (ex, ey) = flow.advect(x, y, pairs);
            let path: f64 = (0..pairs)
                .map(|i| {
                    let (x0, y0) = flow.advect(x, y, i);
                    let (u, v) = flow.displacement(x0, y0);
                    u.hypot(v)
                })
                .sum();
            ((px - ex).hypot(py - ey), path)
        })
        .unzip();
    let (max, rms) = max_rms(&errors);
    let relative = errors
        .iter()
        .zip(&paths)
        .map(|(e, p)| e / p)
        .fold(0.0, f64::max);
    let exact_area = Polygon::new(
        start
            .vertices()
            .iter()
            .map(|&(x, y)| flow.advect(x, y, pairs))
            .collect(),
    )?
    .area();
    let area_err = now.area() / exact_area - 1.0;
    let mut s = Section::new(
        "Followed polygon",
        format!(
            "Beyond the paper: a pentagon across the core's edge of a Rankine vortex ({n}×{n} px, \
             radius {r} px, 3 px at the radius), densified to {} vertices 8 px apart at most, \
             followed through {pairs} pairs measured by the converged multi-pass (as the \
             cumulative series), against its vertices advected by the exact map ({secs:.0} s); each vertex's error also relative to the length of its exact path.",
            start.vertices().len()
        ),
    );
    let mut t = Table::columns("pairs | vertices | max vertex error (px) | RMS (px) | worst error / path length | area error");
    t.row(vec![
        pairs.to_string(),
        errors.len().to_string(),
        num(max),
        num(rms),
        format!("{:.2} %", 100.0 * relative),
        format!("{:+.3} %", 100.0 * area_err),
    ]);
    s.tables.push(t);
    s.check("polygon/worst_error_per_path", relative, Bound::Below(0.05));
    s.check("polygon/area_error", area_err.abs(), Bound::Below(0.005));
    let x: Vec<f64> = (0..errors.len()).map(|i| i as f64).collect();
    let mut fig = Plot::new("Followed polygon: vertex error", x, "vertex");
    fig.panel("error (px)");
    fig.add(Curve::solid(format!("after {pairs} pairs"), errors));
    ctx.draw(&mut s, "polygon_vertices", &fig)?;
    Ok(s)
}
