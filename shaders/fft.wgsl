// Batched 1-D FFT along the rows or the columns of many windows (twin: src/kernels_cpu/fft.rs).
//
// One workgroup transforms 512 complex values, i.e. 512 / n lines of length n (n a power of
// two, 16..=256), with the stages of shaders/prelude/fft.wgsl. Two passes (rows, then columns)
// make a 2-D transform.
//
// Line g of the batch starts at (g / lines_per_window) * window_len + (g % lines_per_window) *
// line_step and its elements are elem_stride apart: rows have (ny, nx, 1), columns (nx, 1, nx).
//
// Compiled after shaders/prelude/correlation.wgsl and shaders/prelude/fft.wgsl.

struct Params {
    n: u32,
    log2n: u32,
    lines: u32,
    lines_per_window: u32,
    line_step: u32,
    elem_stride: u32,
    window_len: u32,
    inverse: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> data: array<vec2<f32>>;
@group(0) @binding(2) var<storage, read> twiddles: array<vec2<f32>>;

fn line_base(g: u32) -> u32 {
    return (g / params.lines_per_window) * params.window_len
        + (g % params.lines_per_window) * params.line_step;
}

// Line within the group and position within the line of the e-th value a group moves.
// Along rows consecutive invocations walk along a line; along columns they walk across lines,
// so that neighbouring invocations touch neighbouring addresses either way.
fn slot(e: u32, n: u32, lines_per_group: u32) -> vec2<u32> {
    if (params.elem_stride == 1u) {
        return vec2<u32>(e / n, e % n);
    }
    return vec2<u32>(e % lines_per_group, e / lines_per_group);
}

@compute @workgroup_size(128)
fn main(inv: Invocation) {
    let t = inv.t;
    let n = params.n;
    let lines_per_group = GROUP_VALUES / n;
    let group = group_of(inv);
    let first_line = group * lines_per_group;
    if (first_line >= params.lines) {
        return;
    }

    for (var i = 0u; i < GROUP_VALUES / FFT_THREADS; i++) {
        let e = t + i * FFT_THREADS;
        let s = slot(e, n, lines_per_group);
        let g = first_line + s.x;
        var v = vec2<f32>(0.0, 0.0);
        if (g < params.lines) {
            v = data[line_base(g) + s.y * params.elem_stride];
        }
        buf[s.x * n + s.y] = v;
    }
    workgroupBarrier();

    let src = fft_stages(t, n, params.inverse != 0u, 0u);

    for (var i = 0u; i < GROUP_VALUES / FFT_THREADS; i++) {
        let e = t + i * FFT_THREADS;
        let s = slot(e, n, lines_per_group);
        let g = first_line + s.x;
        if (g < params.lines) {
            data[line_base(g) + s.y * params.elem_stride] = buf[src + s.x * n + s.y];
        }
    }
}
