//! Beyond the paper: real texture under uneven light. A photograph of sand (PIVlab's
//! Fuerteventura frame, `tests/data`) warped by a known smooth field (Lanczos-4,
//! [`crate::synth::warp`]), both frames under a lamp that moves between them and frame B less
//! exposed, measured without pre-processing and after `localnorm`.

use super::doc::{num, Bound, Section, Table};
use super::measure::{multi, timed};
use super::Context;
use crate::accuracy::{compare, one_window_border};
use crate::enhance::{self, EnhanceSettings};
use crate::error::Result;
use crate::field::VectorField;
use crate::image::Image;
use crate::image_io::read_image;
use crate::synth::warp::warp;
use std::f64::consts::TAU;
use std::path::Path;

/// The exact displacement at frame-A position (x, y): smooth, non-integer, u ≠ v.
fn field(x: f64, y: f64) -> (f64, f64) {
    (
        -0.9 + 0.35 * (TAU * (x - 0.4 * y) / 450.0).cos(),
        1.6 + 0.2 * (TAU * x / 380.0 + 0.7).sin(),
    )
}

/// A lamp at (cx, cy) with an 120 px fall-off over 10 % ambient light.
fn lamp(x: f64, y: f64, (cx, cy): (f64, f64)) -> f64 {
    0.1 + 0.9 * (-((x - cx).powi(2) + (y - cy).powi(2)) / (2.0 * 120.0f64.powi(2))).exp()
}

/// `values` under `light`, rounded to 8 bits.
fn lit(w: usize, h: usize, values: &[f64], light: impl Fn(f64, f64) -> f64) -> Result<Image> {
    let data = values
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            (v * light((i % w) as f64, (i / w) as f64))
                .round()
                .clamp(0.0, 255.0) as f32
        })
        .collect();
    Image::from_vec(w, h, data)
}

pub fn section(ctx: &Context) -> Result<Section> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/Fuerteventura_000000.jpeg");
    let a = read_image(&path)?;
    let (w, h) = (a.width, a.height);
    let b = warp(&a, field);
    let a64: Vec<f64> = a.data.iter().map(|&v| v as f64).collect();
    let even = (lit(w, h, &a64, |_, _| 1.0)?, lit(w, h, &b, |_, _| 1.0)?);
    let (la, lb) = (
        (0.3 * w as f64, 0.3 * h as f64),
        (0.6 * w as f64, 0.55 * h as f64),
    );
    let uneven = (
        lit(w, h, &a64, |x, y| lamp(x, y, la))?,
        lit(w, h, &b, |x, y| 0.85 * lamp(x, y, lb))?,
    );
    let engine = ctx.cpu.engine();
    let rms = |(a, b): &(Image, Image), chain: &str| -> Result<(f64, usize, f64)> {
        let settings = EnhanceSettings {
            steps: enhance::parse_chain(chain)?,
            ..Default::default()
        };
        let (a, b) = (enhance::apply(a, &settings)?, enhance::apply(b, &settings)?);
        let (f, secs) = ctx
            .cpu
            .install(|_| timed(|| multi(engine, (&a, &b), &[64, 32], 50.0)));
        let f: VectorField = f?;
        let exact = exact_of(&f);
        let e = compare(&f, &exact, one_window_border(&f));
        Ok((e.rms, e.invalid, secs))
    };
    let mut s = Section::new(
        "Real texture",
        format!(
            "Beyond the paper: the {w}×{h} px photograph of sand `tests/data/Fuerteventura_000000.jpeg` \
             warped by a smooth field (u = −0.9 + 0.35 cos(2π(x − 0.4y)/450), v = 1.6 + \
             0.2 sin(2πx/380 + 0.7) px); under even light, and under a lamp (120 px fall-off \
             over 10 % ambient) that moves by ({:.0}, {:.0}) px between the frames with frame B \
             15 % less exposed. Multi-pass 64 → 32 at 50 %, RMS error against the field.",
            lb.0 - la.0,
            lb.1 - la.1
        ),
    );
    let mut t = Table::columns("light | pre-processing | RMS error (px) | invalid | time (s)");
    let mut results = Vec::new();
    for (light, pair, chain) in [
        ("even", &even, ""),
        ("uneven", &uneven, ""),
        ("uneven", &uneven, "localnorm"),
    ] {
        let (e, invalid, secs) = rms(pair, chain)?;
        t.row(vec![
            light.into(),
            if chain.is_empty() {
                "none".into()
            } else {
                format!("`{chain}`")
            },
            num(e),
            invalid.to_string(),
            format!("{secs:.2}"),
        ]);
        results.push(e);
    }
    s.tables.push(t);
    s.check("texture/even_rms", results[0], Bound::Below(0.03));
    s.check(
        "texture/uneven_localnorm_rms",
        results[2],
        Bound::Below(0.03),
    );
    s.check(
        "texture/localnorm_gain",
        results[2] / results[1],
        Bound::Below(1.0),
    );
    Ok(s)
}

/// The exact field at a field's vectors.
fn exact_of(f: &VectorField) -> VectorField {
    let mut exact = VectorField::zeros(f.grid);
    for iy in 0..f.grid.ny {
        for ix in 0..f.grid.nx {
            let k = exact.index(ix, iy);
            let (u, v) = field(f.grid.x(ix), f.grid.y(iy));
            exact.u[k] = u as f32;
            exact.v[k] = v as f32;
        }
    }
    exact
}
