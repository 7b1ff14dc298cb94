//! Beyond the paper: real texture under uneven light, the model of the pre-processing tests
//! ([`crate::synth::texture`]): a photograph of sand warped by a known smooth field, under even
//! light and under a lamp that moves between the frames with frame B less exposed and shadowed,
//! measured without pre-processing and after `localnorm`.

use super::doc::{num, Bound, Section, Table};
use super::measure::{multi, timed};
use super::Context;
use crate::accuracy::{compare, one_window_border};
use crate::enhance::{self, EnhanceSettings};
use crate::error::Result;
use crate::field::VectorField;
use crate::image::Image;
use crate::synth::texture::{self, smooth_field, PHOTO, UNEVEN};

pub fn section(ctx: &Context) -> Result<Section> {
    let pairs = texture::pairs(&UNEVEN)?;
    let (even, uneven) = (pairs.even, pairs.uneven);
    let (w, h) = (even.0.width, even.0.height);
    let l = UNEVEN;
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
            "Beyond the paper: the {w}×{h} px photograph of sand `{PHOTO}` warped by a smooth \
             field (u = 1.35 + 0.3 sin(2π(x + 0.5y)/500), v = −0.85 + 0.25 cos(2πy/400 + 0.3) \
             px); under even light, and under a lamp ({} px fall-off over {:.0} % ambient) that \
             moves by ({:.0}, {:.0}) px between the frames, frame B {:.0} % less exposed with a \
             shadow {:.0} % deep (σ {} px) at ({}, {}), as the pre-processing tests light it \
             (`tecpiv::synth::texture::UNEVEN`). Multi-pass 64 → 32 at 50 %, RMS error against \
             the field.",
            l.falloff,
            100.0 * l.ambient,
            l.lamp_b.0 - l.lamp_a.0,
            l.lamp_b.1 - l.lamp_a.1,
            100.0 * (1.0 - l.exposure_b),
            100.0 * l.shadow_depth,
            l.shadow_sigma,
            l.shadow_centre.0,
            l.shadow_centre.1,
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
            let (u, v) = smooth_field(f.grid.x(ix), f.grid.y(iy));
            exact.u[k] = u as f32;
            exact.v[k] = v as f32;
        }
    }
    exact
}
