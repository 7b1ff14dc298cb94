//! GPU enhancement against the CPU enhancement (`enhance::apply`) and its kernels against their
//! twins, on a synthetic particle frame with an uneven background, whole and in bands.

use crate::gpu_common;

use tecpiv::enhance::{self, Background, EnhanceSettings};
use tecpiv::gpu::buffers;
use tecpiv::gpu::enhance::GpuEnhancer;
use tecpiv::gpu::kernels::{Kernel, Pipeline};
use tecpiv::image::Image;
use tecpiv::kernels_cpu::enhance_blur::{self, BlurParams};
use tecpiv::kernels_cpu::enhance_minmax::{self, MinMaxParams};
use tecpiv::synth::{render_pair, Flow, ParticleSettings};

/// Particles on a sloping, curved background (what background subtraction is for).
fn frame(w: usize, h: usize) -> Image {
    let (mut a, _) = render_pair(
        w,
        h,
        &ParticleSettings::default(),
        &Flow::Uniform { u: 0.0, v: 0.0 },
        3,
    );
    for y in 0..h {
        for x in 0..w {
            a.data[y * w + x] += 40.0 + 0.2 * x as f32 + 30.0 * ((y as f32) / 17.0).sin();
        }
    }
    a
}

fn max_diff(a: &Image, b: &Image) -> f32 {
    gpu_common::max_diff(&a.data, &b.data)
}

#[test]
fn gpu_enhancement_equals_cpu_whole_and_in_bands() {
    let Some(ctx) = gpu_common::context("gpu_enhancement_equals_cpu_whole_and_in_bands") else {
        return;
    };
    let img = frame(150, 97);
    let all = [
        EnhanceSettings {
            invert: true,
            ..Default::default()
        },
        EnhanceSettings {
            normalize: true,
            ..Default::default()
        },
        EnhanceSettings {
            background: Some(Background {
                window: 20,
                sigma: 4.0,
            }),
            ..Default::default()
        },
        EnhanceSettings {
            invert: true,
            background: Some(Background {
                window: 31,
                sigma: 6.0,
            }),
            normalize: true,
            ..Default::default()
        },
    ];
    let whole = GpuEnhancer::new(ctx.clone()).unwrap();
    // Bands of 45 rows of 150 px including the blur's halo (10 or 15 rows): 3 to 7 bands.
    let banded = GpuEnhancer::new(ctx.clone())
        .unwrap()
        .with_binding_limit(150 * 4 * 45);
    for s in &all {
        let cpu = enhance::apply(&img, s).unwrap();
        let (lo, hi) = cpu.min_max();
        let tol = 2e-5 * (hi - lo).max(1.0);
        for (name, e) in [("whole", &whole), ("bands", &banded)] {
            let gpu = e.apply(&img, s).unwrap();
            let d = max_diff(&gpu, &cpu);
            println!("{s:?} {name}: max |gpu − cpu| = {d:.2e} (range {lo}..{hi})");
            assert!(d <= tol, "{s:?} {name}: {d} > {tol}");
        }
    }
    // Background subtraction removes the slope: far from particles the result is near zero.
    let s = &all[2];
    let out = whole.apply(&img, s).unwrap();
    let median = {
        let mut v = out.data.clone();
        v.sort_by(f32::total_cmp);
        v[v.len() / 2]
    };
    assert!(median < 5.0, "median after background subtraction {median}");
}

#[test]
fn minmax_and_blur_kernels_match_twins() {
    let Some(ctx) = gpu_common::context("minmax_and_blur_kernels_match_twins") else {
        return;
    };
    let img = frame(64, 40);
    let mut data = img.data.clone();
    data[17] = f32::NAN;
    data[300] = -12.5;
    let minmax = Pipeline::new(&ctx, Kernel::EnhanceMinMax).unwrap();
    let p = MinMaxParams {
        len: data.len() as u32,
        _pad: [0; 3],
    };
    let params = buffers::uniform(&ctx, "p", &p);
    let input = buffers::storage_init(&ctx, "data", &data);
    let range = buffers::storage_init(&ctx, "range", &enhance_minmax::EMPTY);
    minmax
        .run_once(
            &ctx,
            &[&params, &input, &range],
            data.len().div_ceil(enhance_minmax::GROUP_VALUES),
        )
        .unwrap();
    let gpu: Vec<u32> = buffers::download(&ctx, &range, 2).unwrap();
    let mut twin = enhance_minmax::EMPTY;
    enhance_minmax::run(&p, &data, &mut twin);
    assert_eq!(gpu, twin.to_vec());
    assert_eq!(enhance_minmax::decode(&twin).0, -12.5);

    // Every pass on a band of rows 5..35 with radius 6 (output rows 12..28; each pass's taps
    // loaded into workgroup memory), and on the whole frame with radius 60 (the columns'
    // tile would not fit, so their taps come from storage), 75 px wide: a partial block.
    let img = frame(75, 40);
    let w = img.width;
    for (sigma, window, band_row0, band_rows, out_row0, out_rows) in
        [(3.0, 13, 5, 30, 7, 16), (20.0, 120, 0, 40, 3, 33)]
    {
        let weights = enhance::gaussian_kernel(&Background { window, sigma });
        let band = &img.data[band_row0 * w..(band_row0 + band_rows) * w];
        let blur = Pipeline::new(&ctx, Kernel::EnhanceBlur).unwrap();
        for axis in [
            enhance_blur::AXIS_ROWS,
            enhance_blur::AXIS_COLUMNS_SUBTRACT,
            enhance_blur::AXIS_COLUMNS_HIGHPASS,
            enhance_blur::AXIS_COLUMNS,
        ] {
            let p = BlurParams {
                width: w as u32,
                image_height: img.height as u32,
                band_row0: band_row0 as u32,
                band_rows: band_rows as u32,
                out_row0: out_row0 as u32,
                out_rows: out_rows as u32,
                radius: (weights.len() / 2) as u32,
                axis,
            };
            let params = buffers::uniform(&ctx, "p", &p);
            let src = buffers::storage_init(&ctx, "src", band);
            let wb = buffers::storage_init(&ctx, "w", &weights);
            let dst = buffers::storage_init(&ctx, "dst", &vec![0.0f32; band.len()]);
            blur.run_once(
                &ctx,
                &[&params, &src, &wb, &src, &dst],
                enhance_blur::workgroups(&p),
            )
            .unwrap();
            let gpu: Vec<f32> = buffers::download(&ctx, &dst, band.len()).unwrap();
            let mut twin = vec![0.0f32; band.len()];
            enhance_blur::run(&p, band, &weights, band, &mut twin);
            let d = gpu_common::max_diff(&gpu, &twin);
            println!(
                "blur radius {}, axis {axis}: max |gpu − twin| = {d:.2e}",
                p.radius
            );
            assert!(d < 1e-3, "radius {}, axis {axis}: {d}", p.radius);
        }
    }
}
