//! Twin of `shaders/enhance_histogram.wgsl`: histograms of the exact bit patterns of the finite
//! values (order-preserving keys of `enhance_minmax`), so that an order statistic is found
//! exactly in two passes over a frame of any size: the coarse pass counts the upper 16 bits of
//! the key, the fine pass the lower 16 bits of the keys under up to four chosen upper halves.
//!
//! Bindings: 0 `params` (uniform [`HistogramParams`]), 1 `data` (storage f32), 2 `hist`
//! (storage u32: [`HALF_BINS`] bins coarse, 4 × [`HALF_BINS`] fine).

use super::enhance_minmax::{key, value};
use bytemuck::{Pod, Zeroable};

pub const MODE_COARSE: u32 = 0;
pub const MODE_FINE: u32 = 1;
/// Bins of one half of the key.
pub const HALF_BINS: usize = 65536;
/// A prefix that no key has (an unused slot of the fine pass).
pub const NO_PREFIX: u32 = u32::MAX;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct HistogramParams {
    pub len: u32,
    pub mode: u32,
    pub _pad: [u32; 2],
    pub prefix: [u32; 4],
}

/// The whole dispatch: adds the counts of `data[..len]` to `hist`.
pub fn run(p: &HistogramParams, data: &[f32], hist: &mut [u32]) {
    for &v in data[..p.len as usize].iter().filter(|v| v.is_finite()) {
        let k = key(v);
        if p.mode == MODE_COARSE {
            hist[(k >> 16) as usize] += 1;
        } else if let Some(j) = p.prefix.iter().position(|&q| q == k >> 16) {
            hist[j * HALF_BINS + (k & 0xffff) as usize] += 1;
        }
    }
}

/// The bin of `hist` that holds the value of 0-based rank `rank`, and the rank within it.
pub fn locate(hist: &[u32], rank: u64) -> Option<(usize, u64)> {
    let mut below = 0u64;
    for (bin, &c) in hist.iter().enumerate() {
        if rank < below + c as u64 {
            return Some((bin, rank - below));
        }
        below += c as u64;
    }
    None
}

/// The value whose key has upper half `prefix` and lower half `low`.
pub fn value_of(prefix: u32, low: usize) -> f32 {
    value((prefix << 16) | low as u32)
}

/// The q-quantile of `count` finite values from their order statistics, as
/// `enhance::quantile` interpolates them: the ranks it needs, then the value from them.
pub fn quantile_ranks(count: u64, q: f64) -> (u64, Option<(u64, f64)>) {
    let last = (count - 1) as f64;
    let pos = q.clamp(0.0, 1.0) * last;
    let k = pos.floor() as u64;
    let frac = pos - k as f64;
    if frac <= 0.0 || k + 1 >= count {
        (k, None)
    } else {
        (k, Some((k + 1, frac)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two passes of the twin find every order statistic of a frame with ties, negatives and
    /// NaN, bit for bit.
    #[test]
    fn two_passes_find_exact_order_statistics() {
        let mut data: Vec<f32> = (0..5000)
            .map(|i| ((i * 7919) % 4001) as f32 * 0.37 - 300.0)
            .collect();
        data[10] = f32::NAN;
        data[11] = f32::INFINITY;
        let mut sorted: Vec<f32> = data.iter().copied().filter(|v| v.is_finite()).collect();
        sorted.sort_by(f32::total_cmp);
        let len = data.len() as u32;
        let mut coarse = vec![0u32; HALF_BINS];
        run(
            &HistogramParams {
                len,
                mode: MODE_COARSE,
                ..Default::default()
            },
            &data,
            &mut coarse,
        );
        for rank in [0, 1, 2499, 4997] {
            let (bin, within) = locate(&coarse, rank as u64).unwrap();
            let mut fine = vec![0u32; 4 * HALF_BINS];
            run(
                &HistogramParams {
                    len,
                    mode: MODE_FINE,
                    prefix: [NO_PREFIX, bin as u32, NO_PREFIX, NO_PREFIX],
                    ..Default::default()
                },
                &data,
                &mut fine,
            );
            let (low, _) = locate(&fine[HALF_BINS..2 * HALF_BINS], within).unwrap();
            assert_eq!(value_of(bin as u32, low), sorted[rank], "rank {rank}");
        }
        assert_eq!(quantile_ranks(5, 0.5), (2, None));
        assert_eq!(quantile_ranks(2, 0.5), (0, Some((1, 0.5))));
    }
}
