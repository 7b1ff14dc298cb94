//! Sharp features against exact flows: a fault rendered by the default multi-pass without
//! overshoot, and the Rankine vortex ring by ring.

use tecpiv::accuracy::{
    column_profile, compare, one_window_border, ring_speed_errors, step_response,
};
use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::multipass::{self, MultipassSettings, Predictors};
use tecpiv::correlate::CorrelationSettings;
use tecpiv::synth::{exact_field, render_pair, Flow, ParticleSettings};

#[test]
fn the_default_multipass_renders_a_3_px_fault_without_overshoot() {
    // A strike-slip step of 3 px between −1.2 and +1.8 px, its trace off the pixel grid.
    let (low, high, centre) = (-1.2, 1.8, 192.3);
    let flow = Flow::Fault {
        cx: centre,
        cy: 128.0,
        angle_rad: 0.0,
        width: 0.0,
        slip_left: low,
        slip_right: high,
    };
    let (a, b) = render_pair(384, 256, &ParticleSettings::default(), &flow, 61);
    let corr = CorrelationSettings::default();
    let s = MultipassSettings::from_windows(&[64, 32, 32], 75.0, Predictors::Coarse).unwrap();
    assert_eq!(s.passes.last().unwrap().step, (8, 8));
    let response = |s: &MultipassSettings| {
        let (field, _) = multipass::run(&CpuEngine::new(), &a, &b, s, &corr).unwrap();
        step_response(
            &column_profile(&field, one_window_border(&field)),
            low,
            high,
            centre,
        )
    };
    let r = response(&s);
    println!("default multi-pass: {r}");
    assert!(
        r.overshoot_low <= 0.01 && r.overshoot_high <= 0.01 && r.rise_10_90 <= 24.0,
        "{r}"
    );
    // Without the re-measurement at jumps the same passes ring on both flanks.
    let ringing = response(&MultipassSettings {
        jump_threshold: 0.0,
        ..s
    });
    println!("without it: {ringing}");
    assert!(
        ringing.overshoot_low.min(ringing.overshoot_high) > 0.03,
        "{ringing}"
    );
}

#[test]
fn the_default_multipass_keeps_the_rankine_speed_ring_by_ring() {
    // DESIGN §5 at a quarter of the size: radius 256 px, 5 px at the radius.
    let (c, radius) = (512.0, 256.0);
    let flow = Flow::Rankine {
        cx: c,
        cy: c,
        radius,
        max_displacement: 5.0,
    };
    let (a, b) = render_pair(1024, 1024, &ParticleSettings::default(), &flow, 32);
    let s = MultipassSettings::from_windows(&[128, 64, 32], 50.0, Predictors::Coarse).unwrap();
    let corr = CorrelationSettings::default();
    let (field, _) = multipass::run(&CpuEngine::new(), &a, &b, &s, &corr).unwrap();
    let exact = exact_field(&flow, &field.grid);
    let border = one_window_border(&field);
    let rings = ring_speed_errors(&field, &exact, (c, c), 32.0, border);
    let mut worst = (0.0f64, 0.0);
    // From the second ring out (the first, under 0.6 px, is all noise) to where the rings
    // still fit in the image.
    let inside = rings
        .iter()
        .filter(|(r, _, _)| (32.0..c - 64.0).contains(r));
    for &(r, e, n) in inside {
        println!(
            "ring at r = {r:6.1} px ({n:4} vectors): speed {:+.3} %",
            100.0 * e
        );
        if e.abs() > worst.0.abs() {
            worst = (e, r);
        }
    }
    println!(
        "worst ring: {:+.3} % at r = {:.0}",
        100.0 * worst.0,
        worst.1
    );
    // The kink at the radius is the worst ring (docs/sharp-features.md).
    assert!(worst.0.abs() <= 0.003, "{worst:?}");
    assert!(compare(&field, &exact, border).rms <= 0.02);
}
