//! Order statistics of a frame's grey levels, for the steps that set levels by rank.

use crate::kernels_cpu::enhance_histogram::quantile_ranks;
use crate::kernels_cpu::enhance_minmax::{key, value as from_key};
use rayon::prelude::*;

/// The q-quantile (0 ≤ q ≤ 1) of the finite values, linear between neighbouring order
/// statistics (the convention of numpy's default); 0 for an image without finite values.
pub fn quantile(data: &[f32], q: f64) -> f32 {
    quantiles(data, [q])[0]
}

/// Several quantiles (`qs` ascending) from two parallel passes over the data: a histogram of
/// the upper 16 bits of each finite value's order-preserving bit pattern finds the buckets of
/// the order statistics needed, a histogram of the lower 16 bits within those buckets finds
/// them exactly.
pub fn quantiles<const N: usize>(data: &[f32], qs: [f64; N]) -> [f32; N] {
    let upper = histogram(data, 1, |key| Some((key >> 16) as usize));
    let count: usize = upper.iter().sum();
    if count == 0 {
        return [0.0; N];
    }
    let picks = qs.map(|q| quantile_ranks(count as u64, q));
    // The ranks wanted: each pick's order statistic, and the next one where it interpolates.
    let mut ranks: Vec<usize> = picks
        .iter()
        .flat_map(|&(k, next)| [Some(k), next.map(|(k1, _)| k1)])
        .flatten()
        .map(|r| r as usize)
        .collect();
    ranks.sort_unstable();
    ranks.dedup();
    let values = order_statistics(data, &upper, &ranks);
    let value = |k: u64| values[ranks.binary_search(&(k as usize)).expect("a rank wanted")];
    picks.map(|(k, next)| {
        let below = value(k);
        match next {
            None => below,
            Some((k1, frac)) => (below as f64 + frac * (value(k1) as f64 - below as f64)) as f32,
        }
    })
}

/// The values of the given ranks (ascending, 0 the least) among the finite values, whose
/// upper-16-bit histogram is `upper`.
fn order_statistics(data: &[f32], upper: &[usize], ranks: &[usize]) -> Vec<f32> {
    // Each rank's bucket and its rank within the bucket.
    let mut at = Vec::with_capacity(ranks.len());
    let (mut bucket, mut below) = (0, 0);
    for &r in ranks {
        while below + upper[bucket] <= r {
            below += upper[bucket];
            bucket += 1;
        }
        at.push((bucket, r - below));
    }
    let mut buckets: Vec<usize> = at.iter().map(|a| a.0).collect();
    buckets.dedup();
    let mut slot = vec![usize::MAX; upper.len()];
    for (i, &b) in buckets.iter().enumerate() {
        slot[b] = i;
    }
    let lower = histogram(data, buckets.len(), |key| {
        let s = slot[(key >> 16) as usize];
        (s != usize::MAX).then_some(s << 16 | (key & 0xFFFF) as usize)
    });
    at.iter()
        .map(|&(b, mut r)| {
            let s = slot[b];
            let counts = &lower[s << 16..(s + 1) << 16];
            let mut low = 0;
            while counts[low] <= r {
                r -= counts[low];
                low += 1;
            }
            from_key((b << 16 | low) as u32)
        })
        .collect()
}

/// Counts of `index(key)` (`buckets` · 65 536 slots) over the finite values, in parallel.
fn histogram(
    data: &[f32],
    buckets: usize,
    index: impl Fn(u32) -> Option<usize> + Sync,
) -> Vec<usize> {
    let slots = buckets << 16;
    data.par_chunks(1 << 20)
        .map(|chunk| {
            let mut counts = vec![0u32; slots];
            for &v in chunk.iter().filter(|v| v.is_finite()) {
                if let Some(i) = index(key(v)) {
                    counts[i] += 1;
                }
            }
            counts
        })
        .fold(
            || vec![0usize; slots],
            |mut sum, counts| {
                sum.iter_mut()
                    .zip(counts)
                    .for_each(|(s, c)| *s += c as usize);
                sum
            },
        )
        .reduce(
            || vec![0usize; slots],
            |mut a, b| {
                a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
                a
            },
        )
}

/// Mean and population standard deviation of the finite values, in f64 (16-bit squares).
pub fn mean_std(data: &[f32]) -> (f64, f64) {
    let (mut n, mut s, mut s2) = (0usize, 0.0f64, 0.0f64);
    for &x in data.iter().filter(|x| x.is_finite()) {
        n += 1;
        s += x as f64;
        s2 += (x as f64) * (x as f64);
    }
    if n == 0 {
        return (0.0, 0.0);
    }
    let mean = s / n as f64;
    (mean, (s2 / n as f64 - mean * mean).max(0.0).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_between_order_statistics() {
        let data = [5.0, 1.0, 3.0, 2.0, f32::NAN, 4.0];
        assert_eq!(quantile(&data, 0.5), 3.0);
        assert_eq!(quantile(&data, 0.0), 1.0);
        assert_eq!(quantile(&data, 1.0), 5.0);
        assert!((quantile(&data, 0.1) - 1.4).abs() < 1e-6);
        assert_eq!(quantile(&[2.0, 4.0], 0.5), 3.0);
        assert_eq!(
            quantiles(&data, [0.1, 0.5, 0.5, 1.0]),
            [quantile(&data, 0.1), 3.0, 3.0, 5.0]
        );
    }

    /// Exact order statistics against sorting, on values of every kind: NaN, ±0, ±∞, repeats
    /// and random bit patterns (subnormals and extremes included).
    #[test]
    fn quantiles_equal_sorting_bit_for_bit() {
        let mut seed = 7u64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        for trial in 0..200 {
            let n = (rnd() % 3000) as usize;
            let data: Vec<f32> = (0..n)
                .map(|_| match rnd() % 20 {
                    0 => f32::NAN,
                    1 => -0.0,
                    2 => 0.0,
                    3 => f32::INFINITY,
                    4 => f32::NEG_INFINITY,
                    5..=9 => (rnd() % 50) as f32,
                    _ => f32::from_bits(rnd() as u32),
                })
                .collect();
            let mut sorted: Vec<f32> = data.iter().copied().filter(|v| v.is_finite()).collect();
            sorted.sort_by(f32::total_cmp);
            let qs = [0.0, 0.013 * (trial % 7) as f64, 0.5, 0.97, 1.0];
            let got = quantiles(&data, qs);
            for (q, g) in qs.into_iter().zip(got) {
                let want = if sorted.is_empty() {
                    0.0
                } else {
                    let pos = q * (sorted.len() - 1) as f64;
                    let (k, frac) = (pos.floor() as usize, pos - pos.floor());
                    if frac == 0.0 || k + 1 == sorted.len() {
                        sorted[k]
                    } else {
                        let (a, b) = (sorted[k] as f64, sorted[k + 1] as f64);
                        (a + frac * (b - a)) as f32
                    }
                };
                assert!(
                    g.to_bits() == want.to_bits() || (g.is_nan() && want.is_nan()),
                    "trial {trial}, q {q}: {g} != {want}"
                );
            }
        }
    }
}
