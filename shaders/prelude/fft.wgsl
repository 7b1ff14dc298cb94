// Shared by the kernels that transform lines in workgroup memory (fft, column_spectrum) and
// prepended to each by the kernel table (src/gpu/kernels.rs): mixed radix-4/2 Stockham stages
// over the lines held in `buf` (twin: transform_line in src/kernels_cpu/fft.rs). A radix-2
// stage first when log2 n is odd (sub-transforms of one value need no twiddles), then radix-4
// stages, one 4-point butterfly per invocation and stage where the lines hold 512 values:
// ceil(log2 n / 2) barriers. Unnormalised in both directions. Twiddles W_n^q = exp(-2πi q / n),
// q < n/2, come from the host (f64-exact) in the kernel's `twiddles`; W_n^(q + n/2) = -W_n^q;
// the inverse conjugates them.
//
// Compiled after shaders/prelude/correlation.wgsl (cmul).

// Values of the lines a workgroup transforms, at most (8 KiB in two halves: within what the
// engine asks of every device).
const GROUP_VALUES: u32 = 512u;
const FFT_THREADS: u32 = 128u;
// Two halves of GROUP_VALUES each: a stage reads one half and writes the other.
var<workgroup> buf: array<vec2<f32>, 1024>;

// W_n^q for q < n from the table of q < n/2, conjugated for the inverse.
fn twiddle(q: u32, n: u32, inverse: bool) -> vec2<f32> {
    let half = n / 2u;
    var w: vec2<f32>;
    if (q < half) {
        w = twiddles[q];
    } else {
        w = -twiddles[q - half];
    }
    if (inverse) {
        w.y = -w.y;
    }
    return w;
}

// d · (∓i): the odd-odd term of the 4-point DFT.
fn rot(d: vec2<f32>, inverse: bool) -> vec2<f32> {
    if (inverse) {
        return vec2<f32>(-d.y, d.x);
    }
    return vec2<f32>(d.y, -d.x);
}

// Transforms the GROUP_VALUES / n lines of n values lying at buf[start + line * n] (written
// before a barrier); returns the half the result lies in, after a barrier. Called in uniform
// control flow.
fn fft_stages(t: u32, n: u32, inverse: bool, start: u32) -> u32 {
    let half = n / 2u;
    let quarter = n / 4u;
    var src = start;
    var ns = 1u;
    if ((countTrailingZeros(n) & 1u) == 1u) {
        let dst = GROUP_VALUES - src;
        for (var m = 0u; m < GROUP_VALUES / (2u * FFT_THREADS); m++) {
            let b = t + m * FFT_THREADS;
            let row = (b / half) * n;
            let j = b % half;
            let v0 = buf[src + row + j];
            let v1 = buf[src + row + j + half];
            buf[dst + row + 2u * j] = v0 + v1;
            buf[dst + row + 2u * j + 1u] = v0 - v1;
        }
        src = dst;
        ns = 2u;
        workgroupBarrier();
    }
    // GROUP_VALUES / 4 butterflies: one per invocation.
    let row = (t / quarter) * n;
    let j = t % quarter;
    while (ns < n) {
        let dst = GROUP_VALUES - src;
        let stride = n / (4u * ns);
        let k = j & (ns - 1u);
        let v0 = buf[src + row + j];
        let v1 = cmul(buf[src + row + j + quarter], twiddle(k * stride, n, inverse));
        let v2 = cmul(buf[src + row + j + 2u * quarter], twiddle(2u * k * stride, n, inverse));
        let v3 = cmul(buf[src + row + j + 3u * quarter], twiddle(3u * k * stride, n, inverse));
        let a0 = v0 + v2;
        let a1 = v0 - v2;
        let a2 = v1 + v3;
        let a3 = rot(v1 - v3, inverse);
        let d = dst + row + (j / ns) * 4u * ns + k;
        buf[d] = a0 + a2;
        buf[d + ns] = a1 + a3;
        buf[d + 2u * ns] = a0 - a2;
        buf[d + 3u * ns] = a1 - a3;
        src = dst;
        ns = ns * 4u;
        workgroupBarrier();
    }
    return src;
}
