//! Frames larger than one storage binding, forced on a small frame by a low binding limit:
//! deformation in row bands equals the whole frame's (kernel and twin), a band never reads past
//! the rows it holds, and the whole pipeline (pre-processing, multi-pass deformation,
//! correlation in chunks) gives the untiled GPU run's field and the CPU engine's.

use crate::gpu_common;
use crate::gpu_deform::{samples_of, EVERY_INTERPOLATION};
use crate::gpu_fused::worst_difference;

use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::multipass::{MultipassSettings, Predictors};
use tecpiv::correlate::CorrelationSettings;
use tecpiv::enhance::{self, EnhanceSettings};
use tecpiv::gpu::{buffers, GpuDeformer, GpuEngine};
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::kernels_cpu::deform::{self, DeformParams};
use tecpiv::pipeline::{PairSettings, Pipeline};
use tecpiv::postprocess::PostSettings;
use tecpiv::synth::{render_pair, Flow, ParticleSettings};

#[test]
fn deformation_in_bands_equals_the_whole_frame() {
    let Some(ctx) = gpu_common::context("deformation_in_bands_equals_the_whole_frame") else {
        return;
    };
    let (w, h) = (96usize, 200usize);
    let (img, _) = render_pair(
        w,
        h,
        &ParticleSettings::default(),
        &Flow::Uniform { u: 0.0, v: 0.0 },
        5,
    );
    // A 6×9 grid 16 × 20 px apart: vertical displacements up to ±7 px, more where extrapolated.
    let (gnx, gny) = (6usize, 9usize);
    let gu: Vec<f32> = (0..gnx * gny).map(|k| 0.3 * (k % 4) as f32 - 0.5).collect();
    let gv: Vec<f32> = (0..gnx * gny)
        .map(|k| 7.0 * (((k * 5) % 7) as f32 / 3.0 - 1.0))
        .collect();
    let limit = (w * 4 * 40) as u64;
    let whole = GpuDeformer::new(ctx.clone()).unwrap();
    let banded = GpuDeformer::new(ctx.clone())
        .unwrap()
        .with_binding_limit(limit);
    for interpolation in EVERY_INTERPOLATION {
        let data = samples_of(&img.data, w, h, interpolation);
        for factor in [1.0f32, -0.5] {
            let p = DeformParams::frame(
                w,
                h,
                (gnx, gny),
                (7.5, 11.0),
                (16.0, 20.0),
                factor,
                interpolation,
            );
            let bands = banded.bands(&p, &gu, &gv).unwrap();
            assert!(bands.len() >= 4, "{bands:?}");
            assert_eq!(bands[0].out.start, 0);
            assert_eq!(bands.last().unwrap().out.end, h);
            for pair in bands.windows(2) {
                assert_eq!(pair[0].out.end, pair[1].out.start);
            }
            assert!(bands
                .iter()
                .all(|b| (b.image.len() * w * 4) as u64 <= limit));
            let g_whole = whole.deform(&p, &data, &gu, &gv).unwrap();
            let g_bands = banded.deform(&p, &data, &gu, &gv).unwrap();
            // A frame already on the device: each band's rows are copied there.
            let frame = buffers::storage_init(&ctx, "frame", &data);
            let g_device = banded
                .deform_from(&p, &data, Some(&frame), &gu, &gv, Vec::new())
                .unwrap();
            let twin = deform::run_checked(&p, &data, &gu, &gv, Vec::new()).unwrap();
            let d_bands = gpu_common::max_diff(&g_bands, &g_whole);
            // The twin interpolates the predictor by axis, so its sample positions differ by
            // rounding, times this frame's intensity gradients (as in the twin's own tests).
            let scale = data.iter().fold(0.0f32, |m, x| m.max(x.abs()));
            let d_twin = gpu_common::max_diff(&g_bands, &twin) / scale;
            println!(
                "interpolation {interpolation} factor {factor}: {} bands; max |bands − whole| \
                 = {d_bands:.1e}, |bands − twin| = {d_twin:.1e} of the largest sample",
                bands.len()
            );
            assert!(d_bands <= 1e-6, "{interpolation} {factor}: {d_bands}");
            assert_eq!(g_device, g_bands);
            assert!(d_twin < 1e-4, "{interpolation} {factor}: {d_twin}");
        }
    }
    // Vertical displacements of ±30 px side by side: one row's samples span more rows than
    // the 40-row binding holds, which is an error rather than a read past the band.
    let gv: Vec<f32> = (0..gnx * gny)
        .map(|k| if k % 2 == 0 { 30.0 } else { -30.0 })
        .collect();
    let p = DeformParams::frame(
        w,
        h,
        (gnx, gny),
        (7.5, 11.0),
        (16.0, 20.0),
        1.0,
        deform::INTERP_BICUBIC,
    );
    assert!(whole.deform(&p, &img.data, &gu, &gv).is_ok());
    let e = banded.deform(&p, &img.data, &gu, &gv).unwrap_err();
    assert!(e.to_string().contains("displacement"), "{e}");
}

#[test]
fn pipeline_in_tiles_equals_untiled_and_cpu() {
    let Some(ctx) = gpu_common::context("pipeline_in_tiles_equals_untiled_and_cpu") else {
        return;
    };
    // A tall frame (lavapipe is slow) so that the bands of a 64 KiB binding hold a 64-px
    // window row: 102 rows of 160 px, at least four bands of 384 rows.
    let (w, h) = (160, 384);
    let flow = Flow::rankine((81.3, 190.6), 70.0, 3.5);
    let (a, b) = render_pair(w, h, &ParticleSettings::default(), &flow, 31);
    let limit = 64 << 10;
    let cpu = CpuEngine::new();
    for multipass in [
        None,
        Some(MultipassSettings::from_windows(&[64, 32], 50.0, Predictors::Coarse).unwrap()),
    ] {
        let settings = PairSettings {
            grid: GridSpec::square(32, 16),
            multipass: multipass.clone(),
            correlation: CorrelationSettings::default(),
            enhance: EnhanceSettings {
                steps: enhance::parse_chain("localnorm").unwrap(),
                ..Default::default()
            },
            post: PostSettings::default(),
            dt: None,
            calibration: None,
            uniform_px_per_mm: None,
        };
        let pipeline = Pipeline::new(settings).unwrap();
        let tiled = GpuEngine::from_context(ctx.clone())
            .unwrap()
            .with_binding_limit(limit);
        let untiled = GpuEngine::from_context(ctx.clone()).unwrap();
        let (ft, _) = pipeline.process(&tiled, (&a, &b)).unwrap();
        let (fu, _) = pipeline.process(&untiled, (&a, &b)).unwrap();
        let (fc, _) = pipeline.process(&cpu, (&a, &b)).unwrap();
        let grid = Grid::new(&GridSpec::square(32, 16), w, h).unwrap();
        let chunks = tiled.plan(&grid).unwrap().chunks.len();
        let (deformed, bands) = tiled.deformations();
        let d_tu = worst_difference(&ft, &fu, "tiled vs untiled");
        let d_tc = worst_difference(&ft, &fc, "tiled vs cpu");
        println!(
            "{} pass(es), {} vectors: {chunks} chunks, {deformed} frames deformed in {bands} \
             bands; max |tiled − untiled| {d_tu:.1e}, |tiled − cpu| {d_tc:.1e} px; stages {}",
            multipass.as_ref().map_or(1, |m| m.passes.len()),
            ft.len(),
            ft.stages
        );
        assert!(chunks >= 4, "{chunks} chunks");
        assert!(d_tu <= 1e-6 && d_tc < 1e-3, "{d_tu} {d_tc}");
        assert_eq!(tiled.enhancements(), 2);
        assert!(ft.stages.contains("pre:gpu") && ft.stages.contains("correlate:gpu"));
        if multipass.is_some() {
            assert!(deformed >= 1 && bands >= 4 * deformed, "{deformed} {bands}");
            assert!(ft.stages.contains("deform:gpu"), "{}", ft.stages);
            // Frame B's coefficients in 4 strips of 42 columns and 4 bands of 102 rows.
            assert!(ft.stages.contains("prefilter:gpu"), "{}", ft.stages);
            assert_eq!(tiled.prefilter_dispatches(), 8);
            assert_eq!(untiled.deformations(), (deformed, deformed));
        }
    }
}
