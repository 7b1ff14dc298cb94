//! Multi-pass correlation with window deformation on the GPU engine against the CPU engine: the
//! frames are deformed by the deformation kernel on the device, and the fields agree.

use crate::gpu_common;

use tecpiv::accuracy::{compare, one_window_border};
use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::multipass::{self, Deformation, Interpolation, MultipassSettings};
use tecpiv::correlate::{CorrelationSettings, Engine};
use tecpiv::gpu::GpuEngine;
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::synth::{exact_field, render_pair, Flow, ParticleSettings};

#[test]
fn gpu_multipass_matches_cpu_multipass_on_a_rankine_vortex() {
    let Some(ctx) = gpu_common::context("gpu_multipass_matches_cpu_multipass_on_a_rankine_vortex")
    else {
        return;
    };
    let gpu = GpuEngine::from_context(ctx).unwrap();
    let cpu = CpuEngine::new();
    // A small vortex (lavapipe is slow): 256², radius 96 px, 4 px at most.
    let flow = Flow::Rankine {
        cx: 128.0,
        cy: 128.0,
        radius: 96.0,
        max_displacement: 4.0,
    };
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
    for (deformation, interpolation) in [
        (Deformation::Symmetric, Interpolation::Bspline),
        (Deformation::SecondFrame, Interpolation::Bicubic),
    ] {
        let mut s = MultipassSettings::from_windows(&[64, 32], 50.0, multipass::Predictors::Coarse)
            .unwrap();
        s.deformation = deformation;
        s.interpolation = interpolation;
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
        assert_eq!(after.1, before.1, "no frame deformed on the host");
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
            "{deformation:?}/{interpolation:?}: max |gpu − cpu| = {worst:.2e} px; \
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
