// Adaptive Wiener denoising (MATLAB wiener2) on a band of frame rows (twin:
// src/kernels_cpu/enhance_wiener.rs): local mean μ and variance σ² of an n × n neighbourhood,
// zero outside the frame, reaching n / 2 ahead and n − 1 − n / 2 behind. The variance is
// taken about the mean (two passes over the neighbourhood), so 16-bit levels lose nothing in
// f32.
//
// mode 0 variance: dst[i] = σ²                      (the noise is the frame's mean of it)
// mode 1 apply:    dst[i] = μ + max(σ² − ν², 0) / max(σ², ν²) · (v − μ), ν² = noise
// for output rows out_row0 .. out_row0 + out_rows of the band (dst holds those rows only).

struct WienerParams {
    width: u32,
    image_height: u32,
    band_row0: u32,
    out_row0: u32,
    out_rows: u32,
    n: u32,
    mode: u32,
    noise: f32,
}

@group(0) @binding(0) var<uniform> params: WienerParams;
@group(0) @binding(1) var<storage, read> src: array<f32>;
@group(0) @binding(2) var<storage, read_write> dst: array<f32>;

const MODE_VARIANCE: u32 = 0u;

@compute @workgroup_size(256)
fn main(inv: Invocation) {
    let i = pixel_of(inv);
    let w = i32(params.width);
    if (i >= params.out_rows * params.width) {
        return;
    }
    let x = i32(i % params.width);
    let y = i32(params.band_row0 + params.out_row0 + i / params.width);
    let ahead = i32(params.n / 2u);
    let behind = i32(params.n) - 1 - ahead;
    let x0 = max(x - behind, 0);
    let x1 = min(x + ahead + 1, w);
    let y0 = max(y - behind, 0);
    let y1 = min(y + ahead + 1, i32(params.image_height));
    let area = f32(params.n * params.n);
    let row0 = i32(params.band_row0);
    var sum = 0.0;
    for (var yy = y0; yy < y1; yy++) {
        for (var xx = x0; xx < x1; xx++) {
            sum += src[(yy - row0) * w + xx];
        }
    }
    let mean = sum / area;
    var sq = 0.0;
    for (var yy = y0; yy < y1; yy++) {
        for (var xx = x0; xx < x1; xx++) {
            let d = src[(yy - row0) * w + xx] - mean;
            sq += d * d;
        }
    }
    let outside = area - f32((y1 - y0) * (x1 - x0));
    let variance = (sq + outside * mean * mean) / area;
    if (params.mode == MODE_VARIANCE) {
        dst[i] = variance;
        return;
    }
    let noise = params.noise;
    let top = max(variance - noise, 0.0);
    let bottom = max(variance, noise);
    var gain = 0.0;
    if (bottom > 0.0) {
        gain = top / bottom;
    }
    let v = src[(y - row0) * w + x];
    dst[i] = mean + gain * (v - mean);
}
