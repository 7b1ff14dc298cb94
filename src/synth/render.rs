//! Rasterising particles: integrated Gaussian spots, rendered in parallel by horizontal bands.
//!
//! A pixel's value is the integral of the particle's Gaussian over the pixel's area, which is
//! separable: per particle, 2·(2r + 2) erf evaluations give the x and y factors and the spot is
//! their outer product. Point sampling instead would bias sub-pixel positions of small spots.
//!
//! Particles are bucketed by the bands of rows their spot touches; each band sums its
//! particles in their original order into its own rows, so there are no locks and the sums, hence the
//! images, are identical for any number of threads.

use super::erf::Erf;
use super::particles::{Particle, ParticleSettings, SPOT_EXTENT_SIGMA};
use super::rng::{Purpose, Rng};
use crate::image::Image;
use rayon::prelude::*;

/// Rows per band: small enough to balance the load, large enough that few spots straddle two.
const BAND_ROWS: usize = 32;
/// Particles bucketed per task.
const BUCKET_CHUNK: usize = 1 << 18;

/// ⌊x⌋ without a libm call (x86-64's baseline has no rounding instruction).
#[inline]
fn floor_i64(x: f64) -> i64 {
    let i = x as i64;
    i - i64::from((i as f64) > x)
}

/// The integer box a particle's spot covers: centre pixel (column, row) and half-width r.
#[inline]
fn spot_box(p: &Particle) -> (i64, i64, i64) {
    let r = -floor_i64(-SPOT_EXTENT_SIGMA * p.sigma as f64);
    (floor_i64(p.x + 0.5), floor_i64(p.y + 0.5), r)
}

/// The bands (first, last) a particle's spot touches, if it touches the image at all.
#[inline]
fn bands_of(p: &Particle, w: i64, h: i64) -> Option<(usize, usize)> {
    let (jc, ic, r) = spot_box(p);
    if jc + r < 0 || jc - r >= w || ic + r < 0 || ic - r >= h {
        return None;
    }
    Some((
        (ic - r).max(0) as usize / BAND_ROWS,
        (ic + r).min(h - 1) as usize / BAND_ROWS,
    ))
}

/// For each chunk of particles (in order), for each band, copies of the particles whose spot
/// touches that band. Copies, not indices: a band reading scattered particles from a large
/// array spends its time on cache and TLB misses.
fn bucket(width: usize, height: usize, particles: &[Particle]) -> Vec<Vec<Vec<Particle>>> {
    let bands = height.div_ceil(BAND_ROWS);
    let (w, h) = (width as i64, height as i64);
    particles
        .par_chunks(BUCKET_CHUNK)
        .map(|chunk| {
            let mut counts = vec![0usize; bands];
            for p in chunk {
                if let Some((first, last)) = bands_of(p, w, h) {
                    for c in &mut counts[first..=last] {
                        *c += 1;
                    }
                }
            }
            let mut lists: Vec<Vec<Particle>> =
                counts.iter().map(|&n| Vec::with_capacity(n)).collect();
            for p in chunk {
                if let Some((first, last)) = bands_of(p, w, h) {
                    for list in &mut lists[first..=last] {
                        list.push(*p);
                    }
                }
            }
            lists
        })
        .collect()
}

/// Adds the part of one particle's spot that falls in `band` (rows `y0..y0 + rows`).
fn splat(
    p: &Particle,
    band: &mut [f32],
    width: usize,
    y0: usize,
    erf: Erf,
    fx: &mut Vec<f32>,
    fy: &mut Vec<f32>,
) {
    let rows = band.len() / width;
    let (jc, ic, r) = spot_box(p);
    let j0 = (jc - r).max(0);
    let j1 = (jc + r).min(width as i64 - 1);
    let i0 = (ic - r).max(y0 as i64);
    let i1 = (ic + r).min((y0 + rows) as i64 - 1);
    if j0 > j1 || i0 > i1 {
        return;
    }
    let sigma = p.sigma as f64;
    let inv = 1.0 / (std::f64::consts::SQRT_2 * sigma);
    // ∫∫ A·exp(−r²/2σ²) over a pixel = A·(π/2)·σ²·Δerf_x·Δerf_y.
    let amp = p.peak as f64 * std::f64::consts::FRAC_PI_2 * sigma * sigma;
    axis_factors(erf, p.x, j0, j1, inv, 1.0, fx);
    axis_factors(erf, p.y, i0, i1, inv, amp, fy);
    let (j0, i0) = (j0 as usize, i0 as usize);
    for (k, &f) in fy.iter().enumerate() {
        let start = (i0 - y0 + k) * width + j0;
        let row = &mut band[start..start + fx.len()];
        for (o, &g) in row.iter_mut().zip(fx.iter()) {
            *o += f * g;
        }
    }
}

/// `scale`·(erf((n + ½ − c)·inv) − erf((n − ½ − c)·inv)) for pixels n = lo..=hi.
fn axis_factors(erf: Erf, c: f64, lo: i64, hi: i64, inv: f64, scale: f64, out: &mut Vec<f32>) {
    out.clear();
    let t0 = (lo as f64 - 0.5 - c) * inv;
    let mut prev = erf.eval(t0);
    out.extend((1..hi - lo + 2).map(|k| {
        let next = erf.eval(t0 + k as f64 * inv);
        let f = scale * (next - prev);
        prev = next;
        f as f32
    }));
}

/// Renders all particles band by band; `finish(row_index, row)` post-processes each row once
/// its band is complete.
fn render_bands<F>(width: usize, height: usize, particles: &[Particle], finish: F) -> Image
where
    F: Fn(usize, &mut [f32]) + Sync,
{
    let mut data = vec![0f32; width * height];
    if width == 0 || height == 0 {
        return Image {
            width,
            height,
            data,
        };
    }
    let buckets = bucket(width, height, particles);
    let erf = Erf::new();
    data.par_chunks_mut(BAND_ROWS * width)
        .enumerate()
        .for_each(|(b, band)| {
            let y0 = b * BAND_ROWS;
            let (mut fx, mut fy) = (Vec::new(), Vec::new());
            for chunk in &buckets {
                for p in &chunk[b] {
                    splat(p, band, width, y0, erf, &mut fx, &mut fy);
                }
            }
            for (k, row) in band.chunks_mut(width).enumerate() {
                finish(y0 + k, row);
            }
        });
    Image {
        width,
        height,
        data,
    }
}

/// The sum of the particles' spots, in grey levels, without background, noise, saturation or
/// quantisation: the ideal image, for checks of the rasterisation itself.
pub fn splat_particles(width: usize, height: usize, particles: &[Particle]) -> Image {
    render_bands(width, height, particles, |_, _| {})
}

/// Frame number `frame` of a synthetic recording: spots + background + noise, saturated and
/// rounded to whole grey levels of the bit depth. Noise comes from one stream per (frame, row).
pub(crate) fn render_frame(
    width: usize,
    height: usize,
    particles: &[Particle],
    settings: &ParticleSettings,
    seed: u64,
    frame: u64,
) -> Image {
    let full = settings.full_scale();
    let background = settings.background * full;
    let noise = settings.noise;
    render_bands(width, height, particles, |y, row| {
        let mut rng =
            (noise > 0.0).then(|| Rng::stream(seed, Purpose::Noise, (frame << 32) ^ y as u64));
        for value in row {
            let mut g = *value as f64 + background;
            if let Some(rng) = rng.as_mut() {
                g += noise * rng.normal();
            }
            // Clamp, then round half up by truncation (no libm call in the hot loop).
            *value = ((g.clamp(0.0, full) + 0.5) as u32) as f32;
        }
    })
}
