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
