//! Grain-scale decorrelation: on top of the flow, every particle (or grain of a real texture)
//! moves a little on its own. The own motion is a random field j(x) per frame pair, stationary
//! and Gaussian-correlated — each component has standard deviation σ and correlation
//! σ²·exp(−r²/(2ℓ²)) — so that neighbouring particles within ℓ move together and particles
//! farther apart independently. The exact field of a pair stays the smooth flow: what a PIV
//! window should report is the flow, and the jitter is the noise it must average out.
//!
//! The field is a sum of random Fourier modes (spectral method, Shinozuka & Deodatis 1991):
//! j(x) = σ·√(2/M)·Σ cos(kₘ·x + φₘ) with kₘ drawn from the Gaussian spectrum N(0, I/ℓ²) and φₘ
//! uniform. Its covariance is exactly the Gaussian one, it is defined everywhere (particles of
//! the seeding margin too), and it is a function of (seed, pair) alone.

use super::rng::{Purpose, Rng};
use crate::error::{require, Result};
use serde::{Deserialize, Serialize};

/// Fourier modes per component: enough for the one-point distribution to be Gaussian to a
/// few per cent (central limit) at a cost that stays far below rendering's.
pub const JITTER_MODES: usize = 256;

/// Amplitude and correlation length of the own motion of the particles.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Jitter {
    /// Standard deviation of each displacement component, pixels.
    pub sigma: f64,
    /// Correlation length ℓ, pixels: the correlation falls to e^(−½) at distance ℓ.
    pub length: f64,
}

/// The correlation length when none is given: a few grain diameters of sand imaged at about a
/// pixel per grain.
pub const DEFAULT_JITTER_LENGTH: f64 = 3.0;

impl Jitter {
    pub fn validate(&self) -> Result<()> {
        require(
            self.sigma.is_finite() && (0.0..=10.0).contains(&self.sigma),
            || format!("jitter sigma {} px must be in 0..10", self.sigma),
        )?;
        require(
            self.length.is_finite() && self.length > 0.0 && self.length <= 1000.0,
            || {
                format!(
                    "jitter correlation length {} px must be above 0 and at most 1000",
                    self.length
                )
            },
        )
    }

    /// A bound on |j| per component for seeding margins: the amplitude of the mode sum.
    pub fn max_component(&self) -> f64 {
        self.sigma * (2.0 * JITTER_MODES as f64).sqrt()
    }
}

/// One realisation of the own-motion field: that of pair `pair` under `seed`.
#[derive(Clone, Debug)]
pub struct JitterField {
    /// Per component: (kx, ky, phase) of each mode.
    modes: [Vec<(f64, f64, f64)>; 2],
    amplitude: f64,
}

impl JitterField {
    pub fn new(jitter: &Jitter, seed: u64, pair: u64) -> Self {
        let mut rng = Rng::stream(seed, Purpose::Jitter, pair);
        let mut component = || {
            (0..JITTER_MODES)
                .map(|_| {
                    let kx = rng.normal() / jitter.length;
                    let ky = rng.normal() / jitter.length;
                    (kx, ky, std::f64::consts::TAU * rng.uniform())
                })
                .collect::<Vec<_>>()
        };
        let u = component();
        let v = component();
        JitterField {
            modes: [u, v],
            amplitude: jitter.sigma * (2.0 / JITTER_MODES as f64).sqrt(),
        }
    }

    /// The own displacement (u, v) in pixels of a particle at (x, y).
    pub fn at(&self, x: f64, y: f64) -> (f64, f64) {
        let sum = |modes: &[(f64, f64, f64)]| {
            modes
                .iter()
                .map(|&(kx, ky, p)| (kx * x + ky * y + p).cos())
                .sum::<f64>()
        };
        (
            self.amplitude * sum(&self.modes[0]),
            self.amplitude * sum(&self.modes[1]),
        )
    }

    /// The field at every pixel of a `width × height` frame, row-major (u, v): for warping a
    /// real texture, where evaluating every mode at every step of a fixed-point search would
    /// dominate the cost.
    pub fn tabulate(&self, width: usize, height: usize) -> (Vec<f64>, Vec<f64>) {
        use rayon::prelude::*;
        let rows: Vec<(Vec<f64>, Vec<f64>)> = (0..height)
            .into_par_iter()
            .map(|y| (0..width).map(|x| self.at(x as f64, y as f64)).unzip())
            .collect();
        let mut u = Vec::with_capacity(width * height);
        let mut v = Vec::with_capacity(width * height);
        for (ru, rv) in rows {
            u.extend(ru);
            v.extend(rv);
        }
        (u, v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_field_has_its_variance_and_correlation_length() {
        let j = Jitter {
            sigma: 0.4,
            length: 3.0,
        };
        // Averages over independent realisations at a fixed pair of points.
        let (mut s2, mut cov_l, mut cov_3l) = (0.0, 0.0, 0.0);
        let n = 2000;
        for pair in 0..n {
            let f = JitterField::new(&j, 5, pair);
            let (u0, v0) = f.at(10.3, 20.7);
            let (ul, _) = f.at(13.3, 20.7);
            let (u3, _) = f.at(19.3, 20.7);
            s2 += u0 * u0 + v0 * v0;
            cov_l += u0 * ul;
            cov_3l += u0 * u3;
        }
        let var = s2 / (2 * n) as f64;
        let n = n as f64;
        assert!((var.sqrt() - 0.4).abs() < 0.02, "σ {}", var.sqrt());
        // exp(−½) = 0.607 at one length, exp(−4.5) ≈ 0.011 at three.
        let rho = cov_l / n / 0.16;
        assert!((rho - 0.607).abs() < 0.06, "ρ(ℓ) {rho}");
        assert!((cov_3l / n / 0.16).abs() < 0.06);
    }

    #[test]
    fn bad_jitter_is_named() {
        for j in [
            Jitter {
                sigma: -0.1,
                length: 3.0,
            },
            Jitter {
                sigma: 0.3,
                length: 0.0,
            },
        ] {
            assert!(j.validate().unwrap_err().to_string().contains("jitter"));
        }
    }
}
