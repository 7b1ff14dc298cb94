// Partial sums of a frame (or band), one vec4 per workgroup, which the host adds in f64
// (twin: src/kernels_cpu/enhance_moments.rs): (count of finite values, Σ (v − shift),
// Σ (v − shift)², count of values that are not whole numbers, non-finite ones included).
// A shift near the mean keeps the f32 sums of squares free of cancellation.

struct MomentsParams {
    len: u32,
    shift: f32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> params: MomentsParams;
@group(0) @binding(1) var<storage, read> data: array<f32>;
@group(0) @binding(2) var<storage, read_write> partials: array<vec4<f32>>;

const PER_THREAD: u32 = 16u;
var<workgroup> sums: array<vec4<f32>, 256>;

@compute @workgroup_size(256)
fn main(inv: Invocation) {
    let group = group_of(inv);
    let t = inv.t;
    let start = group * THREADS * PER_THREAD;
    var acc = vec4<f32>(0.0);
    for (var j = 0u; j < PER_THREAD; j++) {
        let i = start + j * THREADS + t;
        if (i < params.len) {
            let v = data[i];
            if (is_finite(v)) {
                let d = v - params.shift;
                acc += vec4<f32>(1.0, d, d * d, select(1.0, 0.0, v == floor(v)));
            } else {
                acc.w += 1.0;
            }
        }
    }
    sums[t] = acc;
    workgroupBarrier();
    for (var s = THREADS / 2u; s > 0u; s = s / 2u) {
        if (t < s) {
            sums[t] += sums[t + s];
        }
        workgroupBarrier();
    }
    if (t == 0u) {
        partials[group] = sums[0];
    }
}
