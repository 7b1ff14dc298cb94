// The peak search and fit of one correlation plane, shared by peak_fit and correlate_fused
// (twin: src/kernels_cpu/peak_fit.rs). The kernel defines `fn value(i: u32) -> f32`, the plane's
// value at index i (row-major, zero shift at index 0, indices wrap), sets `plane_params`, and then all
// invocations call `summarize_plane`; invocation 0 alone calls `finish_peak`. The maximum (first
// index on ties), the mean, the variance about the mean and the second peak are reduced in
// workgroup memory; the fit divides the peak's 3×3 neighbourhood by the windows' overlap at each
// shift. A peak the window cannot measure (its neighbourhood crosses the aliasing edge at ±n/2,
// a higher neighbour outside the search radius, or a sub-pixel correction of a pixel or more)
// is no correlation.
//
// Compiled after shaders/prelude/correlation.wgsl (WindowStats, status codes).

struct PeakParams {
    nx: u32,
    ny: u32,
    n_windows: u32,
    subpixel: u32,
    exclusion: u32,
    max_shift: u32,
    // Window size behind each plane (linear correlation: half the plane); 0: the plane size.
    window_x: u32,
    window_y: u32,
}

struct PeakResult {
    dx: f32,
    dy: f32,
    snr: f32,
    peak_ratio: f32,
    status: u32,
    peak: f32,
    _pad0: u32,
    _pad1: u32,
}

const THREADS: u32 = 256u;
const SUBPIXEL_GAUSS2D: u32 = 1u;
const SUBPIXEL_SMOOTH: u32 = 2u;
const SMOOTH_RADIUS: u32 = 3u;
const SMOOTH_SIGMA: f32 = 1.0;
const SMOOTH_STEPS: u32 = 8u;
const MAX_SUBPIXEL: f32 = 1.0;
const LOWEST: f32 = -3.40282347e38;
const F32_MIN_POSITIVE: f32 = 1.17549435e-38;

var<workgroup> red_value: array<f32, 256>;
var<workgroup> red_index: array<u32, 256>;
var<workgroup> red_sum: array<f32, 256>;

// The parameters of the plane being fitted, set by the kernel before `summarize_plane`.
var<private> plane_params: PeakParams;

fn at(x: u32, y: u32) -> f32 {
    return value(y * plane_params.nx + x);
}

fn shift_of(i: u32, n: u32) -> i32 {
    return i32((i + n / 2u) % n) - i32(n / 2u);
}

// Largest |integer shift| whose 3-point neighbourhood stays inside −n/2 … n/2 − 1.
fn measurable_shift(n: u32) -> i32 {
    return i32(n / 2u) - 1;
}

fn circular_distance(a: u32, b: u32, n: u32) -> u32 {
    let d = max(a, b) - min(a, b);
    return min(d, n - d);
}

fn searched(x: u32, y: u32) -> bool {
    let m = i32(plane_params.max_shift);
    return m == 0 || (abs(shift_of(x, plane_params.nx)) <= m && abs(shift_of(y, plane_params.ny)) <= m);
}

fn is_finite(v: f32) -> bool {
    return (bitcast<u32>(v) & 0x7f800000u) != 0x7f800000u;
}

fn infinity() -> f32 {
    return bitcast<f32>(0x7f800000u);
}

fn not_a_number() -> f32 {
    return bitcast<f32>(0x7fc00000u);
}

// Larger value wins; on equal values the smaller index.
fn reduce_max(t: u32, v: f32, i: u32) {
    red_value[t] = v;
    red_index[t] = i;
    workgroupBarrier();
    for (var s = THREADS / 2u; s > 0u; s = s / 2u) {
        if (t < s) {
            let ov = red_value[t + s];
            let oi = red_index[t + s];
            if (ov > red_value[t] || (ov == red_value[t] && oi < red_index[t])) {
                red_value[t] = ov;
                red_index[t] = oi;
            }
        }
        workgroupBarrier();
    }
}

fn reduce_sum(t: u32, v: f32) -> f32 {
    red_sum[t] = v;
    workgroupBarrier();
    for (var s = THREADS / 2u; s > 0u; s = s / 2u) {
        if (t < s) {
            red_sum[t] = red_sum[t] + red_sum[t + s];
        }
        workgroupBarrier();
    }
    let total = red_sum[0];
    workgroupBarrier();
    return total;
}

fn is_blank(var_w: f32, mean: f32) -> bool {
    return var_w <= 1e-12 * mean * mean || var_w <= F32_MIN_POSITIVE;
}

// Three-point fit through (−1, l), (0, c), (+1, r): Gaussian when all are positive, parabolic
// otherwise.
fn three_point(l: f32, c: f32, r: f32) -> f32 {
    if (l > 0.0 && c > 0.0 && r > 0.0) {
        let ll = log(l);
        let lc = log(c);
        let lr = log(r);
        let den = ll - 2.0 * lc + lr;
        if (den < 0.0) {
            return (ll - lr) / (2.0 * den);
        }
    }
    let den = l - 2.0 * c + r;
    if (den < 0.0) {
        return (l - r) / (2.0 * den);
    }
    return 0.0;
}

fn gauss3(nb: array<array<f32, 3>, 3>) -> vec2<f32> {
    return vec2<f32>(
        three_point(nb[1][0], nb[1][1], nb[1][2]),
        three_point(nb[0][1], nb[1][1], nb[2][1]),
    );
}

// Least-squares fit of ln C over the 3×3 neighbourhood in the orthogonal basis
// (1, x, y, x² − ⅔, xy, y² − ⅔); z = 1 when the fit is usable.
fn gauss2d(nb: array<array<f32, 3>, 3>) -> vec3<f32> {
    var a1 = 0.0;
    var a2 = 0.0;
    var a3 = 0.0;
    var a4 = 0.0;
    var a5 = 0.0;
    for (var j = 0u; j < 3u; j++) {
        for (var i = 0u; i < 3u; i++) {
            let c = nb[j][i];
            if (c <= 0.0) {
                return vec3<f32>(0.0, 0.0, 0.0);
            }
            let l = log(c);
            let x = f32(i) - 1.0;
            let y = f32(j) - 1.0;
            a1 += x * l;
            a2 += y * l;
            a3 += (x * x - 2.0 / 3.0) * l;
            a4 += x * y * l;
            a5 += (y * y - 2.0 / 3.0) * l;
        }
    }
    a1 = a1 / 6.0;
    a2 = a2 / 6.0;
    a3 = a3 / 2.0;
    a4 = a4 / 4.0;
    a5 = a5 / 2.0;
    let det = 4.0 * a3 * a5 - a4 * a4;
    if (!(a3 < 0.0 && a5 < 0.0 && det > 0.0)) {
        return vec3<f32>(0.0, 0.0, 0.0);
    }
    let dx = (a4 * a2 - 2.0 * a5 * a1) / det;
    let dy = (a4 * a1 - 2.0 * a3 * a2) / det;
    if (abs(dx) <= 1.0 && abs(dy) <= 1.0) {
        return vec3<f32>(dx, dy, 1.0);
    }
    return vec3<f32>(0.0, 0.0, 0.0);
}

// g, g′ and g″ of the smoothing Gaussian at x − k for the offsets k = −3 … 3.
fn smooth_taps(x: f32) -> array<vec3<f32>, 7> {
    let inv_s2 = 1.0 / (SMOOTH_SIGMA * SMOOTH_SIGMA);
    var t: array<vec3<f32>, 7>;
    for (var k = 0u; k < 7u; k++) {
        let d = x - (f32(k) - f32(SMOOTH_RADIUS));
        let g = exp(-0.5 * d * d * inv_s2);
        t[k] = vec3<f32>(g, -d * inv_s2 * g, (d * d * inv_s2 - 1.0) * inv_s2 * g);
    }
    return t;
}

// Maximum of the 7×7 neighbourhood convolved with a Gaussian of σ = SMOOTH_SIGMA, by Newton
// steps from `start` (see smoothed_peak in the twin); z = 1 when found within one pixel.
fn smoothed_peak(nb: array<array<f32, 7>, 7>, start: vec2<f32>) -> vec3<f32> {
    var x = clamp(start.x, -0.5, 0.5);
    var y = clamp(start.y, -0.5, 0.5);
    for (var s = 0u; s < SMOOTH_STEPS; s++) {
        let tx = smooth_taps(x);
        let ty = smooth_taps(y);
        var fx = 0.0;
        var fy = 0.0;
        var fxx = 0.0;
        var fxy = 0.0;
        var fyy = 0.0;
        for (var j = 0u; j < 7u; j++) {
            var r = vec3<f32>(0.0, 0.0, 0.0);
            for (var i = 0u; i < 7u; i++) {
                let c = nb[j][i];
                r = vec3<f32>(r.x + c * tx[i].x, r.y + c * tx[i].y, r.z + c * tx[i].z);
            }
            let w = ty[j];
            fx += r.y * w.x;
            fy += r.x * w.y;
            fxx += r.z * w.x;
            fxy += r.y * w.y;
            fyy += r.x * w.z;
        }
        let det = fxx * fyy - fxy * fxy;
        if (!(fxx < 0.0 && det > 0.0)) {
            return vec3<f32>(0.0, 0.0, 0.0);
        }
        let step_x = clamp((fxy * fy - fyy * fx) / det, -0.5, 0.5);
        let step_y = clamp((fxy * fx - fxx * fy) / det, -0.5, 0.5);
        x += step_x;
        y += step_y;
        if (max(abs(step_x), abs(step_y)) < 1e-5) {
            break;
        }
    }
    if (abs(x) < MAX_SUBPIXEL && abs(y) < MAX_SUBPIXEL && is_finite(x) && is_finite(y)) {
        return vec3<f32>(x, y, 1.0);
    }
    return vec3<f32>(0.0, 0.0, 0.0);
}

// Expected overlap of the two windows at shift s along an axis of n window pixels, at least one
// pixel: fewer pixel pairs overlap at larger shifts, which would tilt the peak toward zero shift.
fn overlap(s: i32, n: u32) -> f32 {
    return max(1.0 - f32(abs(s)) / f32(n), 1.0 / f32(n));
}

fn no_correlation() -> PeakResult {
    return PeakResult(not_a_number(), not_a_number(), 0.0, 0.0, STATUS_NO_CORRELATION, 0.0, 0u, 0u);
}

// What the reductions over a plane found; the same in every invocation.
struct PlaneSummary {
    best: f32,
    best_i: u32,
    mean: f32,
    std_dev: f32,
    second: f32,
}

// Called by every invocation of the workgroup (it holds barriers).
fn summarize_plane(t: u32) -> PlaneSummary {
    let nx = plane_params.nx;
    let ny = plane_params.ny;
    let size = nx * ny;
    // Highest searched value and plane sum.
    var best = LOWEST;
    var best_i = 0xffffffffu;
    var sum = 0.0;
    for (var i = t; i < size; i += THREADS) {
        let c = value(i);
        sum += c;
        if (c > best && searched(i % nx, i / nx)) {
            best = c;
            best_i = i;
        }
    }
    reduce_max(t, best, best_i);
    best = red_value[0];
    best_i = red_index[0];
    workgroupBarrier();
    let mean = reduce_sum(t, sum) / f32(size);

    // Variance about the mean.
    var ss = 0.0;
    for (var i = t; i < size; i += THREADS) {
        let d = value(i) - mean;
        ss += d * d;
    }
    let std_dev = sqrt(max(reduce_sum(t, ss) / f32(size), 0.0));

    // Second peak: the highest 3×3 local maximum outside the exclusion square.
    let px = best_i % nx;
    let py = best_i / nx;
    let excl = plane_params.exclusion;
    var second = LOWEST;
    if (best_i != 0xffffffffu) {
        for (var i = t; i < size; i += THREADS) {
            let x = i % nx;
            let y = i / nx;
            if (circular_distance(x, px, nx) <= excl && circular_distance(y, py, ny) <= excl) {
                continue;
            }
            let c = value(i);
            if (c <= second) {
                continue;
            }
            var local_max = true;
            for (var j = 0u; j < 3u; j++) {
                for (var q = 0u; q < 3u; q++) {
                    if (at((x + nx + q - 1u) % nx, (y + ny + j - 1u) % ny) > c) {
                        local_max = false;
                    }
                }
            }
            if (local_max) {
                second = c;
            }
        }
    }
    reduce_max(t, second, 0u);
    second = red_value[0];
    workgroupBarrier();
    return PlaneSummary(best, best_i, mean, std_dev, second);
}

// The result of a summarized plane whose windows have statistics `st`: invocation 0 only.
fn finish_peak(s: PlaneSummary, st: WindowStats) -> PeakResult {
    let nx = plane_params.nx;
    let ny = plane_params.ny;
    let best = s.best;
    let best_i = s.best_i;
    let mean = s.mean;
    let std_dev = s.std_dev;
    let second = s.second;
    let px = best_i % nx;
    let py = best_i / nx;
    if (is_blank(st.var_a, st.mean_a) || is_blank(st.var_b, st.mean_b)) {
        return no_correlation();
    }
    if (!(best > 0.0) || !is_finite(best) || std_dev <= 0.0 || best_i == 0xffffffffu) {
        return no_correlation();
    }
    var peak_ratio = infinity();
    if (second > 0.0) {
        peak_ratio = best / second;
    }

    // 3×3 neighbourhood of the peak, wrapping circularly, divided by the overlap.
    let sx = shift_of(px, nx);
    let sy = shift_of(py, ny);
    if (abs(sx) > measurable_shift(nx) || abs(sy) > measurable_shift(ny)) {
        return no_correlation();
    }
    let wx = select(plane_params.window_x, nx, plane_params.window_x == 0u);
    let wy_n = select(plane_params.window_y, ny, plane_params.window_y == 0u);
    var nb: array<array<f32, 3>, 3>;
    var higher_neighbour = false;
    for (var j = 0u; j < 3u; j++) {
        let wy = overlap(sy + i32(j) - 1, wy_n);
        for (var i = 0u; i < 3u; i++) {
            let c = at((px + nx + i - 1u) % nx, (py + ny + j - 1u) % ny);
            if (c > best) {
                higher_neighbour = true;
            }
            nb[j][i] = c / (wy * overlap(sx + i32(i) - 1, wx));
        }
    }
    if (higher_neighbour) {
        return no_correlation();
    }
    var sub = gauss3(nb);
    if (plane_params.subpixel == SUBPIXEL_GAUSS2D) {
        let g = gauss2d(nb);
        if (g.z > 0.0) {
            sub = g.xy;
        }
    }
    if (plane_params.subpixel == SUBPIXEL_SMOOTH) {
        // The 7×7 neighbourhood, wrapping circularly, divided by the overlap.
        var wide: array<array<f32, 7>, 7>;
        let r = SMOOTH_RADIUS;
        for (var j = 0u; j < 7u; j++) {
            let y = (py + (r + 1u) * ny + j - r) % ny;
            let oy = overlap(sy + i32(j) - i32(r), wy_n);
            for (var i = 0u; i < 7u; i++) {
                let x = (px + (r + 1u) * nx + i - r) % nx;
                wide[j][i] = at(x, y) / (oy * overlap(sx + i32(i) - i32(r), wx));
            }
        }
        let g = smoothed_peak(wide, sub);
        if (g.z > 0.0) {
            sub = g.xy;
        }
    }
    if (!(abs(sub.x) < MAX_SUBPIXEL && abs(sub.y) < MAX_SUBPIXEL)) {
        return no_correlation();
    }
    return PeakResult(
        f32(sx) + sub.x,
        f32(sy) + sub.y,
        (best - mean) / std_dev,
        peak_ratio,
        STATUS_VALID,
        best,
        0u,
        0u,
    );
}
