//! Pre-processing on real texture with exact truth: a photograph of sand (PIVlab's
//! Fuerteventura frame) is warped by a known smooth field, B(x + d(x)) = A(x), with a Lanczos-4
//! interpolation (`synth::warp`), and the two frames are lit differently (a lamp that moves, 12 % less
//! exposure, a soft shadow) before 8-bit quantisation: the model of `tecpiv::synth::texture`,
//! which the validation report's real-texture section uses too.

use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::multipass::{self, MultipassSettings, Predictors};
use tecpiv::correlate::{self, CorrelationSettings, SubPixel};
use tecpiv::enhance::{self, EnhanceSettings};
use tecpiv::field::{Status, VectorField};
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::image::Image;
pub use tecpiv::synth::texture::UNEVEN;
use tecpiv::synth::texture::{self, smooth_field as exact, Light, Pairs};

/// The shared pairs ([`texture::pairs`]): the photograph under even light and under `light`.
pub fn pairs(light: &Light) -> Pairs {
    texture::pairs(light).unwrap()
}

/// RMS error (px) of the valid vectors against the exact field, one window from the edges;
/// every vector there must be valid.
pub fn rms(field: &VectorField) -> f64 {
    let g = &field.grid;
    let border = g.window_x.div_ceil(g.step_x);
    let (mut s2, mut n) = (0.0, 0usize);
    for iy in border..g.ny - border {
        for ix in border..g.nx - border {
            let k = field.index(ix, iy);
            let (x, y) = field.position(ix, iy);
            let (u, v) = exact(x, y);
            if field.status[k] != Status::Valid {
                return f64::INFINITY;
            }
            s2 += (field.u[k] as f64 - u).powi(2) + (field.v[k] as f64 - v).powi(2);
            n += 1;
        }
    }
    (s2 / n as f64).sqrt()
}

/// Errors of (multi-pass 64 → 32 at 50 %, single pass w = 32 step 16 with the smoothed
/// sub-pixel fit, which the three-point fit's locking on this texture would hide: 0.108 px
/// under even light, BENCHMARKS.md) after `chain`.
pub fn errors((a, b): &(Image, Image), chain: &str) -> (f64, f64) {
    let settings = EnhanceSettings {
        steps: enhance::parse_chain(chain).unwrap(),
        ..Default::default()
    };
    let (a, b) = (
        enhance::apply(a, &settings).unwrap(),
        enhance::apply(b, &settings).unwrap(),
    );
    let engine = CpuEngine::new();
    let corr = CorrelationSettings::default();
    let m = MultipassSettings::from_windows(&[64, 32], 50.0, Predictors::Coarse).unwrap();
    let multi = multipass::run(&engine, &a, &b, &m, &corr).unwrap().0;
    let grid = Grid::new(&GridSpec::square(32, 16), a.width, a.height).unwrap();
    let smooth = CorrelationSettings {
        subpixel: SubPixel::Smooth,
        ..corr
    };
    let single = correlate::run(&engine, &a, &b, &grid, &smooth).unwrap();
    (rms(&multi), rms(&single))
}

#[test]
fn localnorm_measures_real_texture_under_uneven_light() {
    let p = pairs(&UNEVEN);
    let (even_multi, even_single) = errors(&p.even, "");
    let (none_multi, none_single) = errors(&p.uneven, "");
    let (multi, single) = errors(&p.uneven, "localnorm");
    println!(
        "multi-pass / single w=32: even light {even_multi:.4} / {even_single:.4} px; uneven \
         light {none_multi:.4} / {none_single:.4} px, with localnorm {multi:.4} / {single:.4} px"
    );
    assert!(multi <= 0.02, "localnorm multi-pass {multi}");
    assert!(
        none_multi >= 2.5 * multi,
        "uneven light without pre-processing {none_multi}"
    );
    // The bound; localnorm must also take the light's share away entirely.
    assert!(single <= 0.06, "localnorm single pass {single}");
    assert!(
        single <= 1.02 * even_single,
        "localnorm single pass {single} vs even light {even_single}"
    );
    assert!(single < none_single);
}

#[test]
fn each_light_levelling_step_keeps_its_bound_under_uneven_light() {
    let p = pairs(&UNEVEN);
    let (none, _) = errors(&p.uneven, "");
    // Bounds 15 % above the values measured when they were set (docs/preprocessing.md).
    for (chain, bound) in [
        ("clahe", 0.040),
        ("clahe:32:0.01", 0.035),
        ("highpass", 0.023),
        ("highpass:4", 0.025),
        ("background", 0.037),
        ("localnorm:3:4", 0.0215),
    ] {
        let (multi, _) = errors(&p.uneven, chain);
        println!("uneven light, {chain}: multi-pass {multi:.4} px (none {none:.4})");
        assert!(multi <= bound, "{chain}: {multi} > {bound}");
        assert!(multi < none, "{chain}: {multi} vs none {none}");
    }
}

#[test]
fn no_step_makes_even_light_more_than_ten_percent_worse() {
    let p = pairs(&UNEVEN);
    let (none_multi, none_single) = errors(&p.even, "");
    println!("even light, none: {none_multi:.4} / {none_single:.4} px");
    // Not listed: `background` (clipped at zero, it removes the darker half of the texture:
    // +76 %) and `wiener` (wiener2's noise estimate, the mean local variance, is the texture's
    // own on a clean photograph, which it then smooths: +30 %); docs/preprocessing.md.
    for chain in [
        "localnorm",
        "clahe",
        "highpass",
        "cap",
        "stretch",
        "normalize",
        "invert",
        "cap:2,clahe:64:0.01",
    ] {
        let (multi, single) = errors(&p.even, chain);
        println!("even light, {chain}: {multi:.4} / {single:.4} px");
        assert!(
            multi <= 1.1 * none_multi,
            "{chain}: multi-pass {multi} vs {none_multi}"
        );
        assert!(
            single <= 1.1 * none_single,
            "{chain}: single pass {single} vs {none_single}"
        );
    }
}
