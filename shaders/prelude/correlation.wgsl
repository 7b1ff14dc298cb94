// Shared by the correlation kernels (extract_windows, fft, cross_spectrum, peak_fit) and
// prepended to each by the kernel table (src/gpu/kernels.rs): the per-window statistics that
// extract_windows writes and peak_fit reads, complex arithmetic on vec2 (x real, y imaginary),
// and the status codes a kernel writes (twin: src/field.rs, Status).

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

