// Grey-level maps of one value (and its companion in `aux`) at a time, for the steps whose
// frame statistics the host has already reduced (twin: src/kernels_cpu/enhance_pointwise.rs).
//
// mode 0 square:     dst[i] = s²                       (local variance of local normalisation)
// mode 1 divide std: dst[i] = s / sqrt(max(aux, 0) + a), 0 where that is not positive
// mode 2 cap:        dst[i] = min(s, a)
// mode 3 stretch:    dst[i] = clamp((s − a) · b, 0, 1)
// with s = src[src_offset + i] and aux = aux[i].

struct PointwiseParams {
    len: u32,
    mode: u32,
    src_offset: u32,
    _pad0: u32,
    a: f32,
    b: f32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> params: PointwiseParams;
@group(0) @binding(1) var<storage, read> src: array<f32>;
@group(0) @binding(2) var<storage, read> aux: array<f32>;
@group(0) @binding(3) var<storage, read_write> dst: array<f32>;

const MODE_SQUARE: u32 = 0u;
const MODE_DIVIDE_STD: u32 = 1u;
const MODE_CAP: u32 = 2u;

@compute @workgroup_size(256)
fn main(inv: Invocation) {
    let i = pixel_of(inv);
    if (i >= params.len) {
        return;
    }
    let s = src[params.src_offset + i];
    if (params.mode == MODE_SQUARE) {
        dst[i] = s * s;
    } else if (params.mode == MODE_DIVIDE_STD) {
        let d = max(aux[i], 0.0) + params.a;
        var out = 0.0;
        if (d > 0.0) {
            out = s / sqrt(d);
        }
        dst[i] = out;
    } else if (params.mode == MODE_CAP) {
        dst[i] = min(s, params.a);
    } else {
        dst[i] = clamp((s - params.a) * params.b, 0.0, 1.0);
    }
}
