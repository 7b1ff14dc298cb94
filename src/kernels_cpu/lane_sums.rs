//! Sums in `f64` over eight independent lanes. A single running `f64` sum is one chain of
//! dependent additions (about four cycles each) and cannot be vectorised; eight lanes
//! (element i goes to lane i mod 8, lanes added pairwise at the end) vectorise to two AVX
//! registers and keep the pipeline full. The order is fixed, so results are deterministic;
//! they differ from a single running sum only in the last bits of the `f64`, which the `f32`
//! means and variances the kernels keep do not see in practice.

/// Number of lanes.
pub const LANES: usize = 8;

/// Running lane sums.
#[derive(Clone, Copy, Debug, Default)]
pub struct Lanes([f64; LANES]);

impl Lanes {
    /// Adds `values` (element k to lane k mod 8, counted from the start of `values`).
    #[inline]
    pub fn add(&mut self, values: &[f32]) {
        let mut chunks = values.chunks_exact(LANES);
        for c in &mut chunks {
            for (l, &v) in self.0.iter_mut().zip(c) {
                *l += f64::from(v);
            }
        }
        for (l, &v) in self.0.iter_mut().zip(chunks.remainder()) {
            *l += f64::from(v);
        }
    }

    /// Adds one full chunk, element k to lane k: [`Self::add`] of eight values without the
    /// chunking, for loops that produce their values eight at a time.
    #[inline(always)]
    pub fn add8(&mut self, values: &[f32; LANES]) {
        for (l, &v) in self.0.iter_mut().zip(values) {
            *l += f64::from(v);
        }
    }

    /// Adds the squares (in `f64`) of one full chunk, element k to lane k.
    #[inline(always)]
    pub fn add8_squares(&mut self, values: &[f32; LANES]) {
        for (l, &v) in self.0.iter_mut().zip(values) {
            *l += f64::from(v) * f64::from(v);
        }
    }

    /// The running sums, lane k at index k, for loops that keep them in vector registers.
    #[inline(always)]
    pub fn lanes_mut(&mut self) -> &mut [f64; LANES] {
        &mut self.0
    }

    /// Adds one value to lane `k mod 8`.
    #[inline]
    pub fn add_at(&mut self, k: usize, v: f64) {
        self.0[k % LANES] += v;
    }

    /// The total: lanes added pairwise.
    #[inline]
    pub fn total(&self) -> f64 {
        let l = &self.0;
        ((l[0] + l[4]) + (l[2] + l[6])) + ((l[1] + l[5]) + (l[3] + l[7]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn total_of_every_length_matches_the_exact_sum() {
        for n in [0usize, 1, 7, 8, 9, 127, 128, 1000] {
            // Integers: every partial sum is exact in f64, so any order gives the same total.
            let v: Vec<f32> = (0..n).map(|i| ((i * 37) % 251) as f32 - 100.0).collect();
            let mut l = Lanes::default();
            l.add(&v);
            let exact: f64 = v.iter().map(|&x| f64::from(x)).sum();
            assert_eq!(l.total(), exact, "n = {n}");
            let mut m = Lanes::default();
            for (k, &x) in v.iter().enumerate() {
                m.add_at(k, f64::from(x));
            }
            assert_eq!(m.total(), exact);
        }
    }
}
