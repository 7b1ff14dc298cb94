// The column half of the forward 2-D FFT of pairs of windows, their packed cross spectrum and
// the column half of its inverse, in one dispatch: the planes stay in workgroup memory between
// the three (twin: src/kernels_cpu/column_spectrum.rs).
//
// Input: the row-transformed planes z = a + i·b of a chunk's windows (after the fft kernel
// along rows). The cross spectrum at frequency (kx, ky) needs Z at (−kx, −ky), so a unit of
// work is a pair of columns {c, nx − c} (column 0 goes with column nx/2, each its own partner)
// of both windows 2p and 2p + 1. A workgroup takes 512 / (2 ny) consecutive units of one chunk
// (256 / ny); for each window of the pair in turn it transforms the units' two columns
// (shaders/prelude/fft.wgsl) and forms their cross spectra as shaders/cross_spectrum.wgsl does,
// holding window 2p's in registers, then packs P = S₀ + i·S₁, transforms the packed columns back
// and writes them to the packed plane of pair p (the rows' inverse follows in the fft kernel).
// 8 KiB of workgroup memory at any ny.
//
// Compiled after shaders/prelude/correlation.wgsl (SpectrumParams, cmul, cross_term) and
// shaders/prelude/fft.wgsl.

@group(0) @binding(0) var<uniform> params: SpectrumParams;
@group(0) @binding(1) var<storage, read> spectra: array<vec2<f32>>;
@group(0) @binding(2) var<storage, read_write> packed: array<vec2<f32>>;
@group(0) @binding(3) var<storage, read> twiddles: array<vec2<f32>>;

// Column of side 0 or 1 of column pair c.
fn unit_column(c: u32, side: u32) -> u32 {
    if (c == 0u) {
        return side * (params.nx / 2u);
    }
    if (side == 0u) {
        return c;
    }
    return params.nx - c;
}

@compute @workgroup_size(128)
fn main(inv: Invocation) {
    let t = inv.t;
    let nx = params.nx;
    let ny = params.ny;
    let size = nx * ny;
    let per_pair = nx / 2u;
    let pairs = (params.n_windows + 1u) / 2u;
    let units = pairs * per_pair;
    let per_group = GROUP_VALUES / (2u * ny);
    let first = group_of(inv) * per_group;
    if (first >= units) {
        return;
    }

    // Line l = 2·(unit within the group) + side; consecutive invocations walk across lines, so
    // along neighbouring columns.
    let lines = 2u * per_group;
    // This invocation's cross spectra of window 2p, while window 2p + 1 is transformed.
    var s0: array<vec2<f32>, 4>;
    var src = 0u;
    for (var win = 0u; win < 2u; win++) {
        for (var i = 0u; i < GROUP_VALUES / FFT_THREADS; i++) {
            let e = t + i * FFT_THREADS;
            let l = e % lines;
            let r = e / lines;
            let u = first + l / 2u;
            let w = 2u * (u / per_pair) + win;
            var v = vec2<f32>(0.0, 0.0);
            if (u < units && w < params.n_windows) {
                v = spectra[w * size + r * nx + unit_column(u % per_pair, l % 2u)];
            }
            buf[l * ny + r] = v;
        }
        workgroupBarrier();

        src = fft_stages(t, ny, false, 0u);

        for (var i = 0u; i < GROUP_VALUES / FFT_THREADS; i++) {
            let o = t + i * FFT_THREADS;
            let l = o % lines;
            let ky = o / lines;
            let side = l % 2u;
            let u = first + l / 2u;
            var partner = 1u - side;
            if (u % per_pair == 0u) {
                partner = side;
            }
            let base = src + (l - side) * ny;
            let s = cross_term(buf[base + side * ny + ky], buf[base + partner * ny + (ny - ky) % ny]);
            if (win == 0u) {
                s0[i] = s;
            } else {
                var s1 = vec2<f32>(0.0, 0.0);
                if (2u * (u / per_pair) + 1u < params.n_windows) {
                    s1 = s;
                }
                // The other half: the spectra there are still being read.
                buf[GROUP_VALUES - src + l * ny + ky] = vec2<f32>(s0[i].x - s1.y, s0[i].y + s1.x);
            }
        }
        workgroupBarrier();
    }

    let out = fft_stages(t, ny, true, GROUP_VALUES - src);

    for (var i = 0u; i < GROUP_VALUES / FFT_THREADS; i++) {
        let e = t + i * FFT_THREADS;
        let l = e % lines;
        let r = e / lines;
        let u = first + l / 2u;
        if (u < units) {
            let p = u / per_pair;
            packed[p * size + r * nx + unit_column(u % per_pair, l % 2u)] = buf[out + l * ny + r];
        }
    }
}
