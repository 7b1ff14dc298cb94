//! A pre-processed pair through the production pipeline on the GPU engine (the chain on the
//! device) against the CPU engine (the chain on the host): the fields agree within 1e-3 px with
//! every vector of the same status, and both frames were enhanced on the device.

use crate::gpu_common;
use crate::preprocess_texture::{pairs, UNEVEN};

use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::correlate::multipass::{MultipassSettings, Predictors};
use tecpiv::correlate::CorrelationSettings;
use tecpiv::enhance::{self, EnhanceSettings};
use tecpiv::field::VectorField;
use tecpiv::gpu::GpuEngine;
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::image::Image;
use tecpiv::pipeline::{PairSettings, Pipeline};
use tecpiv::postprocess::PostSettings;

pub fn crop(img: &Image, x0: usize, y0: usize, w: usize, h: usize) -> Image {
    let data = (y0..y0 + h)
        .flat_map(|y| img.row(y)[x0..x0 + w].to_vec())
        .collect();
    Image::from_vec(w, h, data).unwrap()
}

/// The unevenly lit real-texture pair cropped to 192 × 160 px around the shadow and the lamp's
/// edge (99 windows in the last pass), with `--pre chain --passes 64,32` settings.
pub fn uneven_multipass_case(chain: &str) -> (Image, Image, PairSettings) {
    let (a, b) = pairs(&UNEVEN).uneven;
    let (a, b) = (crop(&a, 320, 120, 192, 160), crop(&b, 320, 120, 192, 160));
    let settings = PairSettings {
        grid: GridSpec::square(32, 16),
        multipass: Some(
            MultipassSettings::from_windows(&[64, 32], 50.0, Predictors::Coarse).unwrap(),
        ),
        correlation: CorrelationSettings::default(),
        enhance: EnhanceSettings {
            steps: enhance::parse_chain(chain).unwrap(),
            ..Default::default()
        },
        post: PostSettings::default(),
        dt: None,
        calibration: None,
        uniform_px_per_mm: None,
    };
    (a, b, settings)
}

/// `--pre chain --passes 64,32` on the GPU and the CPU engine.
fn gpu_equals_cpu(test: &str, chain: &str) {
    let Some(ctx) = gpu_common::context(test) else {
        return;
    };
    let gpu = GpuEngine::from_context(ctx).unwrap();
    let cpu = CpuEngine::new();
    let (a, b, settings) = uneven_multipass_case(chain);
    let pipeline = Pipeline::new(settings).unwrap();
    let (fg, _) = pipeline.process(&gpu, (&a, &b)).unwrap();
    let (fc, _) = pipeline.process(&cpu, (&a, &b)).unwrap();
    assert_eq!(fg.provenance.engine, "gpu");
    assert_eq!(gpu.enhancements(), 2, "both frames enhanced on the device");
    let (on_device, _) = gpu.frame_reads();
    assert!(
        on_device >= 2,
        "the first pass read both frames where the chain left them"
    );
    assert_fields_agree(chain, &fg, &fc);
}

/// The same vectors, each with the same status and within 1e-3 px.
fn assert_fields_agree(chain: &str, fg: &VectorField, fc: &VectorField) {
    assert_eq!(fg.grid, fc.grid);
    let same = (0..fg.len())
        .filter(|&k| fg.status[k] == fc.status[k])
        .count();
    let worst = (0..fg.len())
        .filter(|&k| fg.status[k] == fc.status[k])
        .map(|k| (fg.u[k] - fc.u[k]).abs().max((fg.v[k] - fc.v[k]).abs()))
        .fold(0.0f32, f32::max);
    println!(
        "--pre {chain}: {} vectors, {same} with the same status, max |gpu − cpu| {worst:.2e} px",
        fg.len()
    );
    assert_eq!(same, fg.len());
    assert!(worst <= 1e-3, "max difference {worst} px");
}

/// A single pass after `--pre localnorm`: the correlation reads both frames on the device,
/// where the chain left them, and uploads no frame; also when a small window budget splits
/// the pair into chunks whose bands start at other rows.
#[test]
fn a_single_pass_after_the_chain_uploads_no_frame() {
    let Some(ctx) = gpu_common::context("a_single_pass_after_the_chain_uploads_no_frame") else {
        return;
    };
    let (a, b, mut settings) = uneven_multipass_case("localnorm");
    settings.multipass = None;
    let grid = Grid::new(&settings.grid, a.width, a.height).unwrap();
    let correlation = settings.correlation;
    let pipeline = Pipeline::new(settings).unwrap();
    let (fc, _) = pipeline.process(&CpuEngine::new(), (&a, &b)).unwrap();
    for budget in [None, Some(1u64 << 16)] {
        let mut gpu = GpuEngine::from_context(ctx.clone()).unwrap();
        if let Some(bytes) = budget {
            gpu = gpu.with_window_budget(bytes);
        }
        let chunks = gpu.plan_for(&grid, &correlation).unwrap().chunks.len();
        assert!(budget.is_none() || chunks >= 4, "{chunks} chunks");
        let (fg, _) = pipeline.process(&gpu, (&a, &b)).unwrap();
        let (on_device, uploaded) = gpu.frame_reads();
        assert!(on_device >= 2, "{on_device} frames read on the device");
        assert_eq!(uploaded, 0, "no frame went up after the chain");
        assert_fields_agree(&format!("localnorm, one pass, {chunks} chunks"), &fg, &fc);
    }
}

#[test]
fn a_localnorm_pair_on_the_gpu_equals_the_cpu() {
    gpu_equals_cpu("a_localnorm_pair_on_the_gpu_equals_the_cpu", "localnorm");
}

#[test]
fn a_clahe_and_cap_pair_on_the_gpu_equals_the_cpu() {
    gpu_equals_cpu(
        "a_clahe_and_cap_pair_on_the_gpu_equals_the_cpu",
        "cap:2,clahe:64:0.01",
    );
}

/// `tecpiv piv --backend gpu --pre localnorm --passes 64,32` against `--backend cpu` on the same
/// PNG pair: the command line reaches the device chain (the engine it reports is the GPU) and
/// the fields agree as through the library.
#[test]
fn tecpiv_piv_with_pre_on_the_gpu_equals_the_cpu() {
    let Some(_ctx) = gpu_common::context("tecpiv_piv_with_pre_on_the_gpu_equals_the_cpu") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = pairs(&UNEVEN).uneven;
    for (name, img) in [("a.png", &a), ("b.png", &b)] {
        let img = crop(img, 320, 120, 192, 160);
        image::GrayImage::from_fn(192, 160, |x, y| {
            image::Luma([img.get(x as usize, y as usize) as u8])
        })
        .save(dir.path().join(name))
        .unwrap();
    }
    let run = |backend: &str| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_tecpiv"))
            .current_dir(dir.path())
            .args(["piv", "a.png", "b.png", "-o", &format!("{backend}.csv")])
            .args([
                "--backend",
                backend,
                "--pre",
                "localnorm",
                "--passes",
                "64,32",
            ])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "{backend}: {stderr}");
        assert!(stderr.contains(&format!("engine: {backend}")), "{stderr}");
        tecpiv::output::read_field(&dir.path().join(format!("{backend}.csv"))).unwrap()
    };
    let (fg, fc) = (run("gpu"), run("cpu"));
    assert_eq!(fg.len(), fc.len());
    assert_eq!(fg.status, fc.status);
    let worst = (0..fg.len())
        .map(|k| (fg.u[k] - fc.u[k]).abs().max((fg.v[k] - fc.v[k]).abs()))
        .fold(0.0f32, f32::max);
    println!(
        "tecpiv piv --pre localnorm: {} vectors, max |gpu − cpu| {worst:.2e} px",
        fg.len()
    );
    assert!(worst <= 1e-3, "max difference {worst} px");
}
