// v → (v − offset) · scale in place, with offset and scale taken from the frame's range as
// found by enhance_minmax (twin: src/kernels_cpu/enhance_affine.rs): inversion
// (offset = min + max, scale = −1, i.e. v → min + max − v) or normalisation to [0, 1]
// (offset = min, scale = 1 / (max − min), 0 for a constant frame).

struct AffineParams {
    len: u32,
    mode: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> params: AffineParams;
@group(0) @binding(1) var<storage, read_write> data: array<f32>;
@group(0) @binding(2) var<storage, read> range: array<u32, 2>;

const MODE_INVERT: u32 = 0u;

@compute @workgroup_size(256)
fn main(inv: Invocation) {
    let i = pixel_of(inv);
    if (i >= params.len) {
        return;
    }
    var lo = 0.0;
    var hi = 0.0;
    if (range[0] <= range[1]) {
        lo = value(range[0]);
        hi = value(range[1]);
    }
    var offset = lo + hi;
    var scale = -1.0;
    if (params.mode != MODE_INVERT) {
        offset = lo;
        scale = 0.0;
        if (hi > lo) {
            scale = 1.0 / (hi - lo);
        }
    }
    data[i] = (data[i] - offset) * scale;
}
