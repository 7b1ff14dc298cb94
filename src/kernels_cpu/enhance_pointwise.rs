//! Twin of `shaders/enhance_pointwise.wgsl`: the grey-level maps of the steps whose frame
//! statistics are already reduced: the square and the division by the local standard deviation
//! of local normalisation, the cap, the percentile stretch.
//!
//! Bindings: 0 `params` (uniform [`PointwiseParams`]), 1 `src` (storage f32, read from
//! `src_offset`), 2 `aux` (storage f32: the local variance for [`MODE_DIVIDE_STD`]), 3 `dst`
//! (storage f32, `len` values).

use bytemuck::{Pod, Zeroable};

/// dst = s².
pub const MODE_SQUARE: u32 = 0;
/// dst = s / sqrt(max(aux, 0) + a), 0 where that is not positive.
pub const MODE_DIVIDE_STD: u32 = 1;
/// dst = min(s, a).
pub const MODE_CAP: u32 = 2;
/// dst = clamp((s − a) · b, 0, 1).
pub const MODE_STRETCH: u32 = 3;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PointwiseParams {
    pub len: u32,
    pub mode: u32,
    pub src_offset: u32,
    pub _pad0: u32,
    pub a: f32,
    pub b: f32,
    pub _pad1: [u32; 2],
}

impl PointwiseParams {
    pub fn new(mode: u32, len: usize, src_offset: usize, a: f32, b: f32) -> Self {
        PointwiseParams {
            len: len as u32,
            mode,
            src_offset: src_offset as u32,
            a,
            b,
            ..Default::default()
        }
    }
}

/// One invocation.
#[inline]
pub fn value(p: &PointwiseParams, s: f32, aux: f32) -> f32 {
    match p.mode {
        MODE_SQUARE => s * s,
        MODE_DIVIDE_STD => {
            let d = aux.max(0.0) + p.a;
            if d > 0.0 {
                s / d.sqrt()
            } else {
                0.0
            }
        }
        MODE_CAP => s.min(p.a),
        _ => ((s - p.a) * p.b).clamp(0.0, 1.0),
    }
}

/// The whole dispatch.
pub fn run(p: &PointwiseParams, src: &[f32], aux: &[f32], dst: &mut [f32]) {
    let src = &src[p.src_offset as usize..];
    for (i, d) in dst[..p.len as usize].iter_mut().enumerate() {
        *d = value(p, src[i], aux.get(i).copied().unwrap_or(0.0));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_mode_maps_as_its_step() {
        let src = [9.0f32, -2.0, 3.0, 4.0];
        let aux = [4.0f32, -1.0, 0.0];
        let mut dst = [0.0f32; 3];
        run(
            &PointwiseParams::new(MODE_SQUARE, 3, 1, 0.0, 0.0),
            &src,
            &aux,
            &mut dst,
        );
        assert_eq!(dst, [4.0, 9.0, 16.0]);
        run(
            &PointwiseParams::new(MODE_DIVIDE_STD, 3, 0, 0.0, 0.0),
            &src,
            &aux,
            &mut dst,
        );
        assert_eq!(dst, [4.5, 0.0, 0.0]);
        run(
            &PointwiseParams::new(MODE_CAP, 3, 0, 3.5, 0.0),
            &src,
            &aux,
            &mut dst,
        );
        assert_eq!(dst, [3.5, -2.0, 3.0]);
        run(
            &PointwiseParams::new(MODE_STRETCH, 3, 1, -2.0, 0.25),
            &src,
            &aux,
            &mut dst,
        );
        assert_eq!(dst, [0.0, 1.0, 1.0]);
    }
}
