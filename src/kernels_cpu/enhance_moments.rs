//! Twin of `shaders/enhance_moments.wgsl`: per workgroup of [`GROUP_VALUES`] values, the count
//! of finite values, Σ (v − shift), Σ (v − shift)² and the count of values that are not whole
//! numbers (non-finite ones included), in f32; [`Moments::add`] folds them in f64 on the host.
//!
//! Bindings: 0 `params` (uniform [`MomentsParams`]), 1 `data` (storage f32), 2 `partials`
//! (storage `[f32; 4]`, one per workgroup).

use bytemuck::{Pod, Zeroable};

/// Values one workgroup reduces (`THREADS` invocations × 16).
pub const GROUP_VALUES: usize = super::enhance_minmax::THREADS * 16;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct MomentsParams {
    pub len: u32,
    pub shift: f32,
    pub _pad: [u32; 2],
}

/// The partial sums of one invocation's value.
#[inline]
fn contribution(v: f32, shift: f32) -> [f32; 4] {
    if v.is_finite() {
        let d = v - shift;
        [1.0, d, d * d, if v == v.floor() { 0.0 } else { 1.0 }]
    } else {
        [0.0, 0.0, 0.0, 1.0]
    }
}

/// The whole dispatch: one partial per group of [`GROUP_VALUES`] values.
pub fn run(p: &MomentsParams, data: &[f32], partials: &mut [[f32; 4]]) {
    for (group, out) in data[..p.len as usize]
        .chunks(GROUP_VALUES)
        .zip(partials.iter_mut())
    {
        *out = group.iter().fold([0.0; 4], |mut acc, &v| {
            for (a, c) in acc.iter_mut().zip(contribution(v, p.shift)) {
                *a += c;
            }
            acc
        });
    }
}

/// Partial sums of many groups (and bands) added in f64.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Moments {
    pub count: f64,
    pub sum: f64,
    pub sum_squares: f64,
    pub non_integer: f64,
    /// The shift the sums were taken from.
    pub shift: f64,
}

impl Moments {
    pub fn new(shift: f32) -> Self {
        Moments {
            shift: shift as f64,
            ..Default::default()
        }
    }

    pub fn add(&mut self, partials: &[[f32; 4]]) {
        for p in partials {
            self.count += p[0] as f64;
            self.sum += p[1] as f64;
            self.sum_squares += p[2] as f64;
            self.non_integer += p[3] as f64;
        }
    }

    /// Mean and population standard deviation of the finite values ((0, 0) without any).
    pub fn mean_std(&self) -> (f64, f64) {
        if self.count == 0.0 {
            return (0.0, 0.0);
        }
        let d = self.sum / self.count;
        let var = (self.sum_squares / self.count - d * d).max(0.0);
        (self.shift + d, var.sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_of_two_groups_equal_the_direct_ones() {
        let mut data: Vec<f32> = (0..GROUP_VALUES + 100)
            .map(|i| 30_000.0 + (i % 97) as f32)
            .collect();
        data[5] = f32::NAN;
        data[6] = 2.5;
        let p = MomentsParams {
            len: data.len() as u32,
            shift: 30_040.0,
            _pad: [0; 2],
        };
        let mut partials = vec![[0.0f32; 4]; 2];
        run(&p, &data, &mut partials);
        let mut m = Moments::new(p.shift);
        m.add(&partials);
        let finite: Vec<f64> = data
            .iter()
            .filter(|v| v.is_finite())
            .map(|&v| v as f64)
            .collect();
        let mean = finite.iter().sum::<f64>() / finite.len() as f64;
        let var = finite.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / finite.len() as f64;
        let (m_mean, m_std) = m.mean_std();
        assert_eq!(m.count, finite.len() as f64);
        assert_eq!(m.non_integer, 2.0);
        assert!((m_mean - mean).abs() < 1e-6 * mean, "{m_mean} vs {mean}");
        assert!((m_std - var.sqrt()).abs() < 1e-5 * var.sqrt(), "{m_std}");
    }
}
