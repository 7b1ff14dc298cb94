//! Every step of the pre-processing chain on the GPU (lavapipe in CI) against the CPU step
//! (`enhance::apply`), on seeded 16-bit and fractional frames, whole and in forced bands, and
//! the new kernels against their twins.

use crate::gpu_common;

use tecpiv::enhance::{self, EnhanceSettings};
use tecpiv::gpu::buffers;
use tecpiv::gpu::kernels::{Kernel, Pipeline};
use tecpiv::gpu::GpuEnhancer;
use tecpiv::image::Image;
use tecpiv::kernels_cpu::enhance_histogram::{self, HistogramParams, HALF_BINS};
use tecpiv::kernels_cpu::enhance_moments::{self, MomentsParams};
use tecpiv::kernels_cpu::enhance_pointwise::{self, PointwiseParams};
use tecpiv::kernels_cpu::enhance_wiener::{self, WienerParams};

const W: usize = 150;
const H: usize = 161;

/// Seeded texture on a lamp-like gradient: whole 16-bit levels, or fractional levels of a
/// normalised frame.
fn frames() -> [(&'static str, Image); 2] {
    let noise = gpu_common::seeded(W * H, 15);
    let integer: Vec<f32> = noise
        .iter()
        .enumerate()
        .map(|(i, &n)| {
            let (x, y) = ((i % W) as f32, (i / W) as f32);
            (12_000.0 + 9_000.0 * n + 60.0 * x + 4_000.0 * (y / 23.0).sin()).round()
        })
        .collect();
    let fractional = integer.iter().map(|v| v / 65_535.0 - 0.1).collect();
    [
        ("16-bit", Image::from_vec(W, H, integer).unwrap()),
        ("fractional", Image::from_vec(W, H, fractional).unwrap()),
    ]
}

/// max |gpu − cpu| relative to the largest |cpu|.
fn relative(gpu: &Image, cpu: &Image) -> f64 {
    let scale = cpu
        .data
        .iter()
        .fold(0.0f32, |m, v| m.max(v.abs()))
        .max(1e-30) as f64;
    let worst = gpu
        .data
        .iter()
        .zip(&cpu.data)
        .map(|(g, c)| (g - c).abs())
        .fold(0.0f32, f32::max) as f64;
    worst / scale
}

#[test]
fn every_step_on_the_gpu_equals_the_cpu_whole_and_in_bands() {
    let Some(ctx) = gpu_common::context("every_step_on_the_gpu_equals_the_cpu_whole_and_in_bands")
    else {
        return;
    };
    let whole = GpuEnhancer::new(ctx.clone()).unwrap();
    // Bands of 80 rows of 150 px: 3 bands without a halo, 8 for local normalisation's 30 rows.
    let banded = GpuEnhancer::new(ctx.clone())
        .unwrap()
        .with_binding_limit((W * 4 * 80) as u64);
    let chains = [
        "invert",
        "normalize",
        "background:20:4",
        "highpass:5",
        "localnorm",
        "localnorm:2:3",
        "cap",
        "cap:0.5",
        "stretch",
        "stretch:5:95",
        "wiener",
        "wiener:4",
        "clahe:32:0.01",
        "clahe:64:0.05",
        "cap:2,clahe:32:0.01,localnorm",
        "highpass:6,stretch,wiener:5,invert",
    ];
    for (name, img) in frames() {
        for chain in chains {
            let settings = EnhanceSettings {
                steps: enhance::parse_chain(chain).unwrap(),
                ..Default::default()
            };
            let cpu = enhance::apply(&img, &settings).unwrap();
            for (how, e) in [("whole", &whole), ("bands", &banded)] {
                let gpu = e.apply(&img, &settings).unwrap();
                let rel = relative(&gpu, &cpu);
                println!("{name} {chain} {how}: max |gpu − cpu| / max |cpu| = {rel:.1e}");
                assert!(rel <= 1e-4, "{name} {chain} {how}: {rel:e}");
            }
        }
    }
    // A band narrower than the step's support is refused, naming the halo.
    let narrow = GpuEnhancer::new(ctx)
        .unwrap()
        .with_binding_limit((W * 4 * 40) as u64);
    let settings = EnhanceSettings {
        steps: enhance::parse_chain("localnorm").unwrap(),
        ..Default::default()
    };
    let err = narrow
        .apply(&frames()[0].1, &settings)
        .unwrap_err()
        .to_string();
    assert!(err.contains("halo 30"), "{err}");
}

fn download_f32(ctx: &tecpiv::gpu::GpuContext, b: &wgpu::Buffer, n: usize) -> Vec<f32> {
    buffers::download(ctx, b, n).unwrap()
}

#[test]
fn chain_kernels_match_their_twins() {
    let Some(ctx) = gpu_common::context("chain_kernels_match_their_twins") else {
        return;
    };
    let img = &frames()[0].1;
    let mut data = img.data.clone();
    data[3] = f32::NAN;
    data[4] = -2.5;
    let len = data.len();
    let input = buffers::storage_init(&ctx, "data", &data);

    // Histograms of the bit patterns: exactly the twin's counts.
    let hist = Pipeline::new(&ctx, Kernel::EnhanceHistogram).unwrap();
    let p = HistogramParams {
        len: len as u32,
        mode: enhance_histogram::MODE_COARSE,
        ..Default::default()
    };
    let params = buffers::uniform(&ctx, "p", &p);
    let counts = buffers::storage(&ctx, "hist", (HALF_BINS * 4) as u64);
    hist.run_once(&ctx, &[&params, &input, &counts], len.div_ceil(256))
        .unwrap();
    let gpu: Vec<u32> = buffers::download(&ctx, &counts, HALF_BINS).unwrap();
    let mut twin = vec![0u32; HALF_BINS];
    enhance_histogram::run(&p, &data, &mut twin);
    assert_eq!(gpu, twin);

    // Moments: the twin's partial sums.
    let moments = Pipeline::new(&ctx, Kernel::EnhanceMoments).unwrap();
    let p = MomentsParams {
        len: len as u32,
        shift: 12_000.0,
        _pad: [0; 2],
    };
    let groups = len.div_ceil(enhance_moments::GROUP_VALUES);
    let params = buffers::uniform(&ctx, "p", &p);
    let partials = buffers::storage(&ctx, "partials", (groups * 16) as u64);
    moments
        .run_once(&ctx, &[&params, &input, &partials], groups)
        .unwrap();
    let gpu: Vec<[f32; 4]> = buffers::download(&ctx, &partials, groups).unwrap();
    let mut twin = vec![[0.0f32; 4]; groups];
    enhance_moments::run(&p, &data, &mut twin);
    for (g, t) in gpu.iter().zip(&twin) {
        for (a, b) in g.iter().zip(t) {
            assert!((a - b).abs() <= 1e-5 * b.abs().max(1.0), "{g:?} vs {t:?}");
        }
    }

    // Wiener, a band of rows 20..100 with output rows 30..90, both modes.
    let wiener = Pipeline::new(&ctx, Kernel::EnhanceWiener).unwrap();
    let band = &img.data[20 * W..100 * W];
    let src = buffers::storage_init(&ctx, "band", band);
    for mode in [enhance_wiener::MODE_VARIANCE, enhance_wiener::MODE_APPLY] {
        let p = WienerParams {
            width: W as u32,
            image_height: H as u32,
            band_row0: 20,
            out_row0: 10,
            out_rows: 60,
            n: 5,
            mode,
            noise: 2.0e6,
        };
        let params = buffers::uniform(&ctx, "p", &p);
        let dst = buffers::storage(&ctx, "dst", (60 * W * 4) as u64);
        wiener
            .run_once(&ctx, &[&params, &src, &dst], (60 * W).div_ceil(256))
            .unwrap();
        let gpu = download_f32(&ctx, &dst, 60 * W);
        let mut twin = vec![0.0f32; 60 * W];
        enhance_wiener::run(&p, band, &mut twin);
        for (a, b) in gpu.iter().zip(&twin) {
            assert!(
                (a - b).abs() <= 1e-5 * b.abs().max(1.0),
                "mode {mode}: {a} vs {b}"
            );
        }
    }

    // Pointwise maps, every mode, with an offset into the source.
    let pointwise = Pipeline::new(&ctx, Kernel::EnhancePointwise).unwrap();
    let aux: Vec<f32> = gpu_common::seeded(len, 4).iter().map(|v| v * 1e4).collect();
    let aux_buf = buffers::storage_init(&ctx, "aux", &aux);
    for mode in 0..4 {
        let p = PointwiseParams::new(mode, len - 7, 7, 13_000.0, 1.0 / 9_000.0);
        let params = buffers::uniform(&ctx, "p", &p);
        let dst = buffers::storage(&ctx, "dst", (len * 4) as u64);
        pointwise
            .run_once(&ctx, &[&params, &input, &aux_buf, &dst], len.div_ceil(256))
            .unwrap();
        let gpu = download_f32(&ctx, &dst, len - 7);
        let mut twin = vec![0.0f32; len - 7];
        enhance_pointwise::run(&p, &data, &aux, &mut twin);
        for (a, b) in gpu.iter().zip(&twin) {
            assert!(
                (a - b).abs() <= 1e-6 * b.abs().max(1.0) || (a.is_nan() && b.is_nan()),
                "mode {mode}: {a} vs {b}"
            );
        }
    }
}
