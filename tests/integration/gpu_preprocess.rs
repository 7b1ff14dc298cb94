//! A pre-processed pair on the GPU engine against the CPU engine. The chain runs on the host
//! before the frames go up (no step has a kernel yet), so the fields must agree as closely as
//! without pre-processing; the GPU enhancer refuses a chain it cannot run.

use crate::gpu_common;
use crate::preprocess_texture::{pairs, UNEVEN};

use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::multipass::{self, MultipassSettings, Predictors};
use tecpiv::correlate::CorrelationSettings;
use tecpiv::enhance::{self, EnhanceSettings};
use tecpiv::gpu::{GpuEngine, GpuEnhancer};
use tecpiv::image::Image;

fn crop(img: &Image, x0: usize, y0: usize, w: usize, h: usize) -> Image {
    let data = (y0..y0 + h)
        .flat_map(|y| img.row(y)[x0..x0 + w].to_vec())
        .collect();
    Image::from_vec(w, h, data).unwrap()
}

#[test]
fn a_pre_processed_pair_on_the_gpu_equals_the_cpu() {
    let Some(ctx) = gpu_common::context("a_pre_processed_pair_on_the_gpu_equals_the_cpu") else {
        return;
    };
    let gpu = GpuEngine::from_context(ctx.clone()).unwrap();
    let cpu = CpuEngine::new();
    let (a, b) = pairs(&UNEVEN).uneven;
    // 192 × 160 px around the shadow and the lamp's edge: 99 windows in the last pass.
    let (a, b) = (crop(&a, 320, 120, 192, 160), crop(&b, 320, 120, 192, 160));
    let settings = EnhanceSettings {
        steps: enhance::parse_chain("localnorm,cap:3").unwrap(),
        ..Default::default()
    };
    let (a, b) = (
        enhance::apply(&a, &settings).unwrap(),
        enhance::apply(&b, &settings).unwrap(),
    );
    let s = MultipassSettings::from_windows(&[64, 32], 50.0, Predictors::Coarse).unwrap();
    let corr = CorrelationSettings::default();
    let fg = multipass::run(&gpu, &a, &b, &s, &corr).unwrap().0;
    let fc = multipass::run(&cpu, &a, &b, &s, &corr).unwrap().0;
    assert_eq!(fg.provenance.engine, "gpu");
    assert_eq!(fg.grid, fc.grid);
    let worst = (0..fg.len())
        .filter(|&k| fg.status[k] == fc.status[k])
        .map(|k| (fg.u[k] - fc.u[k]).abs().max((fg.v[k] - fc.v[k]).abs()))
        .fold(0.0f32, f32::max);
    let same = (0..fg.len())
        .filter(|&k| fg.status[k] == fc.status[k])
        .count();
    println!(
        "{} vectors, {same} with the same status, max |gpu − cpu| {worst:.2e} px",
        fg.len()
    );
    assert_eq!(same, fg.len());
    assert!(worst <= 1e-3, "max difference {worst} px");

    let err = GpuEnhancer::new(ctx)
        .unwrap()
        .apply(&a, &settings)
        .unwrap_err()
        .to_string();
    assert!(err.contains("'localnorm:4:6' has no GPU kernel"), "{err}");
}
