// Smallest and largest value of a frame (or band), NaN ignored (twin:
// src/kernels_cpu/enhance_minmax.rs). Floats are mapped to order-preserving u32 keys so that
// workgroups can combine their results with atomicMin / atomicMax, band after band, without a
// host round trip. `range` starts as (0xffffffff, 0), i.e. empty.

struct MinMaxParams {
    len: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> params: MinMaxParams;
@group(0) @binding(1) var<storage, read> data: array<f32>;
@group(0) @binding(2) var<storage, read_write> range: array<atomic<u32>, 2>;

const PER_THREAD: u32 = 16u;
var<workgroup> lo_keys: array<u32, 256>;
var<workgroup> hi_keys: array<u32, 256>;

@compute @workgroup_size(256)
fn main(inv: Invocation) {
    let group = group_of(inv);
    let t = inv.t;
    let start = group * THREADS * PER_THREAD;
    var lo = 0xffffffffu;
    var hi = 0u;
    for (var j = 0u; j < PER_THREAD; j++) {
        let i = start + j * THREADS + t;
        if (i < params.len) {
            let v = data[i];
            if (!is_nan(v)) {
                let k = key(v);
                lo = min(lo, k);
                hi = max(hi, k);
            }
        }
    }
    lo_keys[t] = lo;
    hi_keys[t] = hi;
    workgroupBarrier();
    for (var s = THREADS / 2u; s > 0u; s = s / 2u) {
        if (t < s) {
            lo_keys[t] = min(lo_keys[t], lo_keys[t + s]);
            hi_keys[t] = max(hi_keys[t], hi_keys[t + s]);
        }
        workgroupBarrier();
    }
    if (t == 0u) {
        atomicMin(&range[0], lo_keys[0]);
        atomicMax(&range[1], hi_keys[0]);
    }
}
