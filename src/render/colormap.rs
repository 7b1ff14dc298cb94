//! Colour maps and their limits: a diverging map (ColorBrewer RdBu, blue negative, white zero,
//! red positive) with symmetric limits for quantities of both signs, a sequential one (viridis)
//! otherwise, so that zero strain is always white and colour means the same across frames.

use crate::error::{Error, Result};

/// Which palette a map uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapKind {
    /// Diverging for values of both signs, sequential otherwise.
    Auto,
    /// RdBu reversed: blue at the lower limit, white at the midpoint, red at the upper limit.
    Diverging,
    /// Viridis: dark blue at the lower limit to yellow at the upper limit.
    Sequential,
}

/// Share of the values clipped at each end by automatic limits (robust to a few outliers).
pub const AUTO_CLIP: f64 = 0.01;

/// A palette with its limits; values outside the limits take the end colours.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColourMap {
    /// `Diverging` or `Sequential`, never `Auto`.
    pub kind: MapKind,
    pub lo: f64,
    pub hi: f64,
}

impl ColourMap {
    /// A map with explicit limits (`lo < hi`); `Auto` picks diverging when `lo < 0 < hi`.
    pub fn new(kind: MapKind, lo: f64, hi: f64) -> Result<Self> {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(Error::Settings(format!(
                "colour limits {lo},{hi}: need two finite numbers with lo < hi"
            )));
        }
        let kind = match kind {
            MapKind::Auto if lo < 0.0 && hi > 0.0 => MapKind::Diverging,
            MapKind::Auto => MapKind::Sequential,
            k => k,
        };
        Ok(ColourMap { kind, lo, hi })
    }

    /// Limits from the data: the [`AUTO_CLIP`] and 1 − [`AUTO_CLIP`] quantiles (nearest rank)
    /// of the finite values. When they have both signs (or a diverging map is asked for) the
    /// limits become ±max(|lo|, |hi|).
    pub fn auto(kind: MapKind, values: &[f32]) -> Result<Self> {
        let (lo, hi) = robust_range(values)
            .ok_or_else(|| Error::Settings("the quantity has no usable values to colour".into()))?;
        let diverging = match kind {
            MapKind::Auto => lo < 0.0 && hi > 0.0,
            MapKind::Diverging => true,
            MapKind::Sequential => false,
        };
        let (lo, hi) = if diverging {
            let m = lo.abs().max(hi.abs());
            (-m, m)
        } else {
            (lo, hi)
        };
        let (lo, hi) = widen(lo, hi);
        ColourMap::new(
            if diverging {
                MapKind::Diverging
            } else {
                MapKind::Sequential
            },
            lo,
            hi,
        )
    }

    /// Position of `q` along the map, 0 at `lo`, 1 at `hi`, clamped.
    pub fn position(&self, q: f64) -> f64 {
        ((q - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0)
    }

    /// The map's colour at position `t` in [0, 1].
    pub fn colour_at(&self, t: f64) -> [u8; 3] {
        let c = match self.kind {
            MapKind::Diverging => colorous::RED_BLUE.eval_continuous(1.0 - t),
            _ => colorous::VIRIDIS.eval_continuous(t),
        };
        [c.r, c.g, c.b]
    }

    /// The map's colour for value `q`.
    pub fn colour(&self, q: f64) -> [u8; 3] {
        self.colour_at(self.position(q))
    }

    /// "RdBu (diverging)" or "viridis (sequential)", for titles and docs.
    pub fn name(&self) -> &'static str {
        match self.kind {
            MapKind::Diverging => "RdBu (diverging)",
            _ => "viridis (sequential)",
        }
    }
}

/// The [`AUTO_CLIP`] quantiles of the finite values, or `None` when there are none.
pub fn robust_range(values: &[f32]) -> Option<(f64, f64)> {
    let mut finite: Vec<f32> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.is_empty() {
        return None;
    }
    finite.sort_unstable_by(f32::total_cmp);
    let n = finite.len();
    let rank = |p: f64| ((p * n as f64).ceil() as usize).clamp(1, n) - 1;
    Some((
        f64::from(finite[rank(AUTO_CLIP)]),
        f64::from(finite[rank(1.0 - AUTO_CLIP)]),
    ))
}

/// Opens an empty range (a uniform field) so that it still has a colour scale.
fn widen(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo {
        return (lo, hi);
    }
    let pad = (lo.abs() * 0.01).max(1e-12);
    (lo - pad, hi + pad)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_values_get_symmetric_diverging_limits() {
        let mut v: Vec<f32> = (0..1000).map(|i| i as f32 / 100.0 - 3.0).collect();
        v.push(f32::NAN);
        v.push(500.0); // an outlier beyond the clipped share
        let m = ColourMap::auto(MapKind::Auto, &v).unwrap();
        assert_eq!(m.kind, MapKind::Diverging);
        assert_eq!(m.lo, -m.hi);
        assert!((m.hi - 6.89).abs() < 0.02, "{}", m.hi);
        // Zero is near-white, the lower end blue, the upper end red.
        assert!(
            m.colour(0.0).iter().all(|&c| c > 230),
            "{:?}",
            m.colour(0.0)
        );
        let (lo, hi) = (m.colour(-1e9), m.colour(1e9));
        assert!(lo[2] > lo[0] && hi[0] > hi[2]);
    }

    #[test]
    fn positive_values_get_a_sequential_map() {
        let v: Vec<f32> = (0..101).map(|i| i as f32).collect();
        let m = ColourMap::auto(MapKind::Auto, &v).unwrap();
        assert_eq!(m.kind, MapKind::Sequential);
        assert_eq!((m.lo, m.hi), (1.0, 99.0));
        assert_eq!(m.colour(1.0), m.colour_at(0.0));
        let u = ColourMap::auto(MapKind::Auto, &[2.0; 10]).unwrap();
        assert!(u.lo < 2.0 && u.hi > 2.0);
        assert!(ColourMap::auto(MapKind::Auto, &[f32::NAN]).is_err());
        assert!(ColourMap::new(MapKind::Auto, 1.0, 1.0).is_err());
    }
}
