// Shared by the enhancement kernels (enhance_*) and prepended to each by the kernel table
// (src/gpu/kernels.rs) after shaders/prelude/invocation.wgsl: the pixel of an invocation of a
// 256-wide workgroup, and the order-preserving u32 key of an f32 that range and histogram
// sweeps compare (twin: src/kernels_cpu/enhance_minmax.rs, key and value).

const THREADS: u32 = 256u;

fn pixel_of(inv: Invocation) -> u32 {
    return group_of(inv) * THREADS + inv.t;
}

fn key(v: f32) -> u32 {
    let b = bitcast<u32>(v);
    if ((b & 0x80000000u) != 0u) {
        return ~b;
    }
    return b | 0x80000000u;
}

fn value(k: u32) -> f32 {
    if ((k & 0x80000000u) != 0u) {
        return bitcast<f32>(k & 0x7fffffffu);
    }
    return bitcast<f32>(~k);
}

fn is_nan(v: f32) -> bool {
    return (bitcast<u32>(v) & 0x7fffffffu) > 0x7f800000u;
}

fn is_finite(v: f32) -> bool {
    return (bitcast<u32>(v) & 0x7f800000u) != 0x7f800000u;
}

