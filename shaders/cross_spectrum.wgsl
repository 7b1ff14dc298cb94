// Separates the spectra FA, FB of two real windows from the spectrum Z of z = a + i·b, forms
// the cross spectrum S = conj(FA)·FB and packs two windows' cross spectra into one plane
// P = S₀ + i·S₁ (twin: src/kernels_cpu/cross_spectrum.rs).
//
// One invocation per frequency of each pair of windows; planes are ny × nx, row-major.
//
// Compiled after shaders/prelude/correlation.wgsl (SpectrumParams, conj, cmul, cross_term).

@group(0) @binding(0) var<uniform> params: SpectrumParams;
@group(0) @binding(1) var<storage, read> spectra: array<vec2<f32>>;
@group(0) @binding(2) var<storage, read_write> packed: array<vec2<f32>>;

@compute @workgroup_size(256)
fn main(inv: Invocation) {
    let nx = params.nx;
    let ny = params.ny;
    let size = nx * ny;
    let pairs = (params.n_windows + 1u) / 2u;
    let id = group_of(inv) * 256u + inv.t;
    if (id >= pairs * size) {
        return;
    }
    let pair = id / size;
    let k = id % size;
    let ky = k / nx;
    let kx = k % nx;
    let neg = ((ny - ky) % ny) * nx + (nx - kx) % nx;

    let first = 2u * pair * size;
    let s0 = cross_term(spectra[first + k], spectra[first + neg]);
    var s1 = vec2<f32>(0.0, 0.0);
    if (2u * pair + 1u < params.n_windows) {
        let second = first + size;
        s1 = cross_term(spectra[second + k], spectra[second + neg]);
    }
    packed[pair * size + k] = vec2<f32>(s0.x - s1.y, s0.y + s1.x);
}
