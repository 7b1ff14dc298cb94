// The whole correlation of small windows in one dispatch (twin:
// src/kernels_cpu/correlate_fused.rs): per workgroup one window of the chunk is cut out of both
// bands and mean-subtracted as z = a + i·b, transformed, turned into its cross spectrum,
// transformed back and fitted, all in workgroup memory; only the window's PeakResult reaches
// device memory. Same values as extract_windows → fft → cross_spectrum → fft → peak_fit, except
// that each window's cross spectrum is inverted alone (S + i·0) instead of two to a plane.
//
// The plane (PLANE_VALUES = nx·ny complex values, set per pipeline, at most MAX_PLANE_VALUES)
// lives in workgroup memory with the peak search's reduction arrays: 8·nx·ny + 3 KiB, so 32²
// needs 11 KiB (within WebGPU's guaranteed 16 KiB) and 64² 35 KiB; the host picks this kernel
// only where the device allows that much. The FFT is shaders/fft.wgsl's radix-2 Stockham with the
// same twiddles and butterflies, done in place: each invocation reads the inputs of its
// butterflies into registers, the workgroup waits, then writes the outputs. No subgroup
// operations: the reductions are a small share of the work and need no subgroup size.
//
// Compiled after shaders/prelude/correlation.wgsl (ExtractParams, WindowStats, cmul,
// cross_term, status codes), shaders/prelude/window.wgsl (window_at, pixel_pair) and
// shaders/prelude/peak.wgsl (PeakParams, PeakResult, THREADS,
// reduce_sum, summarize_plane, finish_peak).

struct FusedParams {
    extract: ExtractParams,
    peak: PeakParams,
}

@group(0) @binding(0) var<uniform> params: FusedParams;
@group(0) @binding(1) var<storage, read> image_a: array<f32>;
@group(0) @binding(2) var<storage, read> image_b: array<f32>;
@group(0) @binding(3) var<storage, read> offsets: array<vec2<i32>>;
@group(0) @binding(4) var<storage, read> twiddles_x: array<vec2<f32>>;
@group(0) @binding(5) var<storage, read> twiddles_y: array<vec2<f32>>;
@group(0) @binding(6) var<storage, read_write> results: array<PeakResult>;

const MAX_PLANE_VALUES: u32 = 4096u;
// Plane values one invocation holds across a barrier: MAX_PLANE_VALUES / THREADS.
const PER_THREAD: u32 = 16u;
override PLANE_VALUES: u32 = 4096u;

var<workgroup> plane: array<vec2<f32>, PLANE_VALUES>;

// The correlation plane, for the peak search: the real part after the inverse transform.
fn value(i: u32) -> f32 {
    return plane[i].x;
}

// Window `local` of both frames, each minus its (weighted) mean and weighted, into the plane as a + i·b; its statistics
// (f32 sums reduced as extract_windows reduces them).
fn extract(t: u32, local: u32) -> WindowStats {
    let ep = params.extract;
    let wx = ep.window_x;
    let size = wx * ep.window_y;
    let w = window_at(ep, local);
    var sum = vec2<f32>(0.0, 0.0);
    for (var i = t; i < size; i += THREADS) {
        let v = pixel_pair(ep, w, i / wx, i % wx);
        plane[i] = v;
        sum += pixel_weight(ep, i / wx, i % wx) * v;
    }
    let mean = vec2<f32>(reduce_sum(t, sum.x), reduce_sum(t, sum.y)) / weight_sum(ep);
    var ss = vec2<f32>(0.0, 0.0);
    for (var i = t; i < size; i += THREADS) {
        let d = pixel_weight(ep, i / wx, i % wx) * (plane[i] - mean);
        ss += d * d;
        plane[i] = d;
    }
    let var_ab = vec2<f32>(reduce_sum(t, ss.x), reduce_sum(t, ss.y)) / f32(size);
    return WindowStats(mean.x, mean.y, var_ab.x, var_ab.y);
}

// Index of element `pos` of line `line`: rows are lines along x, columns lines along y.
fn plane_index(along_rows: bool, line: u32, pos: u32) -> u32 {
    let nx = params.peak.nx;
    return select(pos * nx + line, line * nx + pos, along_rows);
}

fn twiddle(along_rows: bool, q: u32) -> vec2<f32> {
    if (along_rows) {
        return twiddles_x[q];
    }
    return twiddles_y[q];
}

// Every line of the plane along one axis, unnormalised, as shaders/fft.wgsl transforms it.
fn fft_axis(t: u32, along_rows: bool, inverse: bool) {
    let nx = params.peak.nx;
    let ny = params.peak.ny;
    let n = select(ny, nx, along_rows);
    let log2n = countTrailingZeros(n);
    let half = n / 2u;
    let butterflies = nx * ny / 2u;
    var out: array<vec2<f32>, PER_THREAD>;
    var dst: array<u32, PER_THREAD>;
    for (var st = 0u; st < log2n; st++) {
        let ns = 1u << st;
        workgroupBarrier();
        for (var m = 0u; m < PER_THREAD / 2u; m++) {
            let b = t + m * THREADS;
            if (b < butterflies) {
                let line = b / half;
                let j = b % half;
                let k = j & (ns - 1u);
                var w = twiddle(along_rows, k << (log2n - 1u - st));
                if (inverse) {
                    w.y = -w.y;
                }
                let v0 = plane[plane_index(along_rows, line, j)];
                let v1 = cmul(plane[plane_index(along_rows, line, j + half)], w);
                let d = ((j >> st) << (st + 1u)) + k;
                out[2u * m] = v0 + v1;
                out[2u * m + 1u] = v0 - v1;
                dst[2u * m] = plane_index(along_rows, line, d);
                dst[2u * m + 1u] = plane_index(along_rows, line, d + ns);
            }
        }
        workgroupBarrier();
        for (var m = 0u; m < PER_THREAD; m++) {
            if (t + (m / 2u) * THREADS < butterflies) {
                plane[dst[m]] = out[m];
            }
        }
    }
}

fn fft2d(t: u32, inverse: bool) {
    fft_axis(t, true, inverse);
    fft_axis(t, false, inverse);
}

// The spectrum Z of a + i·b becomes the cross spectrum S = conj(FA)·FB of the window.
fn cross_spectrum(t: u32) {
    let nx = params.peak.nx;
    let ny = params.peak.ny;
    let size = nx * ny;
    var s: array<vec2<f32>, PER_THREAD>;
    workgroupBarrier();
    for (var m = 0u; m < PER_THREAD; m++) {
        let i = t + m * THREADS;
        if (i < size) {
            let ky = i / nx;
            let kx = i % nx;
            let neg = ((ny - ky) % ny) * nx + (nx - kx) % nx;
            s[m] = cross_term(plane[i], plane[neg]);
        }
    }
    workgroupBarrier();
    for (var m = 0u; m < PER_THREAD; m++) {
        let i = t + m * THREADS;
        if (i < size) {
            plane[i] = s[m];
        }
    }
}

@compute @workgroup_size(256)
fn main(inv: Invocation) {
    let t = inv.t;
    let local = group_of(inv);
    if (local >= params.extract.n_windows) {
        return;
    }
    let st = extract(t, local);
    fft2d(t, false);
    cross_spectrum(t);
    fft2d(t, true);
    plane_params = params.peak;
    workgroupBarrier();
    let summary = summarize_plane(t);
    if (t == 0u) {
        results[local] = finish_peak(summary, st);
    }
}
