//! A tabulated error function for rasterising spots: about 20 erf evaluations per particle and
//! 10⁷ particles per frame make libm's erf the bottleneck. Linear interpolation on a 1/1024
//! grid is within 2·10⁻⁷ of erf, far below one grey level of a 16-bit image, and a spot's mass
//! is unaffected because the pixel factors telescope.

use std::sync::OnceLock;

/// Table steps per unit of the argument.
const STEPS: f64 = 1024.0;
/// Beyond this |t|, erf(t) = ±1 to within 2·10⁻¹⁷.
const LIMIT: f64 = 6.0;
/// Entries: erf(i / STEPS) for i = 0 ..= LIMIT·STEPS, and one more so that every lookup has an
/// upper neighbour.
const LEN: usize = 6 * 1024 + 2;

fn table() -> &'static [f32; LEN] {
    static TABLE: OnceLock<Box<[f32; LEN]>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = Box::new([0f32; LEN]);
        for (i, v) in t.iter_mut().enumerate() {
            *v = libm::erf(i as f64 / STEPS) as f32;
        }
        t
    })
}

/// A tabulated erf, shared by all calls.
#[derive(Clone, Copy)]
pub(crate) struct Erf {
    table: &'static [f32; LEN],
}

impl Erf {
    pub fn new() -> Self {
        Erf { table: table() }
    }

    /// Branch-free: |t| is clamped to the end of the table, where erf is 1 in f32.
    #[inline]
    pub fn eval(&self, t: f64) -> f64 {
        let s = t.abs().min(LIMIT) * STEPS;
        let i = (s as i32 as usize).min(LEN - 2);
        let f = s - i as f64;
        let lo = self.table[i] as f64;
        let hi = self.table[i + 1] as f64;
        (lo + f * (hi - lo)).copysign(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_matches_libm() {
        let erf = Erf::new();
        let mut worst: f64 = 0.0;
        for k in -80_000..=80_000 {
            let t = k as f64 * 1e-4 + 0.37e-5;
            worst = worst.max((erf.eval(t) - libm::erf(t)).abs());
        }
        assert!(worst < 2e-7, "worst error {worst}");
        assert_eq!(erf.eval(7.0), 1.0);
        assert_eq!(erf.eval(-9.0), -1.0);
        assert_eq!(erf.eval(0.0), 0.0);
    }
}
