//! Cross-correlation of image pairs: settings, the `Engine` trait every backend implements,
//! and the CPU engines (the naive reference and the rayon + rustfft engine).

use crate::error::Result;
use crate::field::VectorField;
use crate::grid::Grid;
use crate::image::Image;
use serde::{Deserialize, Serialize};

/// How the integer correlation peak is refined to sub-pixel precision.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum SubPixel {
    /// Separable three-point Gaussian in x and y.
    Gauss3,
    /// 2-D Gaussian regression over the 3×3 neighbourhood (Nobach & Honkanen 2005).
    Gauss2d,
}

/// Settings of the correlation stage.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CorrelationSettings {
    pub subpixel: SubPixel,
    /// Half-size of the square around the highest peak in which the second peak is not sought.
    pub peak_exclusion: usize,
}

impl Default for CorrelationSettings {
    fn default() -> Self {
        CorrelationSettings {
            subpixel: SubPixel::Gauss3,
            peak_exclusion: 2,
        }
    }
}

/// Which engine produced a field, and on what hardware.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EngineInfo {
    /// "cpu", "reference" or "gpu".
    pub engine: String,
    /// Adapter name and device type, or the CPU thread count.
    pub adapter: String,
}

/// A correlation backend: all windows of one pair in, one raw displacement field out.
pub trait Engine: Send + Sync {
    fn info(&self) -> EngineInfo;

    /// Correlates every window of `grid` between `a` and `b`. Fills u, v, status, snr and
    /// peak_ratio; blank windows get `Status::NoCorrelation`.
    fn correlate(
        &self,
        a: &Image,
        b: &Image,
        grid: &Grid,
        settings: &CorrelationSettings,
    ) -> Result<VectorField>;
}
