//! Twin of `shaders/enhance_affine.wgsl`: v → (v − offset) · scale in place, with offset and
//! scale derived from the frame's range (see `enhance_minmax`): inversion v → min + max − v, or
//! normalisation of [min, max] to [0, 1] (a constant frame becomes 0).
//!
//! Bindings: 0 `params` (uniform [`AffineParams`]), 1 `data` (storage f32, read-write),
//! 2 `range` (storage, the two u32 keys from `enhance_minmax`).

use super::enhance_minmax;
use bytemuck::{Pod, Zeroable};

pub const MODE_INVERT: u32 = 0;
pub const MODE_NORMALIZE: u32 = 1;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct AffineParams {
    pub len: u32,
    pub mode: u32,
    pub _pad: [u32; 2],
}

/// (offset, scale) of `mode` for a frame whose values span [lo, hi].
#[inline]
pub fn coefficients(mode: u32, lo: f32, hi: f32) -> (f32, f32) {
    if mode == MODE_INVERT {
        (lo + hi, -1.0)
    } else {
        (lo, if hi > lo { 1.0 / (hi - lo) } else { 0.0 })
    }
}

/// The whole dispatch.
pub fn run(p: &AffineParams, data: &mut [f32], range: &[u32; 2]) {
    let (lo, hi) = enhance_minmax::decode(range);
    let (offset, scale) = coefficients(p.mode, lo, hi);
    for v in &mut data[..p.len as usize] {
        *v = (*v - offset) * scale;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels_cpu::enhance_minmax::{key, EMPTY};

    /// `data` after the dispatch of `mode` over all of it with the range keys `range`.
    fn affine(mode: u32, mut data: Vec<f32>, range: &[u32; 2]) -> Vec<f32> {
        let len = data.len() as u32;
        let p = AffineParams {
            len,
            mode,
            _pad: [0; 2],
        };
        run(&p, &mut data, range);
        data
    }

    #[test]
    fn invert_and_normalise() {
        let range = [key(10.0), key(250.0)];
        let d = affine(MODE_INVERT, vec![10.0, 20.0, 250.0], &range);
        assert_eq!(d, vec![250.0, 240.0, 10.0]);
        let d = affine(MODE_NORMALIZE, vec![10.0, 130.0, 250.0], &range);
        assert_eq!(d, vec![0.0, 0.5, 1.0]);
        let d = affine(MODE_NORMALIZE, vec![5.0; 3], &[key(5.0), key(5.0)]);
        assert_eq!(d, vec![0.0; 3]);
        let d = affine(MODE_INVERT, vec![f32::NAN; 2], &EMPTY);
        assert!(d.iter().all(|v| v.is_nan()));
    }
}
