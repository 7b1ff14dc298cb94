// The recursive B-spline prefilter (Unser 1999; mirror boundaries) along one axis of a frame,
// in place: the gain of all poles, then per pole a causal pass started from a truncated mirror
// sum and an anticausal pass (twin: src/kernels_cpu/bspline_prefilter.rs). One invocation per
// line: a column (axis 0; neighbouring invocations read neighbouring pixels) or a row.

struct PrefilterParams {
    width: u32,
    height: u32,
    axis: u32,
    n_poles: u32,
    gain: f32,
    pole0: f32,
    pole1: f32,
    reach0: u32,
    reach1: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> params: PrefilterParams;
@group(0) @binding(1) var<storage, read_write> data: array<f32>;

const AXIS_COLUMNS: u32 = 0u;
const AXIS_ROWS: u32 = 1u;

@compute @workgroup_size(256)
fn main(inv: Invocation) {
    let line = group_of(inv) * 256u + inv.t;
    var n = params.height;
    var lines = params.width;
    var base = line;
    var stride = params.width;
    if (params.axis == AXIS_ROWS) {
        n = params.width;
        lines = params.height;
        base = line * params.width;
        stride = 1u;
    }
    if (line >= lines || n < 2u) {
        return;
    }
    for (var k = 0u; k < n; k++) {
        data[base + k * stride] *= params.gain;
    }
    for (var p = 0u; p < params.n_poles; p++) {
        let z = select(params.pole0, params.pole1, p == 1u);
        let horizon = min(n, select(params.reach0, params.reach1, p == 1u));
        // Causal initialisation with a truncated mirror sum.
        var first = data[base];
        var zn = z;
        for (var k = 1u; k < horizon; k++) {
            first += zn * data[base + k * stride];
            zn *= z;
        }
        data[base] = first;
        var prev = first;
        for (var k = 1u; k < n; k++) {
            let i = base + k * stride;
            prev = data[i] + z * prev;
            data[i] = prev;
        }
        let edge = z / (z * z - 1.0);
        let last = base + (n - 1u) * stride;
        var next = edge * (z * data[last - stride] + data[last]);
        data[last] = next;
        for (var k = n - 1u; k > 0u; k--) {
            let i = base + (k - 1u) * stride;
            next = z * (next - data[i]);
            data[i] = next;
        }
    }
}
