// Resamples a frame along a displacement predictor given on the vector grid:
// out(x) = image(x + factor · d(x)), d bilinear between the grid's vectors and extrapolated
// linearly beyond the outermost ones, the image sampled bilinearly, by Keys' bicubic convolution (a = −½) or by
// a cubic or quintic B-spline (the image buffer then holds B-spline coefficients). Samples
// outside the frame take the edge value (twin: src/kernels_cpu/deform.rs). One invocation per
// pixel of the output rows row0 .. row0 + rows; the image buffer holds frame rows image_row0 ..
// image_row0 + image_rows (a band of a frame larger than one binding, or the whole frame).

struct DeformParams {
    width: u32,
    height: u32,
    grid_nx: u32,
    grid_ny: u32,
    grid_x0: f32,
    grid_y0: f32,
    grid_dx: f32,
    grid_dy: f32,
    factor: f32,
    interpolation: u32,
    row0: u32,
    rows: u32,
    image_row0: u32,
    image_rows: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> params: DeformParams;
@group(0) @binding(1) var<storage, read> image: array<f32>;
@group(0) @binding(2) var<storage, read> grid_u: array<f32>;
@group(0) @binding(3) var<storage, read> grid_v: array<f32>;
@group(0) @binding(4) var<storage, read_write> out: array<f32>;

const INTERP_BILINEAR: u32 = 0u;
const INTERP_BICUBIC: u32 = 1u;
const INTERP_BSPLINE5: u32 = 3u;

fn predictor_at(x: f32, y: f32) -> vec2<f32> {
    let nx = params.grid_nx;
    let ny = params.grid_ny;
    let gx = (x - params.grid_x0) / params.grid_dx;
    let gy = (y - params.grid_y0) / params.grid_dy;
    // The outermost cell beyond the outermost vectors (fraction below 0 or above 1); a single
    // vector along an axis is the value along all of it.
    let i0 = min(u32(max(gx, 0.0)), max(nx, 2u) - 2u);
    let j0 = min(u32(max(gy, 0.0)), max(ny, 2u) - 2u);
    let i1 = min(i0 + 1u, nx - 1u);
    let j1 = min(j0 + 1u, ny - 1u);
    let fx = select(gx - f32(i0), 0.0, nx < 2u);
    let fy = select(gy - f32(j0), 0.0, ny < 2u);
    let u_top = grid_u[j0 * nx + i0] * (1.0 - fx) + grid_u[j0 * nx + i1] * fx;
    let u_bottom = grid_u[j1 * nx + i0] * (1.0 - fx) + grid_u[j1 * nx + i1] * fx;
    let v_top = grid_v[j0 * nx + i0] * (1.0 - fx) + grid_v[j0 * nx + i1] * fx;
    let v_bottom = grid_v[j1 * nx + i0] * (1.0 - fx) + grid_v[j1 * nx + i1] * fx;
    return vec2<f32>(u_top * (1.0 - fy) + u_bottom * fy, v_top * (1.0 - fy) + v_bottom * fy);
}

fn keys(x_in: f32) -> f32 {
    let a = -0.5;
    let x = abs(x_in);
    if (x <= 1.0) {
        return (a + 2.0) * x * x * x - (a + 3.0) * x * x + 1.0;
    }
    if (x < 2.0) {
        return a * x * x * x - 5.0 * a * x * x + 8.0 * a * x - 4.0 * a;
    }
    return 0.0;
}

fn keys_weights(t: f32) -> vec4<f32> {
    return vec4<f32>(keys(1.0 + t), keys(t), keys(1.0 - t), keys(2.0 - t));
}

fn bspline_weights(t: f32) -> vec4<f32> {
    let s = 1.0 - t;
    return vec4<f32>(
        s * s * s / 6.0,
        (4.0 - 6.0 * t * t + 3.0 * t * t * t) / 6.0,
        (1.0 + 3.0 * t + 3.0 * t * t - 3.0 * t * t * t) / 6.0,
        t * t * t / 6.0,
    );
}

// Quintic B-spline weights of the taps −2 … 3 around fraction t (the twin's formulas).
fn bspline5_weights(t: f32) -> array<f32, 6> {
    let t2 = t * t;
    let w5 = (1.0 / 120.0) * t * t2 * t2;
    let u2 = t2 - t;
    let u4 = u2 * u2;
    let c = t - 0.5;
    let q = u2 * (u2 - 3.0);
    let w0 = (1.0 / 24.0) * (1.0 / 5.0 + u2 + u4) - w5;
    let a0 = (1.0 / 24.0) * (u2 * (u2 - 5.0) + 46.0 / 5.0);
    let a1 = (-1.0 / 12.0) * c * (q + 4.0);
    let b0 = (1.0 / 16.0) * (9.0 / 5.0 - q);
    let b1 = (1.0 / 24.0) * c * (u4 - u2 - 5.0);
    return array<f32, 6>(w0, b0 + b1, a0 + a1, a0 - a1, b0 - b1, w5);
}

fn at(i: i32, j: i32) -> f32 {
    let w = i32(params.width);
    let h = i32(params.height);
    return image[(clamp(j, 0, h - 1) - i32(params.image_row0)) * w + clamp(i, 0, w - 1)];
}

fn sample(x: f32, y: f32) -> f32 {
    let x0 = floor(x);
    let y0 = floor(y);
    let tx = x - x0;
    let ty = y - y0;
    let i = i32(x0);
    let j = i32(y0);
    if (params.interpolation == INTERP_BILINEAR) {
        let top = at(i, j) * (1.0 - tx) + at(i + 1, j) * tx;
        let bottom = at(i, j + 1) * (1.0 - tx) + at(i + 1, j + 1) * tx;
        return top * (1.0 - ty) + bottom * ty;
    }
    if (params.interpolation == INTERP_BSPLINE5) {
        let qx = bspline5_weights(tx);
        let qy = bspline5_weights(ty);
        var total = 0.0;
        for (var b = 0; b < 6; b++) {
            var row = 0.0;
            for (var a = 0; a < 6; a++) {
                row += qx[a] * at(i + a - 2, j + b - 2);
            }
            total += qy[b] * row;
        }
        return total;
    }
    var wx: vec4<f32>;
    var wy: vec4<f32>;
    if (params.interpolation == INTERP_BICUBIC) {
        wx = keys_weights(tx);
        wy = keys_weights(ty);
    } else {
        wx = bspline_weights(tx);
        wy = bspline_weights(ty);
    }
    var sum = 0.0;
    for (var b = 0; b < 4; b++) {
        var row = 0.0;
        for (var a = 0; a < 4; a++) {
            row += wx[a] * at(i + a - 1, j + b - 1);
        }
        sum += wy[b] * row;
    }
    return sum;
}

@compute @workgroup_size(256)
fn main(inv: Invocation) {
    let idx = group_of(inv) * 256u + inv.t;
    if (idx >= params.width * params.rows) {
        return;
    }
    let x = f32(idx % params.width);
    let y = f32(params.row0 + idx / params.width);
    let d = predictor_at(x, y);
    out[idx] = sample(x + params.factor * d.x, y + params.factor * d.y);
}
