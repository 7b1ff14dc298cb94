//! The FFT kernel against its twin (itself checked against a direct DFT) on seeded inputs.

use crate::gpu_common;

use tecpiv::gpu::fft::fft2d;
use tecpiv::gpu::kernels::{Kernel, Pipeline};
use tecpiv::kernels_cpu::{fft, Complex32};

fn seeded_complex(len: usize, seed: u64) -> Vec<Complex32> {
    let v = gpu_common::seeded(2 * len, seed);
    v.chunks_exact(2)
        .map(|p| Complex32::new(p[0], p[1]))
        .collect()
}

#[test]
fn fft_kernel_matches_twin_for_all_sizes() {
    let Some(ctx) = gpu_common::context("fft_kernel_matches_twin_for_all_sizes") else {
        return;
    };
    let pipeline = Pipeline::new(&ctx, Kernel::Fft).unwrap();
    let sizes = [
        (16, 16, 5),
        (32, 32, 3),
        (64, 64, 2),
        (128, 128, 1),
        (256, 256, 1),
        (16, 64, 3),
        (128, 32, 2),
    ];
    for &(nx, ny, windows) in &sizes {
        let x = seeded_complex(nx * ny * windows, (nx * 7 + ny) as u64);
        for inverse in [false, true] {
            let gpu = fft2d(&ctx, &pipeline, &x, nx, ny, inverse).unwrap();
            let mut twin = x.clone();
            fft::fft2d(&mut twin, nx, ny, windows, inverse);
            let scale = twin.iter().map(|c| c.norm()).fold(0.0, f32::max);
            let err = gpu_common::max_diff(&gpu, &twin);
            println!("{nx}×{ny}×{windows} inverse={inverse}: max |gpu − twin| = {err:.2e} (max |X| {scale:.1})");
            assert!(
                err <= 2e-6 * scale,
                "{nx}×{ny} inverse={inverse}: {err} vs scale {scale}"
            );
        }
    }
}

#[test]
fn fft_kernel_and_twin_match_a_direct_dft_at_128_and_256() {
    let Some(ctx) = gpu_common::context("fft_kernel_and_twin_match_a_direct_dft_at_128_and_256")
    else {
        return;
    };
    let pipeline = Pipeline::new(&ctx, Kernel::Fft).unwrap();
    // Odd log2 (128: one radix-2 stage), even (256: radix-4 only), non-square and mixed.
    for &(nx, ny) in &[(128, 128), (256, 256), (256, 128), (128, 16), (32, 256)] {
        let x = seeded_complex(nx * ny, (nx + 3 * ny) as u64);
        for inverse in [false, true] {
            let gpu = fft2d(&ctx, &pipeline, &x, nx, ny, inverse).unwrap();
            let mut twin = x.clone();
            fft::fft2d(&mut twin, nx, ny, 1, inverse);
            let direct = fft::direct_dft2d(&x, nx, ny, inverse);
            let err = |v: &[Complex32]| {
                v.iter()
                    .zip(&direct)
                    .map(|(g, e)| (g.re as f64 - e[0]).hypot(g.im as f64 - e[1]))
                    .fold(0.0, f64::max)
            };
            let (eg, et) = (err(&gpu), err(&twin));
            // Inputs in [-0.5, 0.5): |X| ~ sqrt(N)/2; f32 rounding over log2 N stages.
            let bound = 4e-7 * ((nx * ny) as f64).sqrt() * ((nx * ny) as f64).log2();
            println!("{nx}×{ny} inverse={inverse}: |gpu − dft| {eg:.2e}, |twin − dft| {et:.2e}, bound {bound:.2e}");
            assert!(eg <= bound && et <= bound, "{nx}×{ny} inverse={inverse}");
        }
    }
}

#[test]
fn fft_kernel_round_trip_and_impulse() {
    let Some(ctx) = gpu_common::context("fft_kernel_round_trip_and_impulse") else {
        return;
    };
    let pipeline = Pipeline::new(&ctx, Kernel::Fft).unwrap();
    let (nx, ny) = (64, 32);
    // A shifted impulse has the spectrum exp(−2πi (kx·x0/nx + ky·y0/ny)), known exactly.
    let (x0, y0) = (5usize, 3usize);
    let mut x = vec![Complex32::new(0.0, 0.0); nx * ny];
    x[y0 * nx + x0] = Complex32::new(1.0, 0.0);
    let spec = fft2d(&ctx, &pipeline, &x, nx, ny, false).unwrap();
    for ky in 0..ny {
        for kx in 0..nx {
            let a = -2.0
                * std::f64::consts::PI
                * ((kx * x0) as f64 / nx as f64 + (ky * y0) as f64 / ny as f64);
            let e = Complex32::new(a.cos() as f32, a.sin() as f32);
            assert!((spec[ky * nx + kx] - e).norm() < 1e-5, "({kx},{ky})");
        }
    }
    let back = fft2d(&ctx, &pipeline, &spec, nx, ny, true).unwrap();
    for (i, v) in back.iter().enumerate() {
        let e = if i == y0 * nx + x0 {
            (nx * ny) as f32
        } else {
            0.0
        };
        assert!((v.re - e).abs() < 1e-3 && v.im.abs() < 1e-3, "{i}: {v}");
    }
}

#[test]
fn unsupported_size_is_an_error() {
    let Some(ctx) = gpu_common::context("unsupported_size_is_an_error") else {
        return;
    };
    let pipeline = Pipeline::new(&ctx, Kernel::Fft).unwrap();
    let x = vec![Complex32::new(0.0, 0.0); 48 * 48];
    let e = fft2d(&ctx, &pipeline, &x, 48, 48, false).unwrap_err();
    assert!(e.to_string().contains("power-of-two"), "{e}");
}
