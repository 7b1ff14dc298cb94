//! The deformation kernel against its twin for every interpolation, on a particle frame and a
//! smooth predictor, for frame B (factor 1) and symmetric deformation (factors ∓½).

use crate::gpu_common;

use tecpiv::gpu::GpuDeformer;
use tecpiv::kernels_cpu::deform::{self, DeformParams};
use tecpiv::synth::{render_pair, Flow, ParticleSettings};

pub const EVERY_INTERPOLATION: [u32; 4] = [
    deform::INTERP_BILINEAR,
    deform::INTERP_BICUBIC,
    deform::INTERP_BSPLINE,
    deform::INTERP_BSPLINE5,
];

/// What the kernel samples for `interpolation`: the pixels, or their B-spline coefficients.
pub fn samples_of(img: &[f32], w: usize, h: usize, interpolation: u32) -> Vec<f32> {
    match interpolation {
        deform::INTERP_BSPLINE => deform::bspline_coefficients(img, w, h),
        deform::INTERP_BSPLINE5 => deform::bspline5_coefficients(img, w, h),
        _ => img.to_vec(),
    }
}

#[test]
fn deform_kernel_matches_twin() {
    let Some(ctx) = gpu_common::context("deform_kernel_matches_twin") else {
        return;
    };
    let gpu = GpuDeformer::new(ctx.clone()).unwrap();
    let (w, h) = (120, 90);
    let (img, _) = render_pair(
        w,
        h,
        &ParticleSettings::default(),
        &Flow::Uniform { u: 0.0, v: 0.0 },
        9,
    );
    // A 7×5 predictor grid starting at (10, 12), 16 px apart: a rotation-like field up to ~3 px.
    let (gnx, gny) = (7usize, 5usize);
    let mut gu = vec![0.0f32; gnx * gny];
    let mut gv = vec![0.0f32; gnx * gny];
    for j in 0..gny {
        for i in 0..gnx {
            gu[j * gnx + i] = 0.6 * (j as f32 - 2.0) + 0.13;
            gv[j * gnx + i] = -0.5 * (i as f32 - 3.0) - 0.37;
        }
    }
    for interpolation in EVERY_INTERPOLATION {
        let data = samples_of(&img.data, w, h, interpolation);
        for factor in [1.0f32, -0.5, 0.5] {
            let p = DeformParams {
                width: w as u32,
                height: h as u32,
                grid_nx: gnx as u32,
                grid_ny: gny as u32,
                grid_x0: 10.0,
                grid_y0: 12.0,
                grid_dx: 16.0,
                grid_dy: 16.0,
                factor,
                interpolation,
                row0: 0,
                rows: h as u32,
                image_row0: 0,
                image_rows: h as u32,
                _pad: [0; 2],
            };
            let g = gpu.deform(&p, &data, &gu, &gv).unwrap();
            let mut t = vec![0.0f32; w * h];
            deform::run(&p, &data, &gu, &gv, &mut t);
            let d = gpu_common::max_diff(&g, &t);
            println!("interpolation {interpolation} factor {factor}: max |gpu − twin| = {d:.2e}");
            assert!(
                d < 1e-3,
                "interpolation {interpolation} factor {factor}: {d}"
            );
        }
    }
    let bad = DeformParams {
        width: 10,
        height: 10,
        grid_nx: 2,
        grid_ny: 2,
        ..Default::default()
    };
    assert!(gpu.deform(&bad, &[0.0; 50], &[0.0; 4], &[0.0; 4]).is_err());
}
