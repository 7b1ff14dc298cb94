// Histograms of the exact bit patterns of a frame's finite values, for exact order statistics
// in two passes (twin: src/kernels_cpu/enhance_histogram.rs). Values are mapped to
// order-preserving u32 keys (as enhance_minmax does).
//
// mode 0 coarse: hist[key >> 16] += 1
// mode 1 fine:   for the first j with key >> 16 == prefix[j]: hist[j · 65536 + (key & 0xffff)] += 1
// Non-finite values are not counted.

struct HistogramParams {
    len: u32,
    mode: u32,
    _pad0: u32,
    _pad1: u32,
    prefix: vec4<u32>,
}

@group(0) @binding(0) var<uniform> params: HistogramParams;
@group(0) @binding(1) var<storage, read> data: array<f32>;
@group(0) @binding(2) var<storage, read_write> hist: array<atomic<u32>>;

const MODE_COARSE: u32 = 0u;
const HALF_BINS: u32 = 65536u;

@compute @workgroup_size(256)
fn main(inv: Invocation) {
    let i = pixel_of(inv);
    if (i >= params.len) {
        return;
    }
    let v = data[i];
    if ((bitcast<u32>(v) & 0x7f800000u) == 0x7f800000u) {
        return;
    }
    let k = key(v);
    if (params.mode == MODE_COARSE) {
        atomicAdd(&hist[k >> 16u], 1u);
        return;
    }
    for (var j = 0u; j < 4u; j++) {
        if ((k >> 16u) == params.prefix[j]) {
            atomicAdd(&hist[j * HALF_BINS + (k & 0xffffu)], 1u);
            return;
        }
    }
}
