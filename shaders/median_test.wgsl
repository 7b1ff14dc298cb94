// One pass of the normalised median test over a vector grid, in two dispatches (twin:
// src/kernels_cpu/median_test.rs). Stage 0 writes each valid vector's normalised residual
// |x − median| / (median absolute deviation + ε) of its valid neighbours (centre excluded; the
// neighbourhood grows by up to two rings while it has fewer than three), combined over u and v;
// stage 1 rejects the failing vectors that score highest among the failing vectors of their
// neighbourhood and counts them at counts[iteration]. One invocation per vector; f32 throughout
// (the twin keeps the residuals in f64).

struct MedianParams {
    nx: u32,
    ny: u32,
    radius: u32,
    combine: u32,
    epsilon: f32,
    threshold: f32,
    stage: u32,
    iteration: u32,
}

@group(0) @binding(0) var<uniform> params: MedianParams;
@group(0) @binding(1) var<storage, read> u: array<f32>;
@group(0) @binding(2) var<storage, read> v: array<f32>;
@group(0) @binding(3) var<storage, read_write> status: array<u32>;
@group(0) @binding(4) var<storage, read_write> score: array<f32>;
@group(0) @binding(5) var<storage, read_write> counts: array<atomic<u32>>;

const VALID: u32 = 1u;
const REJECTED: u32 = 2u;
const UNTESTED: f32 = -1.0;
const COMBINE_NORM: u32 = 1u;
const MIN_NEIGHBOURS: u32 = 3u;
const MAX_GROWTH: u32 = 2u;
const MAX_NEIGHBOURS: u32 = 120u;
const THREADS: u32 = 64u;

var<private> nu: array<f32, MAX_NEIGHBOURS>;
var<private> nv: array<f32, MAX_NEIGHBOURS>;
var<private> scratch: array<f32, MAX_NEIGHBOURS>;

// Sorts the first n values of `values` by insertion and returns their median (the mean of the
// two middle ones for an even count).
fn sorted_median(values: ptr<private, array<f32, MAX_NEIGHBOURS>>, n: u32) -> f32 {
    for (var i = 1u; i < n; i++) {
        let x = (*values)[i];
        var j = i;
        while (j > 0u && (*values)[j - 1u] > x) {
            (*values)[j] = (*values)[j - 1u];
            j--;
        }
        (*values)[j] = x;
    }
    let mid = n / 2u;
    if (n % 2u == 1u) {
        return (*values)[mid];
    }
    return 0.5 * ((*values)[mid - 1u] + (*values)[mid]);
}

// |x − median| / (median absolute deviation + ε) of the first n values of `neighbours`.
fn residual(x: f32, neighbours: ptr<private, array<f32, MAX_NEIGHBOURS>>, n: u32) -> f32 {
    let med = sorted_median(neighbours, n);
    for (var i = 0u; i < n; i++) {
        scratch[i] = abs((*neighbours)[i] - med);
    }
    let spread = sorted_median(&scratch, n);
    return abs(x - med) / (spread + params.epsilon);
}

// The block of vectors within r of vector k, clipped to the grid: (x0, y0, x1, y1), the ends
// exclusive.
fn block(k: u32, r: u32) -> vec4<u32> {
    let ix = k % params.nx;
    let iy = k / params.nx;
    return vec4<u32>(
        select(0u, ix - r, ix >= r),
        select(0u, iy - r, iy >= r),
        min(ix + r + 1u, params.nx),
        min(iy + r + 1u, params.ny),
    );
}

fn score_of(k: u32) -> f32 {
    if (status[k] != VALID) {
        return UNTESTED;
    }
    var n = 0u;
    for (var r = params.radius; r <= params.radius + MAX_GROWTH; r++) {
        n = 0u;
        let b = block(k, r);
        for (var jy = b.y; jy < b.w; jy++) {
            for (var jx = b.x; jx < b.z; jx++) {
                let j = jy * params.nx + jx;
                if (j != k && status[j] == VALID && n < MAX_NEIGHBOURS) {
                    nu[n] = u[j];
                    nv[n] = v[j];
                    n++;
                }
            }
        }
        if (n >= MIN_NEIGHBOURS) {
            break;
        }
    }
    if (n < MIN_NEIGHBOURS) {
        return UNTESTED;
    }
    let ru = residual(u[k], &nu, n);
    let rv = residual(v[k], &nv, n);
    if (params.combine == COMBINE_NORM) {
        return sqrt(ru * ru + rv * rv);
    }
    return max(ru, rv);
}

fn rejects(k: u32) -> bool {
    let s = score[k];
    if (!(s > params.threshold)) {
        return false;
    }
    let b = block(k, params.radius);
    for (var jy = b.y; jy < b.w; jy++) {
        for (var jx = b.x; jx < b.z; jx++) {
            let sj = score[jy * params.nx + jx];
            if (sj > params.threshold && sj > s) {
                return false;
            }
        }
    }
    return true;
}

@compute @workgroup_size(64)
fn main(inv: Invocation) {
    let k = group_of(inv) * THREADS + inv.t;
    if (k >= params.nx * params.ny) {
        return;
    }
    if (params.stage == 0u) {
        score[k] = score_of(k);
    } else if (rejects(k)) {
        status[k] = REJECTED;
        atomicAdd(&counts[params.iteration], 1u);
    }
}
