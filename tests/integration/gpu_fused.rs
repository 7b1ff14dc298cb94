//! The fused small-window kernel: against its twin on synthetic particle windows, and in the
//! engine against the chain of five kernels and the CPU engine, for single and multi-pass runs
//! with pre-processing; the buffers the engine binds against the traffic model; the `stages`
//! attribute against what ran.

use crate::gpu_common;
use crate::gpu_preprocess::uneven_multipass_case;

use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::params::{extract_params_for, peak_params};
use tecpiv::correlate::{CorrelationSettings, Engine};
use tecpiv::field::VectorField;
use tecpiv::gpu::kernels::{Kernel, Pipeline};
use tecpiv::gpu::{buffers, GpuEngine, KernelChoice};
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::image::Image;
use tecpiv::kernels_cpu::correlate_fused::{self, FusedParams, PLANE_VALUES_OVERRIDE};
use tecpiv::kernels_cpu::fft;
use tecpiv::kernels_cpu::peak_fit::PeakResult;
use tecpiv::pipeline::Pipeline as PairPipeline;
use tecpiv::plan::traffic::{self, Kernels};
use tecpiv::synth::{render_pair, Flow, ParticleSettings};

fn rankine(width: usize, height: usize, seed: u64) -> (Image, Image) {
    let flow = Flow::rankine(
        (width as f64 / 2.0 + 0.3, height as f64 / 2.0 - 0.4),
        width.min(height) as f64 / 3.0,
        3.3,
    );
    render_pair(width, height, &ParticleSettings::default(), &flow, seed)
}

/// Largest |Δu|, |Δv| over vectors valid in both; the statuses must agree.
pub fn worst_difference(a: &VectorField, b: &VectorField, what: &str) -> f32 {
    assert_eq!(a.grid, b.grid, "{what}");
    assert_eq!(a.status, b.status, "{what}: statuses differ");
    (0..a.len())
        .filter(|&k| a.u[k].is_finite() && b.u[k].is_finite())
        .map(|k| (a.u[k] - b.u[k]).abs().max((a.v[k] - b.v[k]).abs()))
        .fold(0.0f32, f32::max)
}

#[test]
fn fused_kernel_matches_its_twin() {
    let Some(ctx) = gpu_common::context("fused_kernel_matches_its_twin") else {
        return;
    };
    let (a, b) = rankine(160, 128, 3);
    use tecpiv::correlate::WindowWeight::{Blackman, Gauss, None as TopHat};
    for &(wx, wy, shifted, window_weight) in &[
        (32, 32, false, TopHat),
        (16, 16, true, TopHat),
        (64, 16, false, TopHat),
        (32, 64, true, TopHat),
        (32, 32, true, Gauss),
        (16, 32, false, Blackman),
    ] {
        let spec = GridSpec::new((wx, wy), (wx / 2, wy / 2));
        let grid = Grid::new(&spec, a.width, a.height).unwrap();
        let n = grid.len();
        let settings = CorrelationSettings {
            window_weight,
            ..CorrelationSettings::default()
        };
        let mut p = FusedParams {
            extract: extract_params_for(&grid, &settings, 0, n, 0),
            peak: peak_params(&grid, &settings, n),
        };
        // Frame B's windows one pixel left and two up where they stay inside the frame.
        let offsets: Vec<[i32; 2]> = (0..n)
            .map(|k| {
                let (c0, r0) = grid.window_origin(k);
                if shifted && c0 >= 1 && r0 >= 2 {
                    [-1, -2]
                } else {
                    [0, 0]
                }
            })
            .collect();
        p.extract.use_offsets = u32::from(shifted);
        let pipeline = Pipeline::with_constants(
            &ctx,
            Kernel::CorrelateFused,
            &[(PLANE_VALUES_OVERRIDE, (wx * wy) as f64)],
        )
        .unwrap();
        let (tx, ty) = (fft::twiddles(wx), fft::twiddles(wy));
        let params = buffers::uniform(&ctx, "params", &p);
        let ga = buffers::storage_init(&ctx, "a", &a.data);
        let gb = buffers::storage_init(&ctx, "b", &b.data);
        let go = buffers::storage_init(&ctx, "offsets", &offsets);
        let gtx = buffers::storage_init(&ctx, "twiddles x", &tx);
        let gty = buffers::storage_init(&ctx, "twiddles y", &ty);
        let results = buffers::storage(&ctx, "results", (n * 32) as u64);
        pipeline
            .run_once(&ctx, &[&params, &ga, &gb, &go, &gtx, &gty, &results], n)
            .unwrap();
        let gpu: Vec<PeakResult> = buffers::download(&ctx, &results, n).unwrap();
        let mut twin = vec![PeakResult::default(); n];
        correlate_fused::run(&p, (&a.data, &b.data), &offsets, (&tx, &ty), &mut twin);
        let mut worst = 0.0f32;
        for (k, (g, t)) in gpu.iter().zip(&twin).enumerate() {
            assert_eq!(g.status, t.status, "{wx}×{wy} window {k}: {g:?} vs {t:?}");
            if t.status == 0 {
                worst = worst.max((g.dx - t.dx).abs()).max((g.dy - t.dy).abs());
                assert!(
                    (g.snr - t.snr).abs() <= 1e-3 * t.snr.abs(),
                    "{g:?} vs {t:?}"
                );
            }
        }
        let valid = twin.iter().filter(|t| t.status == 0).count();
        println!(
            "{wx}×{wy} (offsets {shifted}, {window_weight:?}): {valid}/{n} valid, max |kernel − twin| {worst:.1e} px"
        );
        assert!(valid * 10 >= n * 8, "{valid} of {n} valid");
        assert!(worst < 1e-4, "{wx}×{wy}: {worst}");
    }
}

#[test]
fn fused_equals_unfused_equals_cpu_in_a_single_pass() {
    let Some(ctx) = gpu_common::context("fused_equals_unfused_equals_cpu_in_a_single_pass") else {
        return;
    };
    let fused = GpuEngine::from_context(ctx.clone())
        .unwrap()
        .with_kernels(KernelChoice::Fused);
    let unfused = GpuEngine::from_context(ctx.clone())
        .unwrap()
        .with_kernels(KernelChoice::Unfused);
    // Forced into several chunks, so that bands and offsets are planned as in a large frame.
    let auto = GpuEngine::from_context(ctx)
        .unwrap()
        .with_binding_limit(96 << 10);
    let cpu = CpuEngine::new();
    let (a, b) = rankine(224, 192, 11);
    let settings = CorrelationSettings::default();
    for &(w, s) in &[(32, 16), (16, 16)] {
        let grid = Grid::new(&GridSpec::square(w, s), a.width, a.height).unwrap();
        assert_eq!(auto.kernels_for(&grid, &settings).unwrap(), Kernels::Fused);
        let ff = fused.correlate(&a, &b, &grid, &settings).unwrap();
        let fu = unfused.correlate(&a, &b, &grid, &settings).unwrap();
        let fa = auto.correlate(&a, &b, &grid, &settings).unwrap();
        let fc = cpu.correlate(&a, &b, &grid, &settings).unwrap();
        assert!(auto.plan(&grid).unwrap().chunks.len() >= 4);
        let d_fu = worst_difference(&ff, &fu, "fused vs unfused");
        let d_fc = worst_difference(&ff, &fc, "fused vs cpu");
        let d_ac = worst_difference(&fa, &fc, "fused in chunks vs cpu");
        let valid = ff.status.iter().filter(|s| s.code() == 0).count();
        println!(
            "w={w} s={s}: {valid}/{} valid; max |fused − unfused| {d_fu:.1e}, |fused − cpu| \
             {d_fc:.1e}, |chunked fused − cpu| {d_ac:.1e} px",
            ff.len()
        );
        assert!(valid * 10 >= ff.len() * 8);
        assert!(d_fu < 1e-3 && d_fc < 1e-3 && d_ac < 1e-3);
    }
    // 64² planes need 35 KiB of workgroup memory: where the device has less, auto falls back
    // to the chain and forcing the fused kernel is an error naming the limit.
    let grid = Grid::new(&GridSpec::square(64, 32), a.width, a.height).unwrap();
    let needed = correlate_fused::workgroup_bytes(64, 64);
    let has = auto.context().limits.max_compute_workgroup_storage_size as u64;
    let picked = auto.kernels_for(&grid, &settings).unwrap();
    assert_eq!(
        picked == Kernels::Fused,
        needed <= has,
        "{needed} B vs {has} B"
    );
    if needed > has {
        let e = fused.correlate(&a, &b, &grid, &settings).unwrap_err();
        assert!(e.to_string().contains("workgroup"), "{e}");
    }
    let linear = CorrelationSettings {
        linear: true,
        ..settings
    };
    let g16 = Grid::new(&GridSpec::square(16, 16), a.width, a.height).unwrap();
    assert_eq!(auto.kernels_for(&g16, &linear).unwrap(), Kernels::Unfused);
}

#[test]
fn bound_buffers_match_the_traffic_model() {
    let Some(ctx) = gpu_common::context("bound_buffers_match_the_traffic_model") else {
        return;
    };
    let (a, b) = rankine(200, 152, 5);
    let settings = CorrelationSettings::default();
    for kernels in [KernelChoice::Fused, KernelChoice::Unfused] {
        let engine = GpuEngine::from_context(ctx.clone())
            .unwrap()
            .with_kernels(kernels)
            .with_binding_limit(64 << 10);
        let grid = Grid::new(&GridSpec::square(32, 16), a.width, a.height).unwrap();
        engine.correlate(&a, &b, &grid, &settings).unwrap();
        let path = engine.kernels_for(&grid, &settings).unwrap();
        let plan = engine.plan(&grid).unwrap();
        let model = traffic::bindings(&plan, (32, 32), path);
        let bound = engine.bound_buffers(path);
        println!(
            "{path:?}: {} bindings, {} chunks",
            bound.len(),
            plan.chunks.len()
        );
        assert_eq!(bound, model, "{path:?}");
        // The modelled reads of the kernels cover every byte of the bands the engine uploads.
        let stages = traffic::correlation(&grid, &plan, path, false);
        let uploaded: u64 = plan
            .chunks
            .iter()
            .map(|c| 2 * (c.band_rows * grid.image_width * 4) as u64)
            .sum();
        assert_eq!(stages[0].host_bytes, uploaded);
        assert!(stages[1].read_bytes >= uploaded);
    }
}

#[test]
fn bound_buffers_of_the_chain_match_the_traffic_model_for_large_and_linear_planes() {
    let test = "bound_buffers_of_the_chain_match_the_traffic_model_for_large_and_linear_planes";
    let Some(ctx) = gpu_common::context(test) else {
        return;
    };
    let (a, b) = rankine(300, 280, 5);
    // (window, plane): non-square windows with their own twiddle tables per axis, and linear
    // correlation on planes twice the window.
    for (wx, wy, linear) in [(128, 64, false), (64, 256, false), (64, 32, true)] {
        let settings = CorrelationSettings {
            linear,
            ..CorrelationSettings::default()
        };
        let engine = GpuEngine::from_context(ctx.clone())
            .unwrap()
            .with_binding_limit(1 << 20);
        let grid = Grid::new(
            &GridSpec::new((wx, wy), (wx / 2, wy / 2)),
            a.width,
            a.height,
        )
        .unwrap();
        engine.correlate(&a, &b, &grid, &settings).unwrap();
        let path = engine.kernels_for(&grid, &settings).unwrap();
        assert_eq!(path, Kernels::Unfused);
        let plan = engine.plan_for(&grid, &settings).unwrap();
        let plane = if linear { (2 * wx, 2 * wy) } else { (wx, wy) };
        let bound = engine.bound_buffers(path);
        assert_eq!(
            bound,
            traffic::bindings(&plan, plane, path),
            "{wx}×{wy} linear={linear}"
        );
        // The chain binds the FFT twiddles of x only; y's go to column_spectrum.
        let tw = |kernel: &str| -> Vec<u64> {
            bound
                .iter()
                .filter(|b| b.kernel == kernel && b.binding == if kernel == "fft" { 2 } else { 3 })
                .map(|b| b.bytes)
                .collect()
        };
        assert_eq!(tw("fft"), [(plane.0 / 2 * 8) as u64]);
        assert_eq!(tw("column_spectrum"), [(plane.1 / 2 * 8) as u64]);
    }
}

#[test]
fn fused_multipass_with_preprocessing_equals_unfused_and_cpu_and_says_where_it_ran() {
    let test = "fused_multipass_with_preprocessing_equals_unfused_and_cpu_and_says_where_it_ran";
    let Some(ctx) = gpu_common::context(test) else {
        return;
    };
    let auto = GpuEngine::from_context(ctx.clone()).unwrap();
    let unfused = GpuEngine::from_context(ctx)
        .unwrap()
        .with_kernels(KernelChoice::Unfused);
    let cpu = CpuEngine::new();
    let (a, b, settings) = uneven_multipass_case("localnorm");
    let pipeline = PairPipeline::new(settings).unwrap();
    let (fa, _) = pipeline.process(&auto, (&a, &b)).unwrap();
    let (fu, _) = pipeline.process(&unfused, (&a, &b)).unwrap();
    let (fc, _) = pipeline.process(&cpu, (&a, &b)).unwrap();
    let grid32 = Grid::new(&GridSpec::square(32, 16), a.width, a.height).unwrap();
    let corr = CorrelationSettings::default();
    assert_eq!(auto.kernels_for(&grid32, &corr).unwrap(), Kernels::Fused);
    let d_fu = worst_difference(&fa, &fu, "fused vs unfused");
    let d_fc = worst_difference(&fa, &fc, "fused vs cpu");
    println!(
        "multi-pass 64→32 after localnorm, {} vectors: max |fused − unfused| {d_fu:.1e}, \
         |fused − cpu| {d_fc:.1e} px",
        fa.len()
    );
    assert!(d_fu < 1e-3 && d_fc < 1e-3);

    // What ran where: both frames pre-processed, frame B prefiltered (two passes) and
    // deformed on the device, one band each (the engine's counters), the predictor's
    // validation on the CPU.
    let (on_device, bands) = auto.deformations();
    assert!(on_device >= 2 && bands == on_device, "{on_device} {bands}");
    assert_eq!(
        auto.prefilter_dispatches(),
        2,
        "frame B's coefficients, once"
    );
    assert_eq!(auto.enhancements(), 2);
    assert_eq!(
        fa.stages,
        "pre:gpu prefilter:gpu deform:gpu correlate:gpu validate:cpu"
    );
    assert_eq!(
        fc.stages,
        "pre:cpu prefilter:cpu deform:cpu correlate:cpu validate:cpu"
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pair.nc");
    tecpiv::output::write_field(&path, &fa).unwrap();
    let back = tecpiv::output::read_fields(&path).unwrap();
    assert_eq!(back[0].stages, fa.stages);
}
