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

@group(0) @binding(0) var<uniform> params: BlurParams;
@group(0) @binding(1) var<storage, read> src: array<f32>;
@group(0) @binding(2) var<storage, read> weights: array<f32>;
@group(0) @binding(3) var<storage, read> original: array<f32>;
@group(0) @binding(4) var<storage, read_write> dst: array<f32>;

@compute @workgroup_size(256)
fn main(inv: Invocation) {
    let i = pixel_of(inv);
    let w = params.width;
    if (i >= params.out_rows * w) {
        return;
    }
    let x = i % w;
    let r = i32(params.radius);
    let taps = 2u * params.radius + 1u;
    if (params.axis == AXIS_ROWS) {
        let y = params.out_row0 + i / w;
        var sum = 0.0;
        for (var k = 0u; k < taps; k++) {
            let sx = u32(clamp(i32(x) + i32(k) - r, 0, i32(w) - 1));
            sum += weights[k] * src[y * w + sx];
        }
        dst[y * w + x] = sum;
    } else {
        // Frame row of this output pixel.
        let y = params.band_row0 + params.out_row0 + i / w;
        var sum = 0.0;
        for (var k = 0u; k < taps; k++) {
            let sy = u32(clamp(i32(y) + i32(k) - r, 0, i32(params.image_height) - 1));
            sum += weights[k] * src[(sy - params.band_row0) * w + x];
        }
        let local = (y - params.band_row0) * w + x;
        if (params.axis == AXIS_COLUMNS_SUBTRACT) {
            dst[i] = max(original[local] - sum, 0.0);
        } else if (params.axis == AXIS_COLUMNS_HIGHPASS) {
            dst[i] = original[local] - sum;
        } else {
            dst[i] = sum;
        }
    }
}
