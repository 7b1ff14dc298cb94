// Reading the window pairs of a chunk, shared by extract_windows and correlate_fused and
// compiled after shaders/prelude/correlation.wgsl (ExtractParams). Each of those kernels binds
// `image_a`, `image_b` (the chunk's bands of both frames) and `offsets` (frame B's offset per
// window, read only when the chunk has offsets).

// Where window `local` lies in the bands: frame A's top-left pixel and frame B's shift from it.
struct WindowAt {
    top: u32,
    shift: i32,
}

fn window_at(ep: ExtractParams, local: u32) -> WindowAt {
    var shift = 0i;
    if (ep.use_offsets == 1u) {
        shift = band_shift(ep, offsets[local]);
    }
    return WindowAt(window_top(ep, local), shift);
}

// Frame A's and frame B's value at row r, column c of the window.
fn pixel_pair(ep: ExtractParams, w: WindowAt, r: u32, c: u32) -> vec2<f32> {
    let p = w.top + r * ep.image_width + c;
    return vec2<f32>(image_a[p], image_b[u32(i32(p) + w.shift)]);
}

// Weight of pixel i of n along one axis of a window (twin: extract_windows::axis_weight):
// 1 for top-hat windows, a Gaussian of σ n/4 (kind 1) or a Blackman window (kind 2).
fn axis_weight(kind: u32, i: u32, n: u32) -> f32 {
    let x = (f32(i) + 0.5) / f32(n);
    if (kind == 1u) {
        let t = 4.0 * (x - 0.5);
        return exp(-0.5 * t * t);
    }
    if (kind == 2u) {
        let a = 6.2831855 * x;
        return 0.42 - 0.5 * cos(a) + 0.08 * cos(2.0 * a);
    }
    return 1.0;
}

// Weight of pixel (r, c) of the window: the product of its row's and its column's.
fn pixel_weight(ep: ExtractParams, r: u32, c: u32) -> f32 {
    return axis_weight(ep.weight, r, ep.window_y) * axis_weight(ep.weight, c, ep.window_x);
}

// Sum of the window's weights (the window's size for top-hat windows), summed in pixel order
// along each axis as the twin does.
fn weight_sum(ep: ExtractParams) -> f32 {
    var sx = 0.0;
    for (var c = 0u; c < ep.window_x; c++) {
        sx += axis_weight(ep.weight, c, ep.window_x);
    }
    var sy = 0.0;
    for (var r = 0u; r < ep.window_y; r++) {
        sy += axis_weight(ep.weight, r, ep.window_y);
    }
    return sx * sy;
}
