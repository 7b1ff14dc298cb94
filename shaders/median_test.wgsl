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

var<private> nu: array<f32, 120>;
var<private> nv: array<f32, 120>;
var<private> scratch: array<f32, 120>;

// Each sorts the first n values of its array by insertion and returns their median (the mean
// of the two middle ones for an even count).
fn sort_nu(n: u32) -> f32 {
    for (var i = 1u; i < n; i++) {
        let x = nu[i];
        var j = i;
        while (j > 0u && nu[j - 1u] > x) {
            nu[j] = nu[j - 1u];
            j--;
        }
        nu[j] = x;
    }
    let mid = n / 2u;
    if (n % 2u == 1u) {
        return nu[mid];
    }
    return 0.5 * (nu[mid - 1u] + nu[mid]);
}

fn sort_nv(n: u32) -> f32 {
    for (var i = 1u; i < n; i++) {
        let x = nv[i];
        var j = i;
        while (j > 0u && nv[j - 1u] > x) {
            nv[j] = nv[j - 1u];
            j--;
        }
        nv[j] = x;
    }
    let mid = n / 2u;
    if (n % 2u == 1u) {
        return nv[mid];
    }
    return 0.5 * (nv[mid - 1u] + nv[mid]);
}

fn sort_scratch(n: u32) -> f32 {
    for (var i = 1u; i < n; i++) {
        let x = scratch[i];
        var j = i;
        while (j > 0u && scratch[j - 1u] > x) {
            scratch[j] = scratch[j - 1u];
            j--;
        }
        scratch[j] = x;
    }
    let mid = n / 2u;
    if (n % 2u == 1u) {
        return scratch[mid];
    }
    return 0.5 * (scratch[mid - 1u] + scratch[mid]);
}

// |x − median| / (median absolute deviation + ε) of the n neighbours in nu (component 0) or
// nv (component 1).
fn residual(x: f32, component: u32, n: u32) -> f32 {
    var med: f32;
    if (component == 0u) {
        med = sort_nu(n);
        for (var i = 0u; i < n; i++) {
            scratch[i] = abs(nu[i] - med);
        }
    } else {
        med = sort_nv(n);
        for (var i = 0u; i < n; i++) {
            scratch[i] = abs(nv[i] - med);
        }
    }
    let spread = sort_scratch(n);
    return abs(x - med) / (spread + params.epsilon);
}

fn score_of(k: u32) -> f32 {
    if (status[k] != VALID) {
        return UNTESTED;
    }
    let nx = params.nx;
    let ny = params.ny;
    let ix = k % nx;
    let iy = k / nx;
    var n = 0u;
    for (var r = params.radius; r <= params.radius + MAX_GROWTH; r++) {
        n = 0u;
        let y0 = select(0u, iy - r, iy >= r);
        let x0 = select(0u, ix - r, ix >= r);
        let y1 = min(iy + r + 1u, ny);
        let x1 = min(ix + r + 1u, nx);
        for (var jy = y0; jy < y1; jy++) {
            for (var jx = x0; jx < x1; jx++) {
                let j = jy * nx + jx;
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
    let ru = residual(u[k], 0u, n);
    let rv = residual(v[k], 1u, n);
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
    let nx = params.nx;
    let ny = params.ny;
    let r = params.radius;
    let ix = k % nx;
    let iy = k / nx;
    let y0 = select(0u, iy - r, iy >= r);
    let x0 = select(0u, ix - r, ix >= r);
    let y1 = min(iy + r + 1u, ny);
    let x1 = min(ix + r + 1u, nx);
    for (var jy = y0; jy < y1; jy++) {
        for (var jx = x0; jx < x1; jx++) {
            let sj = score[jy * nx + jx];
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
