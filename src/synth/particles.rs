//! Particle settings and the seeding of particles over the image and a margin around it.

use super::rng::{Purpose, Rng};
use crate::error::{require, Error, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Particles seeded per random stream; fixed, so the particles never depend on the thread count.
const SEED_CHUNK: usize = 1 << 16;

/// Spots are truncated beyond this many σ: less than 1e-4 of a spot's mass lies outside.
pub const SPOT_EXTENT_SIGMA: f64 = 4.0;

/// How the particles of a synthetic image look.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ParticleSettings {
    /// Mean particle diameter in pixels, at e⁻² of the peak intensity (σ = diameter / 4).
    pub diameter: f64,
    /// Standard deviation of the diameter (normal, truncated at ±3 of it and at 0.5 px).
    pub diameter_sigma: f64,
    /// Particles per square pixel.
    pub density: f64,
    /// Peak intensity of a particle, uniform in [peak_min, peak_max], as a fraction of full scale
    /// (the peak of the continuous Gaussian; overlapping particles add and then saturate).
    pub peak_min: f64,
    pub peak_max: f64,
    /// Background level, fraction of full scale.
    pub background: f64,
    /// Standard deviation of additive Gaussian noise, in grey levels of the chosen bit depth.
    pub noise: f64,
    /// 8 or 16: grey values are whole numbers in 0..=255 or 0..=65535.
    pub bits: u32,
    /// Each particle's own motion on top of the flow, a new realisation every pair
    /// ([`super::Jitter`]); the exact field stays the flow's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jitter: Option<super::Jitter>,
}

impl Default for ParticleSettings {
    fn default() -> Self {
        ParticleSettings {
            diameter: 3.0,
            diameter_sigma: 0.5,
            density: 0.028,
            peak_min: 0.5,
            peak_max: 1.0,
            background: 0.0,
            noise: 0.0,
            bits: 8,
            jitter: None,
        }
    }
}

impl ParticleSettings {
    /// The largest grey value of the bit depth.
    pub fn full_scale(&self) -> f64 {
        if self.bits == 16 {
            65535.0
        } else {
            255.0
        }
    }

    /// Diameters are drawn from this closed range.
    pub fn diameter_range(&self) -> (f64, f64) {
        let lo = (self.diameter - 3.0 * self.diameter_sigma).max(0.5);
        let hi = (self.diameter + 3.0 * self.diameter_sigma).max(lo);
        (lo, hi)
    }

    /// Half-width in pixels of the largest spot: how far outside the image a particle can
    /// still light a pixel.
    pub fn max_spot_radius(&self) -> f64 {
        (SPOT_EXTENT_SIGMA * self.diameter_range().1 / 4.0).ceil()
    }

    /// Checks that every value is usable.
    pub fn validate(&self) -> Result<()> {
        require(
            self.diameter.is_finite() && self.diameter > 0.0 && self.diameter <= 200.0,
            || {
                format!(
                    "particle diameter {} px must be above 0 and at most 200",
                    self.diameter
                )
            },
        )?;
        require(
            self.diameter_sigma.is_finite() && self.diameter_sigma >= 0.0,
            || {
                format!(
                    "particle diameter sigma {} px must be at least 0",
                    self.diameter_sigma
                )
            },
        )?;
        require(
            self.density.is_finite() && self.density > 0.0 && self.density <= 10.0,
            || {
                format!(
                    "particle density {} per px² must be above 0 and at most 10",
                    self.density
                )
            },
        )?;
        require(
            self.peak_min.is_finite()
                && self.peak_max.is_finite()
                && 0.0 <= self.peak_min
                && self.peak_min <= self.peak_max,
            || {
                format!(
                    "peak intensity range {}..{} must satisfy 0 ≤ min ≤ max (fractions of full \
                     scale)",
                    self.peak_min, self.peak_max
                )
            },
        )?;
        require(
            self.background.is_finite() && (0.0..=1.0).contains(&self.background),
            || {
                format!(
                    "background {} must be a fraction of full scale in 0..1",
                    self.background
                )
            },
        )?;
        require(self.noise.is_finite() && self.noise >= 0.0, || {
            format!("noise sigma {} grey levels must be at least 0", self.noise)
        })?;
        require(self.bits == 8 || self.bits == 16, || {
            format!("bit depth {} must be 8 or 16", self.bits)
        })?;
        if let Some(j) = &self.jitter {
            j.validate()?;
        }
        Ok(())
    }
}

/// One particle: centre in pixels (x right, y down), spot σ in pixels, peak in grey levels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Particle {
    pub x: f64,
    pub y: f64,
    pub sigma: f32,
    pub peak: f32,
}

/// The rectangle over which particles are seeded: the image's pixel area
/// [−½, w − ½] × [−½, h − ½] grown by `margin` on every side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeedRegion {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
}

impl SeedRegion {
    pub fn around_image(width: usize, height: usize, margin: f64) -> Self {
        SeedRegion {
            x0: -0.5 - margin,
            y0: -0.5 - margin,
            x1: width as f64 - 0.5 + margin,
            y1: height as f64 - 0.5 + margin,
        }
    }

    pub fn area(&self) -> f64 {
        (self.x1 - self.x0) * (self.y1 - self.y0)
    }
}

/// Seeds round(density · area) particles uniformly over `region`, with random diameters and
/// peaks, from streams of `seed`.
pub fn seed_particles(
    region: &SeedRegion,
    settings: &ParticleSettings,
    seed: u64,
) -> Result<Vec<Particle>> {
    let count = (settings.density * region.area()).round();
    if count > u32::MAX as f64 {
        return Err(Error::Settings(format!(
            "{count} particles are more than the {} a synthetic image can hold",
            u32::MAX
        )));
    }
    let count = count as usize;
    let (d_lo, d_hi) = settings.diameter_range();
    let full = settings.full_scale();
    let mut particles = vec![
        Particle {
            x: 0.0,
            y: 0.0,
            sigma: 0.0,
            peak: 0.0,
        };
        count
    ];
    particles
        .par_chunks_mut(SEED_CHUNK)
        .enumerate()
        .for_each(|(chunk, out)| {
            let mut rng = Rng::stream(seed, Purpose::Particles, chunk as u64);
            for p in out {
                let x = region.x0 + rng.uniform() * (region.x1 - region.x0);
                let y = region.y0 + rng.uniform() * (region.y1 - region.y0);
                let d =
                    (settings.diameter + settings.diameter_sigma * rng.normal()).clamp(d_lo, d_hi);
                let peak =
                    settings.peak_min + rng.uniform() * (settings.peak_max - settings.peak_min);
                *p = Particle {
                    x,
                    y,
                    sigma: (d / 4.0) as f32,
                    peak: (peak * full) as f32,
                };
            }
        });
    Ok(particles)
}
