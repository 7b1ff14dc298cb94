//! A valid vector never claims more than its window can measure: seeded random windows,
//! shifts (within and far beyond the window), particle densities, blank and saturated regions,
//! both sub-pixel fits, circular and linear correlation. The bound is the plane's Nyquist
//! limit, half the window per axis (circular) or the window (linear): a correlation plane of
//! n samples holds the shifts −n/2 … n/2 − 1 and nothing beyond.

use crate::fixtures::Lcg;
use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::{CorrelationSettings, Engine, SubPixel};
use tecpiv::field::Status;
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::image::Image;
use tecpiv::synth::{render_pair, Flow, ParticleSettings};

/// What is painted over part of both frames.
#[derive(Clone, Copy, Debug)]
enum Spoil {
    None,
    /// Constant black.
    Blank,
    /// Constant full scale.
    Saturated,
    /// Gain of 8, clipped: particles become flat-topped plateaus.
    Clipped,
}

fn spoil(img: &mut Image, how: Spoil, x0: usize, y0: usize, w: usize, h: usize) {
    for y in y0..(y0 + h).min(img.height) {
        for x in x0..(x0 + w).min(img.width) {
            let p = &mut img.data[y * img.width + x];
            *p = match how {
                Spoil::None => *p,
                Spoil::Blank => 0.0,
                Spoil::Saturated => 255.0,
                Spoil::Clipped => (*p * 8.0).min(255.0),
            };
        }
    }
}

#[test]
fn no_valid_vector_beyond_what_its_window_can_measure() {
    let mut rng = Lcg(0x5eed_0014);
    let (mut vectors, mut valid, mut flagged_far) = (0usize, 0usize, 0usize);
    for case in 0..160 {
        let (wx, wy) = (rng.size(4, 64), rng.size(4, 64));
        let linear = case % 4 == 3;
        // Shifts up to twice the measurable limit, different in u and v, never whole.
        let reach = |w: usize| if linear { w as f64 } else { w as f64 / 2.0 };
        let u = rng.range(-2.0, 2.0) * reach(wx) + 0.37;
        let v = rng.range(-2.0, 2.0) * reach(wy) - 0.29;
        let density = [0.0005, 0.003, 0.01, 0.028, 0.08][case % 5];
        let spoiled = [Spoil::None, Spoil::Blank, Spoil::Saturated, Spoil::Clipped][(case / 5) % 4];
        let (width, height) = (3 * wx + 7, 3 * wy + 5);
        let particles = ParticleSettings {
            density,
            ..ParticleSettings::default()
        };
        let (mut a, mut b) = render_pair(
            width,
            height,
            &particles,
            &Flow::Uniform { u, v },
            case as u64,
        );
        let (sx0, sy0) = (rng.size(0, width / 2), rng.size(0, height / 2));
        for img in [&mut a, &mut b] {
            spoil(img, spoiled, sx0, sy0, width / 2, height / 2);
        }
        let grid = Grid::new(
            &GridSpec::new((wx, wy), ((wx / 2).max(1), (wy / 2).max(1))),
            width,
            height,
        )
        .unwrap();
        let settings = CorrelationSettings {
            subpixel: if case % 2 == 0 {
                SubPixel::Gauss3
            } else {
                SubPixel::Gauss2d
            },
            linear,
            ..CorrelationSettings::default()
        };
        let field = CpuEngine::with_threads(1)
            .correlate(&a, &b, &grid, &settings)
            .unwrap();
        let (lx, ly) = (reach(wx), reach(wy));
        for k in 0..field.len() {
            vectors += 1;
            let (du, dv) = (field.u[k], field.v[k]);
            let beyond = !(du.abs() as f64 <= lx && dv.abs() as f64 <= ly);
            if field.status[k] == Status::Valid {
                valid += 1;
                assert!(
                    du.is_finite() && dv.is_finite() && !beyond,
                    "case {case}: window {wx}×{wy} (linear {linear}), density {density}, \
                     {spoiled:?}, shift ({u:.2}, {v:.2}): vector {k} = ({du}, {dv}) is valid \
                     beyond ±({lx}, {ly})"
                );
            } else if beyond && du.is_finite() {
                flagged_far += 1;
            }
        }
    }
    println!("{vectors} vectors, {valid} valid, {flagged_far} far ones flagged");
    assert!(
        vectors > 1000 && valid > vectors / 10,
        "{valid} of {vectors}"
    );
}

/// The rule rejects only what cannot be measured: a well-seeded pair whose shift lies well
/// inside the window keeps its vectors, close to the truth.
#[test]
fn measurable_shifts_stay_valid_and_accurate() {
    for (w, u, v) in [(16usize, 1.3f32, -0.6f32), (32, 3.4, -2.3), (64, 5.6, 4.2)] {
        for linear in [false, true] {
            let (a, b) = render_pair(
                6 * w,
                5 * w,
                &ParticleSettings::default(),
                &Flow::Uniform {
                    u: u as f64,
                    v: v as f64,
                },
                w as u64,
            );
            let grid = Grid::new(&GridSpec::square(w, w / 2), a.width, a.height).unwrap();
            let settings = CorrelationSettings {
                linear,
                ..CorrelationSettings::default()
            };
            let field = CpuEngine::with_threads(1)
                .correlate(&a, &b, &grid, &settings)
                .unwrap();
            let good: Vec<usize> = (0..field.len())
                .filter(|&k| field.status[k] == Status::Valid)
                .collect();
            assert!(
                good.len() * 10 >= field.len() * 9,
                "window {w} (linear {linear}): {} of {} valid",
                good.len(),
                field.len()
            );
            let close = good
                .iter()
                .filter(|&&k| (field.u[k] - u).abs() < 0.5 && (field.v[k] - v).abs() < 0.5)
                .count();
            assert!(
                close * 10 >= good.len() * 9,
                "window {w} (linear {linear}): {close} of {} within 0.5 px",
                good.len()
            );
        }
    }
}
