// One pass of the separable Gaussian background estimate, on a band of frame rows (twin:
// src/kernels_cpu/enhance_blur.rs). Edge pixels are replicated.
//
// axis 0: along rows, dst = Σ_i w_i · src[y][clamp(x + i − r)] for band rows
//         out_row0 .. out_row0 + out_rows (band-relative, as dst is laid out like src).
// axis 1: along columns, then subtraction: dst[y − out_row0] =
//         max(original[y] − Σ_i w_i · src[clamp(y + i − r)], 0), rows clamped to the frame
//         (image_height) and indexed within the band that starts at frame row band_row0.
// axis 2: as 1, signed (high-pass): original[y] − Σ_i w_i · src[clamp(y + i − r)].
// axis 3: along columns only: Σ_i w_i · src[clamp(y + i − r)] (a plain blur).
//
// Each sample a workgroup's taps read is loaded once into workgroup memory: the row pass's
// workgroup takes 256 consecutive pixels of the band and loads the 256 + 2r samples around
// them; a column pass's workgroup takes a block of BLOCK × BLOCK pixels (the twin's
// `workgroups` counts the blocks) and loads the BLOCK + 2r rows of its columns. A radius whose
// tile would not fit TILE_VALUES reads every tap from storage instead. Either way each pixel
// adds its taps in the same order, so the sums are the same.

struct BlurParams {
    width: u32,
    image_height: u32,
    band_row0: u32,
    band_rows: u32,
    out_row0: u32,
    out_rows: u32,
    radius: u32,
    axis: u32,
}

const AXIS_ROWS: u32 = 0u;
const AXIS_COLUMNS_SUBTRACT: u32 = 1u;
const AXIS_COLUMNS_HIGHPASS: u32 = 2u;
const BLOCK: u32 = 16u;
// 8 KiB, the workgroup memory every adapter the engine accepts has.
const TILE_VALUES: u32 = 2048u;

@group(0) @binding(0) var<uniform> params: BlurParams;
@group(0) @binding(1) var<storage, read> src: array<f32>;
@group(0) @binding(2) var<storage, read> weights: array<f32>;
@group(0) @binding(3) var<storage, read> original: array<f32>;
@group(0) @binding(4) var<storage, read_write> dst: array<f32>;

var<workgroup> tile: array<f32, TILE_VALUES>;

@compute @workgroup_size(256)
fn main(inv: Invocation) {
    if (params.axis == AXIS_ROWS) {
        along_rows(inv);
    } else {
        along_columns(inv);
    }
}

fn along_rows(inv: Invocation) {
    let w = params.width;
    let r = params.radius;
    let span = THREADS + 2u * r;
    let tiled = span <= TILE_VALUES;
    // Band-relative index of the group's first pixel and of this one.
    let first = params.out_row0 * w + group_of(inv) * THREADS;
    let j = first + inv.t;
    if (tiled) {
        let len = params.band_rows * w;
        for (var t = inv.t; t < span; t += THREADS) {
            let s = i32(first) + i32(t) - i32(r);
            if (s >= 0 && s < i32(len)) {
                tile[t] = src[u32(s)];
            }
        }
    }
    workgroupBarrier();
    if (pixel_of(inv) >= params.out_rows * w) {
        return;
    }
    let x = j % w;
    let row = j - x;
    let taps = 2u * r + 1u;
    var sum = 0.0;
    for (var k = 0u; k < taps; k++) {
        let s = row + u32(clamp(i32(x) + i32(k) - i32(r), 0, i32(w) - 1));
        var v: f32;
        if (tiled) {
            v = tile[s + r - first];
        } else {
            v = src[s];
        }
        sum += weights[k] * v;
    }
    dst[j] = sum;
}

fn along_columns(inv: Invocation) {
    let w = params.width;
    let r = params.radius;
    let blocks_x = (w + BLOCK - 1u) / BLOCK;
    let g = group_of(inv);
    let lx = inv.t % BLOCK;
    let ly = inv.t / BLOCK;
    let x0 = (g % blocks_x) * BLOCK;
    let x = x0 + lx;
    // Output row (relative to out_row0) of the block's first row and of this pixel.
    let o0 = (g / blocks_x) * BLOCK;
    let o = o0 + ly;
    // Frame row of the block's first output row.
    let y0 = params.band_row0 + params.out_row0 + o0;
    let tile_rows = BLOCK + 2u * r;
    let tiled = tile_rows * BLOCK <= TILE_VALUES;
    if (tiled) {
        let band_last = i32(params.band_row0 + params.band_rows) - 1;
        for (var t = inv.t; t < tile_rows * BLOCK; t += THREADS) {
            let sx = x0 + t % BLOCK;
            // Rows are clamped to the frame as the taps are; rows outside the band feed
            // only pixels outside the output, and are clamped to the band to stay in it.
            let sy = clamp(i32(y0 + t / BLOCK) - i32(r), 0, i32(params.image_height) - 1);
            let sy_band = clamp(sy, i32(params.band_row0), band_last);
            if (sx < w) {
                tile[t] = src[(u32(sy_band) - params.band_row0) * w + sx];
            }
        }
    }
    workgroupBarrier();
    if (x >= w || o >= params.out_rows) {
        return;
    }
    let y = y0 + ly;
    let taps = 2u * r + 1u;
    var sum = 0.0;
    for (var k = 0u; k < taps; k++) {
        var v: f32;
        if (tiled) {
            v = tile[(ly + k) * BLOCK + lx];
        } else {
            let sy = u32(clamp(i32(y) + i32(k) - i32(r), 0, i32(params.image_height) - 1));
            v = src[(sy - params.band_row0) * w + x];
        }
        sum += weights[k] * v;
    }
    let i = o * w + x;
    let local = (y - params.band_row0) * w + x;
    if (params.axis == AXIS_COLUMNS_SUBTRACT) {
        dst[i] = max(original[local] - sum, 0.0);
    } else if (params.axis == AXIS_COLUMNS_HIGHPASS) {
        dst[i] = original[local] - sum;
    } else {
        dst[i] = sum;
    }
}
