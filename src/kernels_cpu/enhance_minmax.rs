//! Twin of `shaders/enhance_minmax.wgsl`: smallest and largest value of a buffer, NaN ignored,
//! accumulated as order-preserving u32 keys so that partial results (workgroups, bands)
//! combine with a plain min / max.
//!
//! Bindings: 0 `params` (uniform [`MinMaxParams`]), 1 `data` (storage f32), 2 `range`
//! (storage, two u32 keys: min, max; [`EMPTY`] before the first value).

use bytemuck::{Pod, Zeroable};

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct MinMaxParams {
    pub len: u32,
    pub _pad: [u32; 3],
}

/// Invocations of every enhancement workgroup (`THREADS` of shaders/prelude/enhance.wgsl,
/// whose key and value are the functions below).
pub const THREADS: usize = 256;

/// Values one workgroup reduces (`THREADS` invocations × 16).
pub const GROUP_VALUES: usize = THREADS * 16;

/// The range before any value was seen.
pub const EMPTY: [u32; 2] = [u32::MAX, 0];

/// Order-preserving key: `key(a) < key(b)` exactly when `a < b` (for non-NaN values).
#[inline]
pub fn key(v: f32) -> u32 {
    let b = v.to_bits();
    if b & 0x8000_0000 != 0 {
        !b
    } else {
        b | 0x8000_0000
    }
}

/// Inverse of [`key`].
#[inline]
pub fn value(k: u32) -> f32 {
    if k & 0x8000_0000 != 0 {
        f32::from_bits(k & 0x7fff_ffff)
    } else {
        f32::from_bits(!k)
    }
}

/// The whole dispatch: folds `data[..len]` into `range`.
pub fn run(p: &MinMaxParams, data: &[f32], range: &mut [u32; 2]) {
    for &v in &data[..p.len as usize] {
        if !v.is_nan() {
            let k = key(v);
            range[0] = range[0].min(k);
            range[1] = range[1].max(k);
        }
    }
}

/// (min, max) of what `range` accumulated; (0, 0) when it saw no value, as `Image::min_max`.
pub fn decode(range: &[u32; 2]) -> (f32, f32) {
    if range[0] <= range[1] {
        (value(range[0]), value(range[1]))
    } else {
        (0.0, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_preserve_order_and_round_trip() {
        let vals = [
            -1e30f32,
            -2.5,
            -1e-40,
            -0.0,
            0.0,
            1e-40,
            1.0,
            3.5,
            65535.0,
            f32::INFINITY,
        ];
        for w in vals.windows(2) {
            assert!(key(w[0]) <= key(w[1]), "{w:?}");
        }
        for v in vals {
            assert_eq!(value(key(v)).to_bits(), v.to_bits());
        }
    }

    #[test]
    fn range_ignores_nan_and_matches_image_min_max() {
        let data = [3.0f32, f32::NAN, -7.5, 12.25, 0.0];
        let mut r = EMPTY;
        run(
            &MinMaxParams {
                len: 5,
                _pad: [0; 3],
            },
            &data,
            &mut r,
        );
        assert_eq!(decode(&r), (-7.5, 12.25));
        assert_eq!(decode(&EMPTY), (0.0, 0.0));
    }
}
