//! A tabulated error function for rasterising spots: about 20 erf evaluations per particle and
//! 10⁷ particles per frame make libm's erf the bottleneck. Linear interpolation on a 1/1024
//! grid is within 2·10⁻⁷ of erf, far below one grey level of a 16-bit image, and a spot's mass
//! is unaffected because the pixel factors telescope.

use std::sync::OnceLock;

/// Table steps per unit of the argument.
const STEPS: f64 = 1024.0;
/// Beyond this |t|, erf(t) = ±1 to within 2·10⁻¹⁷.
const LIMIT: f64 = 6.0;

fn table() -> &'static [f32] {
    static TABLE: OnceLock<Vec<f32>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let n = (LIMIT * STEPS) as usize;
        (0..=n + 1)
            .map(|i| libm::erf(i as f64 / STEPS) as f32)
            .collect()
    })
}

/// A tabulated erf, shared by all calls.
#[derive(Clone, Copy)]
pub(crate) struct Erf {
    table: &'static [f32],
}

impl Erf {
    pub fn new() -> Self {
        Erf { table: table() }
    }

    #[inline]
    pub fn eval(&self, t: f64) -> f64 {
        let a = t.abs();
        if a >= LIMIT {
            return t.signum();
        }
        let s = a * STEPS;
        let i = s as usize; // s ≥ 0: truncation is floor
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
