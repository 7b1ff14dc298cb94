//! Multi-pass correlation with window deformation on the GPU engine against the CPU engine: the
//! frames are deformed by the deformation kernel on the device, and the fields agree.

use crate::gpu_common;

use tecpiv::accuracy::{compare, one_window_border};
use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::hart::HartCorrection;
use tecpiv::correlate::multipass::{self, Deformation, Interpolation, MultipassSettings};
use tecpiv::correlate::{CorrelationSettings, Engine, WindowWeight};
use tecpiv::gpu::GpuEngine;
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::synth::{exact_field, render_pair, Flow, ParticleSettings};

/// The GPU engine on the shared device and a CPU engine, or `None` without a device.
fn engines(test: &str) -> Option<(GpuEngine, CpuEngine)> {
    let ctx = gpu_common::context(test)?;
    Some((GpuEngine::from_context(ctx).unwrap(), CpuEngine::new()))
}

#[test]
fn gpu_multipass_matches_cpu_multipass_on_a_rankine_vortex() {
    let Some((gpu, cpu)) = engines("gpu_multipass_matches_cpu_multipass_on_a_rankine_vortex")
    else {
        return;
    };
    // A small vortex (lavapipe is slow): 256², radius 96 px, 4 px at most.
    let flow = Flow::rankine((128.0, 128.0), 96.0, 4.0);
    let (a, b) = render_pair(256, 256, &ParticleSettings::default(), &flow, 17);
    let corr = CorrelationSettings::default();
    let grid = Grid::new(&GridSpec::square(32, 16), a.width, a.height).unwrap();
    let single = cpu.correlate(&a, &b, &grid, &corr).unwrap();
    let e1 = compare(
        &single,
        &exact_field(&flow, &grid),
        one_window_border(&single),
    );
    println!("single pass w=32 (cpu): {e1}");
    for (deformation, interpolation, window_weight) in [
        (
            Deformation::Symmetric,
            Interpolation::Bspline,
            WindowWeight::None,
        ),
        (
            Deformation::SecondFrame,
            Interpolation::Bicubic,
            WindowWeight::None,
        ),
        (
            Deformation::SecondFrame,
            Interpolation::Bspline,
            WindowWeight::Gauss,
        ),
        (
            Deformation::SecondFrame,
            Interpolation::Bspline,
            WindowWeight::Blackman,
        ),
    ] {
        let mut s = MultipassSettings::from_windows(&[64, 32], 50.0, multipass::Predictors::Coarse)
            .unwrap();
        s.deformation = deformation;
        s.interpolation = interpolation;
        s.window_weight = window_weight;
        if window_weight != WindowWeight::None {
            // A weighted final window scatters more than the unweighted coarser one even on
            // this clean vortex, which opens the noise gate (docs/noise.md), and the 5 × 5
            // correction then spans most of the 15 × 15 grid: the weighted kernels are
            // compared without the noise methods.
            s.hart = HartCorrection::Off;
            s.predictor_denoise = 0.0;
        }
        let before = gpu.deformations();
        let (fg, rg) = multipass::run(&gpu, &a, &b, &s, &corr).unwrap();
        let after = gpu.deformations();
        let (fc, rc) = multipass::run(&cpu, &a, &b, &s, &corr).unwrap();
        assert_eq!(fg.provenance.engine, "gpu");
        assert_eq!(fc.provenance.engine, "cpu");

        // Every refinement pass deformed its frames on the device, none on the host.
        let refinements = rg.len() - 1;
        let per_pass = if deformation == Deformation::Symmetric {
            2
        } else {
            1
        };
        assert_eq!(after.0 - before.0, refinements * per_pass, "{rg:?}");
        assert_eq!(after.1 - before.1, after.0 - before.0, "one band per frame");
        assert_eq!(rg.len(), rc.len(), "same repetitions: {rg:?} vs {rc:?}");

        assert_eq!(fg.grid, fc.grid);
        assert_eq!(fg.status, fc.status, "{deformation:?}: statuses differ");
        let mut worst = 0.0f32;
        for k in 0..fg.len() {
            worst = worst
                .max((fg.u[k] - fc.u[k]).abs())
                .max((fg.v[k] - fc.v[k]).abs());
        }
        let exact = exact_field(&flow, &fg.grid);
        let border = one_window_border(&fg);
        let (eg, ec) = (compare(&fg, &exact, border), compare(&fc, &exact, border));
        println!(
            "{deformation:?}/{interpolation:?}/{window_weight:?}: max |gpu − cpu| = {worst:.2e} px; \
             gpu {eg}; cpu {ec}; {} deformations on the device",
            after.0 - before.0
        );
        assert!(worst < 2e-3, "{deformation:?}: max difference {worst}");
        assert!((eg.rms - ec.rms).abs() < 1e-3);
        assert!(
            eg.rms < e1.rms && eg.invalid == 0,
            "GPU multi-pass RMS {} vs single pass {}",
            eg.rms,
            e1.rms
        );
    }
}

#[test]
fn gpu_multipass_re_measures_a_fault_as_the_cpu_does() {
    let Some((gpu, cpu)) = engines("gpu_multipass_re_measures_a_fault_as_the_cpu_does") else {
        return;
    };
    // A 3-px step across a small pair: the strips along the trace are correlated again with
    // offset windows on grids that start inside the frame.
    let flow = Flow::Fault {
        cx: 96.3,
        cy: 64.0,
        angle_rad: 0.0,
        width: 0.0,
        slip_left: -1.2,
        slip_right: 1.8,
    };
    let (a, b) = render_pair(192, 128, &ParticleSettings::default(), &flow, 23);
    let corr = CorrelationSettings::default();
    let s = MultipassSettings::from_windows(&[64, 32, 32], 75.0, multipass::Predictors::Coarse)
        .unwrap();
    let (fg, _) = multipass::run(&gpu, &a, &b, &s, &corr).unwrap();
    let (fc, _) = multipass::run(&cpu, &a, &b, &s, &corr).unwrap();
    assert_eq!(fg.status, fc.status);
    let worst = (0..fg.len()).fold(0.0f32, |w, k| {
        w.max((fg.u[k] - fc.u[k]).abs())
            .max((fg.v[k] - fc.v[k]).abs())
    });
    println!("fault: max |gpu − cpu| = {worst:.2e} px");
    assert!(worst < 1e-3, "{worst}");
    // The vectors next to the trace hold either side's slip, not a ramp's.
    let g = fg.grid;
    let iy = g.ny / 2;
    let left = (0..g.nx).filter(|&ix| g.x(ix) < 96.3 - 24.0 && g.x(ix) > 40.0);
    for ix in left {
        let v = fg.v[fg.index(ix, iy)];
        assert!((v + 1.2).abs() < 0.15, "x = {}: {v}", g.x(ix));
    }
}
