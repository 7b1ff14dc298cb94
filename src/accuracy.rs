//! Error of a measured field against an exact one: RMS and mean per component over the valid
//! vectors, excluding a border (vectors whose window touches the image edge see particles
//! entering and leaving and are not representative).

use crate::field::{Status, VectorField};

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorStats {
    /// Vectors compared (valid ones inside the border).
    pub count: usize,
    /// Vectors inside the border that were not valid.
    pub invalid: usize,
    pub mean_u: f64,
    pub mean_v: f64,
    pub rms_u: f64,
    pub rms_v: f64,
    /// RMS of the error vector's length.
    pub rms: f64,
    pub max: f64,
}

impl std::fmt::Display for ErrorStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} vectors ({} invalid): RMS error {:.4} px (u {:.4}, v {:.4}), mean error u {:+.4}, v {:+.4}, max {:.4} px",
            self.count, self.invalid, self.rms, self.rms_u, self.rms_v, self.mean_u, self.mean_v, self.max
        )
    }
}

/// Compares `measured` with `exact` (same grid), skipping `border` rows/columns of vectors at
/// each edge.
pub fn compare(measured: &VectorField, exact: &VectorField, border: usize) -> ErrorStats {
    assert_eq!(measured.grid, exact.grid, "fields on different grids");
    let g = &measured.grid;
    let mut s = ErrorStats::default();
    let (mut su, mut sv, mut su2, mut sv2) = (0.0, 0.0, 0.0, 0.0);
    for iy in border..g.ny.saturating_sub(border) {
        for ix in border..g.nx.saturating_sub(border) {
            let k = measured.index(ix, iy);
            if measured.status[k] != Status::Valid {
                s.invalid += 1;
                continue;
            }
            let du = measured.u[k] as f64 - exact.u[k] as f64;
            let dv = measured.v[k] as f64 - exact.v[k] as f64;
            su += du;
            sv += dv;
            su2 += du * du;
            sv2 += dv * dv;
            s.max = s.max.max((du * du + dv * dv).sqrt());
            s.count += 1;
        }
    }
    if s.count > 0 {
        let n = s.count as f64;
        s.mean_u = su / n;
        s.mean_v = sv / n;
        s.rms_u = (su2 / n).sqrt();
        s.rms_v = (sv2 / n).sqrt();
        s.rms = ((su2 + sv2) / n).sqrt();
    }
    s
}

/// Border, in vectors, that keeps every compared window one window away from the image edge.
pub fn one_window_border(measured: &VectorField) -> usize {
    let g = &measured.grid;
    g.window_x.max(g.window_y).div_ceil(g.step_x.min(g.step_y))
}

/// The along-strike mean of a field across a vertical feature (a fault or shear zone with v(x)):
/// per column of vectors inside `border`, (x, mean v over the valid vectors of the rows inside
/// `border`).
pub fn column_profile(measured: &VectorField, border: usize) -> Vec<(f64, f64)> {
    let g = &measured.grid;
    (border..g.nx.saturating_sub(border))
        .filter_map(|ix| {
            let (sum, n) = (border..g.ny.saturating_sub(border))
                .map(|iy| measured.index(ix, iy))
                .filter(|&k| measured.status[k] == Status::Valid)
                .fold((0.0, 0usize), |(s, n), k| (s + measured.v[k] as f64, n + 1));
            (n > 0).then(|| (g.x(ix), sum / n as f64))
        })
        .collect()
}

/// How a measured profile renders a step from `low` to `high` at `centre`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepResponse {
    /// How far the profile dips beyond `low` before the step, as a fraction of the jump.
    pub overshoot_low: f64,
    /// How far it rises beyond `high` after the step, as a fraction of the jump.
    pub overshoot_high: f64,
    /// Distance (px) between the crossings of 10 % and 90 % of the jump nearest `centre`.
    pub rise_10_90: f64,
}

impl std::fmt::Display for StepResponse {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "overshoot {:.2} % / {:.2} % of the jump, 10–90 % rise {:.1} px",
            100.0 * self.overshoot_low,
            100.0 * self.overshoot_high,
            self.rise_10_90
        )
    }
}

/// The overshoot on either side and the 10–90 % rise of `profile` ((x, value), x increasing)
/// across a step from `low` (x < centre) to `high`; an infinite rise if a level is never
/// crossed.
pub fn step_response(profile: &[(f64, f64)], low: f64, high: f64, centre: f64) -> StepResponse {
    let t = |v: f64| (v - low) / (high - low);
    let mut r = StepResponse::default();
    for &(x, v) in profile {
        if x < centre {
            r.overshoot_low = r.overshoot_low.max(-t(v));
        } else {
            r.overshoot_high = r.overshoot_high.max(t(v) - 1.0);
        }
    }
    let crossing = |level: f64| crossing(profile, low, high, level, centre);
    r.rise_10_90 = match (crossing(0.1), crossing(0.9)) {
        (Some(a), Some(b)) => (b - a).abs(),
        _ => f64::INFINITY,
    };
    r
}

/// Where `profile` ((x, value), x increasing) crosses the fraction `level` of the way from
/// `low` to `high`, linearly interpolated; of several crossings the one nearest `centre`.
pub fn crossing(
    profile: &[(f64, f64)],
    low: f64,
    high: f64,
    level: f64,
    centre: f64,
) -> Option<f64> {
    let t = |v: f64| (v - low) / (high - low);
    profile
        .windows(2)
        .filter_map(|p| {
            let ((x0, v0), (x1, v1)) = (p[0], p[1]);
            let (a, b) = (t(v0) - level, t(v1) - level);
            (a * b <= 0.0 && a != b).then(|| x0 + (x1 - x0) * a / (a - b))
        })
        .min_by(|a, b| (a - centre).abs().total_cmp(&(b - centre).abs()))
}

/// The relative error of the mean speed in rings of `width` px about (cx, cy): per ring whose
/// vectors (valid, inside `border`) exist, (mean radius, mean measured speed / mean exact
/// speed − 1, vectors).
pub fn ring_speed_errors(
    measured: &VectorField,
    exact: &VectorField,
    (cx, cy): (f64, f64),
    width: f64,
    border: usize,
) -> Vec<(f64, f64, usize)> {
    assert_eq!(measured.grid, exact.grid, "fields on different grids");
    let g = &measured.grid;
    let mut rings: Vec<(f64, f64, f64, usize)> = Vec::new();
    for iy in border..g.ny.saturating_sub(border) {
        for ix in border..g.nx.saturating_sub(border) {
            let k = measured.index(ix, iy);
            if measured.status[k] != Status::Valid {
                continue;
            }
            let r = (g.x(ix) - cx).hypot(g.y(iy) - cy);
            let ring = (r / width) as usize;
            if rings.len() <= ring {
                rings.resize(ring + 1, (0.0, 0.0, 0.0, 0));
            }
            let e = &mut rings[ring];
            e.0 += r;
            e.1 += (measured.u[k] as f64).hypot(measured.v[k] as f64);
            e.2 += (exact.u[k] as f64).hypot(exact.v[k] as f64);
            e.3 += 1;
        }
    }
    rings
        .into_iter()
        .filter(|e| e.3 > 0 && e.2 > 0.0)
        .map(|(r, m, x, n)| (r / n as f64, m / x - 1.0, n))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_response_measures_overshoot_and_rise() {
        // A linear ramp from 0 to 2 over x = 10…20 with a dip to −0.1 before it and a bump to
        // 2.3 after it.
        let profile: Vec<(f64, f64)> = (0..31)
            .map(|i| {
                let x = i as f64;
                let v = match i {
                    5 => -0.1,
                    25 => 2.3,
                    _ => (0.2 * (x - 10.0)).clamp(0.0, 2.0),
                };
                (x, v)
            })
            .collect();
        let r = step_response(&profile, 0.0, 2.0, 15.0);
        assert!((r.overshoot_low - 0.05).abs() < 1e-12);
        assert!((r.overshoot_high - 0.15).abs() < 1e-12);
        assert!((r.rise_10_90 - 8.0).abs() < 1e-12, "{r}");
    }
}
