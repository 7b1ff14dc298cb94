//! Synthetic particle images with exactly known displacement fields (DESIGN §5).
//!
//! Particles are Gaussian spots integrated over each pixel's area, seeded uniformly over the
//! image and a margin around it (so that particles entering the view exist in frame A), moved by
//! an analytic [`Flow`], and rendered to whole grey levels of an 8- or 16-bit depth, so the
//! frames round-trip through TIFF exactly.
//!
//! A pair satisfies the project convention B(x + d(x)) ≈ A(x): frame A shows particles at p,
//! frame B at p + d(p). A series applies the same map frame after frame and injects nothing,
//! so a particle-free gap grows behind the margin (as in the TecPIV paper). With a
//! [`Jitter`] each particle also moves on its own by a random grain-scale field, new every
//! pair, and the exact field stays the flow's.
//!
//! Everything is a function of the seed: particles and noise come from fixed, addressable random
//! streams and each pixel sums its particles in a fixed order, so the thread count never changes
//! a single bit.
//!
//! ```
//! use tecpiv::synth::{Flow, ParticleSettings, render_pair};
//! let flow = Flow::Uniform { u: 1.3, v: -0.7 };
//! let (a, b) = render_pair(64, 48, &ParticleSettings::default(), &flow, 7);
//! assert_eq!((a.width, b.height), (64, 48));
//! ```

mod erf;
mod exact;
mod flow;
mod jitter;
mod particles;
mod render;
mod rng;
pub mod texture;
pub mod warp;

pub use exact::{exact_cumulative_field, exact_field};
pub use flow::{Axis, Flow, Gradient};
pub use jitter::{Jitter, JitterField, DEFAULT_JITTER_LENGTH, JITTER_MODES};
pub use particles::{seed_particles, Particle, ParticleSettings, SeedRegion, SPOT_EXTENT_SIGMA};
pub use render::splat_particles;

use crate::error::{Error, Result};
use crate::image::Image;
use rayon::prelude::*;

/// Renders frames A and B of a pair of `width × height`.
///
/// # Panics
/// If the settings or the flow are invalid (see [`ParticleSettings::validate`],
/// [`Flow::validate`]); use [`try_render_pair`] for an error instead.
pub fn render_pair(
    width: usize,
    height: usize,
    settings: &ParticleSettings,
    flow: &Flow,
    seed: u64,
) -> (Image, Image) {
    match try_render_pair(width, height, settings, flow, seed) {
        Ok(pair) => pair,
        Err(e) => panic!("render_pair: {e}"),
    }
}

/// Renders frames A and B of a pair; the first two frames of [`render_series`] with the same
/// arguments.
pub fn try_render_pair(
    width: usize,
    height: usize,
    settings: &ParticleSettings,
    flow: &Flow,
    seed: u64,
) -> Result<(Image, Image)> {
    let mut series = render_series(width, height, settings, flow, seed, 2)?;
    match (series.next(), series.next()) {
        (Some(a), Some(b)) => Ok((a, b)),
        _ => unreachable!("a series of two frames yields two frames"),
    }
}

/// A lazily rendered series: each call to `next` advects the particles one step and renders
/// one frame, so only the particles and the current frame are held in memory.
pub struct Series {
    width: usize,
    height: usize,
    settings: ParticleSettings,
    flow: Flow,
    seed: u64,
    frames: usize,
    rendered: usize,
    particles: Vec<Particle>,
}

/// A series of `frames` frames: frame 0 from the seeded particles, frame k + 1 from
/// p_{k+1} = p_k + d(p_k), which is exact because a [`Flow`] is a per-pair displacement map.
/// The seeding margin covers one step of displacement plus the largest spot, so no particle is
/// ever injected and the gap behind the inflow side grows by one step per frame.
pub fn render_series(
    width: usize,
    height: usize,
    settings: &ParticleSettings,
    flow: &Flow,
    seed: u64,
    frames: usize,
) -> Result<Series> {
    settings.validate()?;
    flow.validate()?;
    if width == 0 || height == 0 {
        return Err(Error::Settings(format!(
            "synthetic image size {width}×{height} must be at least 1×1"
        )));
    }
    let region =
        SeedRegion::around_image(width, height, seeding_margin(width, height, settings, flow));
    let particles = seed_particles(&region, settings, seed)?;
    Ok(Series {
        width,
        height,
        settings: settings.clone(),
        flow: flow.clone(),
        seed,
        frames,
        rendered: 0,
        particles,
    })
}

/// Bytes a series of `width × height` needs at its peak, over-estimated: the seeded particles
/// (the image and its seeding margin at the settings' density), the rendered frame (f32), its
/// encoded copy and the writer's buffer (up to 16 bit).
pub fn memory_estimate(
    width: usize,
    height: usize,
    settings: &ParticleSettings,
    flow: &Flow,
) -> u64 {
    let region =
        SeedRegion::around_image(width, height, seeding_margin(width, height, settings, flow));
    let particles = (region.area() * settings.density).max(0.0) * 1.1;
    let pixels = width as f64 * height as f64;
    (particles * std::mem::size_of::<Particle>() as f64 + pixels * (4.0 + 2.0 + 2.0)) as u64
}

impl Series {
    /// Particle positions of the most recently rendered frame (of frame 0 before the first).
    pub fn particles(&self) -> &[Particle] {
        &self.particles
    }

    /// Frames rendered so far.
    pub fn rendered(&self) -> usize {
        self.rendered
    }
}

impl Iterator for Series {
    type Item = Image;

    fn next(&mut self) -> Option<Image> {
        if self.rendered >= self.frames {
            return None;
        }
        if self.rendered > 0 {
            let flow = &self.flow;
            let jitter = self
                .settings
                .jitter
                .map(|j| JitterField::new(&j, self.seed, self.rendered as u64 - 1));
            self.particles.par_iter_mut().for_each(|p| {
                let (u, v) = flow.displacement(p.x, p.y);
                let (ju, jv) = jitter.as_ref().map_or((0.0, 0.0), |j| j.at(p.x, p.y));
                p.x += u + ju;
                p.y += v + jv;
            });
        }
        let frame = render::render_frame(
            self.width,
            self.height,
            &self.particles,
            &self.settings,
            self.seed,
            self.rendered as u64,
        );
        self.rendered += 1;
        Some(frame)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = self.frames - self.rendered;
        (left, Some(left))
    }
}

impl ExactSizeIterator for Series {}

/// How far outside the image particles are seeded: one step of the largest displacement that
/// can carry a particle into view (with the jitter's largest own motion), plus the largest
/// spot's half-width and a pixel.
pub fn seeding_margin(
    width: usize,
    height: usize,
    settings: &ParticleSettings,
    flow: &Flow,
) -> f64 {
    // |d| may grow with distance (rotation): iterate the bound over the grown rectangle.
    let cap = width.max(height) as f64;
    let mut margin: f64 = 0.0;
    for _ in 0..32 {
        let r = SeedRegion::around_image(width, height, margin);
        let next = flow.max_displacement_in(r.x0, r.y0, r.x1, r.y1).min(cap);
        if next - margin < 1e-3 {
            margin = margin.max(next);
            break;
        }
        margin = next;
    }
    let own = settings.jitter.map_or(0.0, |j| j.max_component().min(cap));
    (margin + own).ceil() + settings.max_spot_radius() + 1.0
}
