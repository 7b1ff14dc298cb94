// Cuts window pairs out of frames A and B, subtracts each window's (weighted) mean, multiplies
// it by its weighting window (none, Gaussian or Blackman) and packs them as one
// complex plane z = a + i·b (twin: src/kernels_cpu/extract_windows.rs). With `use_offsets`,
// frame B's window `local` is shifted by `offsets[local]` pixels; the host guarantees every
// shifted window lies inside the band. Each window is written into the top-left corner of a
// plane of plane_x × plane_y (twice the window for linear correlation) whose rest is zero.
//
// One workgroup per window: the sums are reduced in workgroup memory, first for the means, then
// for the variances about them (two passes, so f32 keeps its precision).
//
// Compiled after shaders/prelude/correlation.wgsl (ExtractParams, WindowStats, conj, cmul, status
// codes) and shaders/prelude/window.wgsl (window_at, pixel_pair).

@group(0) @binding(0) var<uniform> params: ExtractParams;
@group(0) @binding(1) var<storage, read> image_a: array<f32>;
@group(0) @binding(2) var<storage, read> image_b: array<f32>;
@group(0) @binding(3) var<storage, read_write> windows: array<vec2<f32>>;
@group(0) @binding(4) var<storage, read_write> stats: array<WindowStats>;
@group(0) @binding(5) var<storage, read> offsets: array<vec2<i32>>;

const THREADS: u32 = 256u;
var<workgroup> partial: array<vec2<f32>, 256>;

// Sum over the workgroup of each invocation's `v`; every invocation gets the total.
fn reduce(t: u32, v: vec2<f32>) -> vec2<f32> {
    partial[t] = v;
    workgroupBarrier();
    for (var s = THREADS / 2u; s > 0u; s = s / 2u) {
        if (t < s) {
            partial[t] = partial[t] + partial[t + s];
        }
        workgroupBarrier();
    }
    let total = partial[0];
    workgroupBarrier();
    return total;
}

@compute @workgroup_size(256)
fn main(inv: Invocation) {
    let t = inv.t;
    let local = group_of(inv);
    if (local >= params.n_windows) {
        return;
    }
    let wx = params.window_x;
    let size = wx * params.window_y;
    let w = window_at(params, local);

    // Weighted means (plain ones for top-hat windows, whose weights are all 1).
    var sum = vec2<f32>(0.0, 0.0);
    for (var i = t; i < size; i += THREADS) {
        sum += pixel_weight(params, i / wx, i % wx) * pixel_pair(params, w, i / wx, i % wx);
    }
    let mean = reduce(t, sum) / weight_sum(params);

    let px = max(params.plane_x, wx);
    let py = max(params.plane_y, params.window_y);
    let out = local * px * py;
    var ss = vec2<f32>(0.0, 0.0);
    for (var i = t; i < px * py; i += THREADS) {
        let r = i / px;
        let c = i % px;
        var d = vec2<f32>(0.0, 0.0);
        if (r < params.window_y && c < wx) {
            d = pixel_weight(params, r, c) * (pixel_pair(params, w, r, c) - mean);
            ss += d * d;
        }
        windows[out + i] = d;
    }
    let var_ab = reduce(t, ss) / f32(size);
    if (t == 0u) {
        stats[local] = WindowStats(mean.x, mean.y, var_ab.x, var_ab.y);
    }
}
