//! The B-spline prefilter kernel against its twin, for the cubic and quintic splines, on a
//! frame that fits one binding and on one forced into column strips and row bands.

use crate::gpu_common;

use tecpiv::gpu::GpuPrefilter;
use tecpiv::kernels_cpu::bspline_prefilter::{self, PrefilterParams, AXIS_COLUMNS, AXIS_ROWS};
use tecpiv::synth::{render_pair, Flow, ParticleSettings};

#[test]
fn prefilter_kernel_matches_twin_whole_and_in_strips() {
    let Some(ctx) = gpu_common::context("prefilter_kernel_matches_twin_whole_and_in_strips") else {
        return;
    };
    // Sizes that leave partial strips, groups and bands.
    let (w, h) = (150, 97);
    let (img, _) = render_pair(
        w,
        h,
        &ParticleSettings::default(),
        &Flow::Uniform { u: 0.0, v: 0.0 },
        13,
    );
    let whole = GpuPrefilter::new(ctx.clone()).unwrap();
    // 40 rows or 61 columns per binding: 3 strips and 3 bands.
    let limit = (w * 40 * 4) as u64;
    let split = GpuPrefilter::new(ctx.clone())
        .unwrap()
        .with_binding_limit(limit);
    let scale = img.data.iter().fold(0.0f32, |m, x| m.max(x.abs()));
    for degree in [3, 5] {
        let twin = if degree == 3 {
            bspline_prefilter::bspline_coefficients(&img.data, w, h)
        } else {
            bspline_prefilter::bspline5_coefficients(&img.data, w, h)
        };
        // The twin's dispatches, one per axis, give the same coefficients.
        let mut passes = img.data.clone();
        for axis in [AXIS_COLUMNS, AXIS_ROWS] {
            bspline_prefilter::run(&PrefilterParams::new(w, h, axis, degree), &mut passes);
        }
        assert!(passes == twin, "degree {degree}");
        let before = split.dispatches();
        let g = whole.coefficients(&img.data, w, h, degree).unwrap();
        let s = split.coefficients(&img.data, w, h, degree).unwrap();
        let (d_whole, d_split) = (
            gpu_common::max_diff(&g, &twin) / scale,
            gpu_common::max_diff(&s, &twin) / scale,
        );
        println!(
            "degree {degree}: max |gpu − twin| = {d_whole:.1e}, in {} dispatches {d_split:.1e} \
             of the largest pixel",
            split.dispatches() - before
        );
        assert_eq!(split.dispatches() - before, 6);
        assert!(d_whole < 1e-5 && d_split < 1e-5, "{d_whole} {d_split}");
    }
    // A binding smaller than one column is an error.
    let tiny = GpuPrefilter::new(ctx).unwrap().with_binding_limit(64);
    assert!(tiny.coefficients(&img.data, w, h, 3).is_err());
    assert!(whole.coefficients(&img.data[1..], w, h, 3).is_err());
}
