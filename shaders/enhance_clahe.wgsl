// Contrast-limited adaptive histogram equalisation on a band of frame rows, in three passes
// (twin: src/kernels_cpu/enhance_clahe.rs; the layout tables come from src/enhance/clahe.rs).
//
// mode 0 histogram: every pixel adds one to its tile's bin; the bin is the number of
//                   `thresholds` the value reaches (the exact bin of the CPU step).
// mode 1 cdf:       one invocation per tile: the histogram clipped at
//                   ceil(n / 256) + round(clip · (n − ceil(n / 256))), the excess spread evenly,
//                   cumulated to 0 … 1 at the bins' edges (BINS + 1 values per tile).
// mode 2 map:       the level's position on the bins' axis, (v − lo + quantum) / bin_width, read
//                   off the four neighbouring tiles' CDFs and blended bilinearly:
//                   dst[i] = lo + range · f.
// `axes` holds, for each column then each frame row, (tile, first tile, second tile, weight).

struct ClaheParams {
    width: u32,
    band_row0: u32,
    len: u32,
    mode: u32,
    tiles_x: u32,
    tiles_y: u32,
    bins: u32,
    thresholds: u32,
    lo: f32,
    range: f32,
    quantum: f32,
    bin_width: f32,
    clip: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> params: ClaheParams;
@group(0) @binding(1) var<storage, read> src: array<f32>;
@group(0) @binding(2) var<storage, read> axes: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> thresholds: array<f32>;
@group(0) @binding(4) var<storage, read_write> hist: array<atomic<u32>>;
@group(0) @binding(5) var<storage, read_write> cdf: array<f32>;
@group(0) @binding(6) var<storage, read_write> dst: array<f32>;

const BINS: u32 = 256u;
const MODE_HISTOGRAM: u32 = 0u;
const MODE_CDF: u32 = 1u;

fn bin_of(v: f32) -> u32 {
    var lo = 0u;
    var hi = params.thresholds;
    while (lo < hi) {
        let mid = (lo + hi) / 2u;
        if (v >= thresholds[mid]) {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    return lo;
}

fn eval(tile: u32, pos: f32) -> f32 {
    let k = min(u32(pos), params.bins - 1u);
    let f = pos - f32(k);
    let base = tile * (BINS + 1u);
    return cdf[base + k] + f * (cdf[base + k + 1u] - cdf[base + k]);
}

fn clip_tile(tile: u32) {
    let base = tile * BINS;
    var n = 0u;
    for (var b = 0u; b < params.bins; b++) {
        n += atomicLoad(&hist[base + b]);
    }
    let min_limit = (n + BINS - 1u) / BINS;
    let limit = min_limit + u32(floor(params.clip * f32(n - min_limit) + 0.5));
    var excess = 0u;
    for (var b = 0u; b < params.bins; b++) {
        excess += max(atomicLoad(&hist[base + b]), limit) - limit;
    }
    let share = f32(excess) / f32(params.bins);
    let out = tile * (BINS + 1u);
    cdf[out] = 0.0;
    var total = 0.0;
    for (var b = 0u; b < params.bins; b++) {
        total += f32(min(atomicLoad(&hist[base + b]), limit)) + share;
        cdf[out + b + 1u] = total / f32(max(n, 1u));
    }
}

@compute @workgroup_size(256)
fn main(inv: Invocation) {
    let i = pixel_of(inv);
    if (i >= params.len) {
        return;
    }
    if (params.mode == MODE_CDF) {
        clip_tile(i);
        return;
    }
    let w = params.width;
    let column = axes[i % w];
    let row = axes[w + params.band_row0 + i / w];
    let v = src[i];
    if (params.mode == MODE_HISTOGRAM) {
        let tile = u32(row.x) * params.tiles_x + u32(column.x);
        atomicAdd(&hist[tile * BINS + bin_of(v)], 1u);
        return;
    }
    let pos = clamp((v - params.lo + params.quantum) / params.bin_width, 0.0, f32(params.bins));
    let tx0 = u32(column.y);
    let tx1 = u32(column.z);
    let fx = column.w;
    let top = eval(u32(row.y) * params.tiles_x + tx0, pos) * (1.0 - fx)
        + eval(u32(row.y) * params.tiles_x + tx1, pos) * fx;
    let bottom = eval(u32(row.z) * params.tiles_x + tx0, pos) * (1.0 - fx)
        + eval(u32(row.z) * params.tiles_x + tx1, pos) * fx;
    let f = top * (1.0 - row.w) + bottom * row.w;
    dst[i] = params.lo + params.range * f;
}
