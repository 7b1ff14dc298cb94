// Shared by the correlation kernels (extract_windows, fft, cross_spectrum, column_spectrum,
// peak_fit, correlate_fused) and prepended to each by the kernel table (src/gpu/kernels.rs): the
// window layout of a chunk (ExtractParams), the per-window statistics that extract_windows
// writes and peak_fit reads, the plane layout of the cross spectrum kernels (SpectrumParams), complex arithmetic on vec2 (x real, y imaginary), the cross spectrum of one
// frequency, and the status codes a kernel writes (twin: src/field.rs, Status).

struct ExtractParams {
    image_width: u32,
    band_row0: u32,
    window_x: u32,
    window_y: u32,
    step_x: u32,
    step_y: u32,
    origin_x: u32,
    origin_y: u32,
    grid_nx: u32,
    first_window: u32,
    n_windows: u32,
    use_offsets: u32,
    // 0: the window size.
    plane_x: u32,
    plane_y: u32,
    // 0 top-hat, 1 Gaussian, 2 Blackman (window_weight in shaders/prelude/window.wgsl).
    weight: u32,
    _pad1: u32,
}

// Index in the chunk's band of the top-left pixel of window `local`.
fn window_top(ep: ExtractParams, local: u32) -> u32 {
    let k = ep.first_window + local;
    let c0 = ep.origin_x + (k % ep.grid_nx) * ep.step_x;
    let r0 = ep.origin_y + (k / ep.grid_nx) * ep.step_y;
    return (r0 - ep.band_row0) * ep.image_width + c0;
}

// How far frame B's window lies from frame A's in the band, for an offset o = (x, y) pixels.
fn band_shift(ep: ExtractParams, o: vec2<i32>) -> i32 {
    return o.y * i32(ep.image_width) + o.x;
}

struct SpectrumParams {
    nx: u32,
    ny: u32,
    n_windows: u32,
    _pad: u32,
}

struct WindowStats {
    mean_a: f32,
    mean_b: f32,
    var_a: f32,
    var_b: f32,
}

const STATUS_VALID: u32 = 0u;
const STATUS_NO_CORRELATION: u32 = 6u;

fn conj(a: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(a.x, -a.y);
}

fn cmul(a: vec2<f32>, b: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x);
}

// S[k] = conj(FA[k])·FB[k] with FA = (Z[k] + conj Z[−k]) / 2 and FB = (Z[k] − conj Z[−k]) / 2i.
fn cross_term(zk: vec2<f32>, zneg: vec2<f32>) -> vec2<f32> {
    let zc = conj(zneg);
    let fa = (zk + zc) * 0.5;
    let d = zk - zc;
    let fb = vec2<f32>(d.y * 0.5, -d.x * 0.5);
    return cmul(conj(fa), fb);
}
