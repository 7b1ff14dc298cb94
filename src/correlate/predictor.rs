//! Conditioning of a multi-pass predictor so that sharp features (faults, narrow shear zones,
//! the kink at a vortex's radius) do not ring.
//!
//! Each refinement measures only the residual between frames deformed by the predictor, with
//! a top-hat window whose response is negative at wavelengths just shorter than the window:
//! the passes then amplify those wavelengths instead of removing them, and a step comes out
//! with an overshoot on either side (Schrijer & Scarano 2008). A Gaussian low-pass of the
//! predictor damps them below one — but, measured, only at the cost of the rise, and the
//! deformation along a predictor that has smoothed a step into a ramp still biases the
//! windows on its flanks. What works is to find the jumps ([`near_jumps`]) and measure there
//! without deformation (offset windows see each side's particles move together); Keys' cubic
//! interpolation of a step onto a finer grid overshoots too, so in the cells at jumps it is
//! limited to the range of the cell's four nodes ([`limit_to_cell`]).
//! Measurements: docs/sharp-features.md.

use crate::field::VectorField;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// How the predictor is carried from its grid onto a finer pass's vectors (in the cells at
/// jumps it is limited either way, when jumps are sought).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PredictorInterpolation {
    /// Keys' bicubic (a = −½): no chord error on curved profiles.
    #[default]
    Cubic,
    /// Keys' bicubic limited to the range of the four nodes around each vector everywhere
    /// (monotone, but with a chord error on smooth curved flows).
    Limited,
}

impl PredictorInterpolation {
    /// `cubic` or `limited`.
    pub fn parse(text: &str) -> Result<Self, String> {
        match text.trim() {
            "cubic" => Ok(PredictorInterpolation::Cubic),
            "limited" => Ok(PredictorInterpolation::Limited),
            _ => Err(format!("'{text}': expected cubic or limited")),
        }
    }
}

/// Separable Gaussian low-pass of u and v with σ = `sigma_px` (truncated at 3σ). Beyond the
/// grid's edges the field is continued by odd reflection about the edge vector, so that a
/// linear trend passes unchanged (a plain renormalised kernel would bias every edge vector of
/// a sheared field). Every vector must be finite (a filled predictor).
pub fn lowpass(field: &mut VectorField, sigma_px: f64) {
    let g = field.grid;
    let weights = |step: usize| {
        let sigma = sigma_px / step as f64;
        if sigma.is_nan() || sigma <= 0.1 {
            return vec![1.0];
        }
        let reach = (3.0 * sigma).ceil() as usize;
        let w: Vec<f64> = (0..=reach)
            .map(|j| (-0.5 * (j as f64 / sigma).powi(2)).exp())
            .collect();
        let total = w[0] + 2.0 * w[1..].iter().sum::<f64>();
        w.into_iter().map(|x| x / total).collect()
    };
    let (wx, wy) = (weights(g.step_x), weights(g.step_y));
    for values in [&mut field.u, &mut field.v] {
        if wx.len() > 1 && g.nx > 1 {
            for row in values.chunks_mut(g.nx) {
                convolve(row, 1, &wx);
            }
        }
        if wy.len() > 1 && g.ny > 1 {
            for ix in 0..g.nx {
                convolve(&mut values[ix..], g.nx, &wy);
            }
        }
    }
}

/// One line (every `stride`-th value of `line`) convolved with the symmetric half-kernel `w`.
fn convolve(line: &mut [f32], stride: usize, w: &[f64]) {
    let n = (line.len() - 1) / stride + 1;
    let src: Vec<f64> = (0..n).map(|i| line[i * stride] as f64).collect();
    let at = |i: isize| -> f64 {
        let last = n as isize - 1;
        if i < 0 {
            2.0 * src[0] - src[(-i).min(last) as usize]
        } else if i > last {
            2.0 * src[last as usize] - src[(2 * last - i).max(0) as usize]
        } else {
            src[i as usize]
        }
    };
    for i in 0..n {
        let c = i as isize;
        let mut sum = w[0] * src[i];
        for (j, &wj) in w.iter().enumerate().skip(1) {
            sum += wj * (at(c - j as isize) + at(c + j as isize));
        }
        line[i * stride] = sum as f32;
    }
}

/// The indices of the four vectors of `field` around (x, y) (the nearest cell at the edges).
pub fn cell(field: &VectorField, x: f64, y: f64) -> [usize; 4] {
    let g = &field.grid;
    let span = |pos: f64, first: f64, step: usize, n: usize| {
        let i = ((pos - first) / step as f64).floor().max(0.0) as usize;
        let i0 = i.min(n.saturating_sub(2));
        (i0, (i0 + 1).min(n - 1))
    };
    let (i0, i1) = span(x, g.x(0), g.step_x, g.nx);
    let (j0, j1) = span(y, g.y(0), g.step_y, g.ny);
    [
        j0 * g.nx + i0,
        j0 * g.nx + i1,
        j1 * g.nx + i0,
        j1 * g.nx + i1,
    ]
}

/// `(u, v)` clamped to the range of `field`'s vectors at `corners` (a [`cell`]).
pub fn limit_to_cell(field: &VectorField, corners: [usize; 4], (u, v): (f32, f32)) -> (f32, f32) {
    let range = |values: &[f32]| {
        corners
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &k| {
                (lo.min(values[k]), hi.max(values[k]))
            })
    };
    let ((ul, uh), (vl, vh)) = (range(&field.u), range(&field.v));
    (u.clamp(ul, uh), v.clamp(vl, vh))
}

/// Which vectors of `predictor` sit at a jump: where the RMS deviation of u or v from the
/// least-squares plane through the vectors within half a window (at least the eight
/// neighbours) exceeds `threshold` px, and their eight neighbours (whose deformed windows
/// still reach into the smoothed rise, and dip by about 1 % of the jump otherwise). A smooth flow is nearly planar across a window (a Rankine vortex of 5 px
/// at radius 256 deviates by under 0.1 px at its kink); the flank of a step by a quarter of
/// the jump and more.
pub fn near_jumps(predictor: &VectorField, threshold: f64) -> Vec<bool> {
    let g = &predictor.grid;
    let (hx, hy) = (
        ((g.window_x / 2) / g.step_x.max(1)).max(1),
        ((g.window_y / 2) / g.step_y.max(1)).max(1),
    );
    let mut out = vec![false; g.len()];
    // Rows in parallel: between the passes of a multi-pass run every other thread waits.
    out.par_chunks_mut(g.nx.max(1))
        .enumerate()
        .for_each(|(iy, row)| {
            let (y0, y1) = (iy.saturating_sub(hy), (iy + hy).min(g.ny - 1));
            for (ix, o) in row.iter_mut().enumerate() {
                let (x0, x1) = (ix.saturating_sub(hx), (ix + hx).min(g.nx - 1));
                let deviation = |values: &[f32]| plane_rms(values, g.nx, (x0, x1), (y0, y1));
                *o = deviation(&predictor.u) > threshold || deviation(&predictor.v) > threshold;
            }
        });
    let mut grown = out.clone();
    for iy in 0..g.ny {
        for ix in (0..g.nx).filter(|&ix| out[iy * g.nx + ix]) {
            for jy in iy.saturating_sub(1)..(iy + 2).min(g.ny) {
                for jx in ix.saturating_sub(1)..(ix + 2).min(g.nx) {
                    grown[jy * g.nx + jx] = true;
                }
            }
        }
    }
    grown
}

/// RMS residual of the least-squares plane through the block of `values` (rows of `nx`) over
/// columns `xs` and rows `ys` (inclusive). On a full rectangular block the centred column and
/// row indices are orthogonal to each other and to the constant, so the fit is three sums.
fn plane_rms(values: &[f32], nx: usize, xs: (usize, usize), ys: (usize, usize)) -> f64 {
    let (cx, cy) = ((xs.0 + xs.1) as f64 / 2.0, (ys.0 + ys.1) as f64 / 2.0);
    let (mut n, mut sum, mut sx, mut sy, mut sxx, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for j in ys.0..=ys.1 {
        for i in xs.0..=xs.1 {
            let (x, y, v) = (i as f64 - cx, j as f64 - cy, values[j * nx + i] as f64);
            n += 1.0;
            sum += v;
            sx += x * v;
            sy += y * v;
            sxx += x * x;
            syy += y * y;
        }
    }
    let (mean, bx, by) = (
        sum / n,
        if sxx > 0.0 { sx / sxx } else { 0.0 },
        if syy > 0.0 { sy / syy } else { 0.0 },
    );
    let mut ss = 0.0;
    for j in ys.0..=ys.1 {
        for i in xs.0..=xs.1 {
            let plane = mean + bx * (i as f64 - cx) + by * (j as f64 - cy);
            ss += (values[j * nx + i] as f64 - plane).powi(2);
        }
    }
    (ss / n).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Grid, GridSpec};

    fn field(f: impl Fn(f64, f64) -> f64) -> VectorField {
        let grid = Grid::new(&GridSpec::square(16, 8), 128, 96).unwrap();
        let mut field = VectorField::zeros(grid);
        for k in 0..grid.len() {
            let (x, y) = (grid.x(k % grid.nx), grid.y(k / grid.nx));
            field.u[k] = f(x, y) as f32;
            field.v[k] = -2.0 * f(x, y) as f32;
        }
        field
    }

    #[test]
    fn the_lowpass_keeps_linear_fields_up_to_the_edges_and_smooths_a_step() {
        let linear = |x: f64, y: f64| 0.03 * x - 0.02 * y + 1.5;
        let mut f = field(linear);
        lowpass(&mut f, 12.0);
        for k in 0..f.len() {
            let (x, y) = (f.grid.x(k % f.grid.nx), f.grid.y(k / f.grid.nx));
            assert!((f.u[k] as f64 - linear(x, y)).abs() < 1e-4, "{k}");
        }
        let mut step = field(|x, _| if x < 60.0 { 0.0 } else { 3.0 });
        lowpass(&mut step, 8.0);
        let row: Vec<f32> = step.u[..step.grid.nx].to_vec();
        assert!(row.windows(2).all(|p| p[1] >= p[0] - 1e-6), "{row:?}");
        assert!(row[0].abs() < 1e-4 && (row[row.len() - 1] - 3.0).abs() < 1e-4);
        assert!(row.iter().any(|&u| u > 0.3 && u < 2.7));
    }

    #[test]
    fn jumps_are_found_on_the_flanks_of_a_step_and_not_in_a_sheared_field() {
        let sheared = field(|x, y| 0.02 * x + 0.01 * y);
        assert!(!near_jumps(&sheared, 0.01).contains(&true));
        let step = field(|x, _| if x < 60.0 { 0.0 } else { 2.0 });
        let jumps = near_jumps(&step, 0.2);
        let row = &jumps[3 * step.grid.nx..4 * step.grid.nx];
        // Vectors at x = 7.5 + 8 i: those within a half window (8 px) of the step see it,
        // and their neighbours are added.
        let flagged: Vec<usize> = (0..row.len()).filter(|&i| row[i]).collect();
        assert_eq!(flagged, [5, 6, 7, 8], "{row:?}");
    }

    #[test]
    fn jumps_in_parallel_are_the_serial_sweep_of_every_vector() {
        // The sweep as it was, vector by vector, before the rows ran in parallel.
        fn serial(p: &VectorField, threshold: f64) -> Vec<bool> {
            let g = &p.grid;
            let (hx, hy) = (
                ((g.window_x / 2) / g.step_x.max(1)).max(1),
                ((g.window_y / 2) / g.step_y.max(1)).max(1),
            );
            let mut out = vec![false; g.len()];
            for iy in 0..g.ny {
                let (y0, y1) = (iy.saturating_sub(hy), (iy + hy).min(g.ny - 1));
                for ix in 0..g.nx {
                    let (x0, x1) = (ix.saturating_sub(hx), (ix + hx).min(g.nx - 1));
                    let dev = |values: &[f32]| plane_rms(values, g.nx, (x0, x1), (y0, y1));
                    out[iy * g.nx + ix] = dev(&p.u) > threshold || dev(&p.v) > threshold;
                }
            }
            let mut grown = out.clone();
            for iy in 0..g.ny {
                for ix in (0..g.nx).filter(|&ix| out[iy * g.nx + ix]) {
                    for jy in iy.saturating_sub(1)..(iy + 2).min(g.ny) {
                        for jx in ix.saturating_sub(1)..(ix + 2).min(g.nx) {
                            grown[jy * g.nx + jx] = true;
                        }
                    }
                }
            }
            grown
        }
        // A fault along a slanted line plus a ring of a vortex-like kink, on windows of two
        // sizes (half a window of one and of two steps).
        let f = |x: f64, y: f64| {
            let r = ((x - 70.0).powi(2) + (y - 40.0).powi(2)).sqrt();
            (if x + 0.4 * y < 80.0 { 0.0 } else { 1.7 }) + 0.05 * r.min(30.0)
        };
        for spec in [GridSpec::square(16, 8), GridSpec::square(32, 8)] {
            let grid = Grid::new(&spec, 160, 120).unwrap();
            let mut p = VectorField::zeros(grid);
            for k in 0..grid.len() {
                let (x, y) = (grid.x(k % grid.nx), grid.y(k / grid.nx));
                p.u[k] = f(x, y) as f32;
                p.v[k] = (0.5 * f(y, x)) as f32;
            }
            for threshold in [0.05, 0.2, 0.5] {
                let jumps = near_jumps(&p, threshold);
                assert!(jumps.contains(&true) && jumps.contains(&false));
                assert_eq!(jumps, serial(&p, threshold), "{spec:?} {threshold}");
            }
        }
    }

    #[test]
    fn a_limited_value_stays_within_its_cell() {
        let f = field(|x, _| if x < 60.0 { 0.0 } else { 3.0 });
        // Between the nodes at x = 55.5 and 63.5: anything outside [0, 3] is clamped.
        let limit = |x, y, uv| limit_to_cell(&f, cell(&f, x, y), uv);
        assert_eq!(limit(58.0, 30.0, (3.2, -6.5)), (3.0, -6.0));
        assert_eq!(limit(20.0, 30.0, (0.1, 0.0)), (0.0, 0.0));
        // Beyond the last node the nearest cell decides.
        assert_eq!(limit(500.0, 500.0, (2.0, -7.0)), (3.0, -6.0));
    }
}
