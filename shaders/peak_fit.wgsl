// Finds each window's correlation peak, its quality (SNR, peak ratio) and its sub-pixel
// position (twin: src/kernels_cpu/peak_fit.rs).
//
// Planes come packed two per complex plane: window k is the real part of plane k / 2 when k is
// even, the imaginary part when k is odd. Zero shift sits at index 0 and indices wrap, so index
// i of an axis of n samples is the shift ((i + n/2) mod n) − n/2. One workgroup per window; the
// search and fit are shaders/prelude/peak.wgsl's.
//
// Compiled after shaders/prelude/correlation.wgsl (WindowStats, conj, cmul, status codes) and
// shaders/prelude/peak.wgsl (PeakParams, PeakResult, summarize_plane, finish_peak).

@group(0) @binding(0) var<uniform> params: PeakParams;
@group(0) @binding(1) var<storage, read> planes: array<vec2<f32>>;
@group(0) @binding(2) var<storage, read> stats: array<WindowStats>;
@group(0) @binding(3) var<storage, read_write> results: array<PeakResult>;

var<private> plane_base: u32;
var<private> imaginary: bool;

fn value(i: u32) -> f32 {
    let c = planes[plane_base + i];
    return select(c.x, c.y, imaginary);
}

@compute @workgroup_size(256)
fn main(inv: Invocation) {
    let k = group_of(inv);
    if (k >= params.n_windows) {
        return;
    }
    plane_params = params;
    plane_base = (k / 2u) * params.nx * params.ny;
    imaginary = (k % 2u) == 1u;
    let summary = summarize_plane(inv.t);
    if (inv.t != 0u) {
        return;
    }
    results[k] = finish_peak(summary, stats[k]);
}
