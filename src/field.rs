//! A displacement field on a grid: what every engine returns and every writer, filter and
//! figure consumes. Vectors are stored with x varying fastest (index `iy * nx + ix`).

use crate::error::{Error, Result};
use crate::grid::Grid;
use serde::{Deserialize, Serialize};

/// Why a vector is (not) trusted. Numbers are stored in files (DESIGN §2); never reorder.
#[repr(u8)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Status {
    Valid = 0,
    Masked = 1,
    MinMax = 2,
    GlobalStd = 3,
    Median = 4,
    Snr = 5,
    /// Blank window (zero variance) or no peak: nothing to correlate.
    NoCorrelation = 6,
}

impl Status {
    pub fn code(self) -> u8 {
        self as u8
    }

    pub fn from_code(code: u8) -> Option<Status> {
        Some(match code {
            0 => Status::Valid,
            1 => Status::Masked,
            2 => Status::MinMax,
            3 => Status::GlobalStd,
            4 => Status::Median,
            5 => Status::Snr,
            6 => Status::NoCorrelation,
            _ => return None,
        })
    }

    /// A short name for documentation and file attributes.
    pub fn name(self) -> &'static str {
        match self {
            Status::Valid => "valid",
            Status::Masked => "masked",
            Status::MinMax => "rejected_min_max",
            Status::GlobalStd => "rejected_global_std",
            Status::Median => "rejected_normalised_median",
            Status::Snr => "rejected_snr_or_peak_ratio",
            Status::NoCorrelation => "no_correlation",
        }
    }

    /// The meanings of all codes, `"0 valid, 1 masked, …"`, for file attributes.
    pub fn legend() -> String {
        (0..=6)
            .filter_map(Status::from_code)
            .map(|s| format!("{} {}", s.code(), s.name()))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// An extra per-vector quantity (a derivative, an exact field): name, units, description.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExtraField {
    pub name: String,
    pub units: String,
    pub long_name: String,
    pub values: Vec<f32>,
}

/// Who produced a field, from what, how: written into every output.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    pub tool_version: String,
    /// "cpu" or "gpu".
    pub engine: String,
    /// Adapter name and type for the GPU; CPU model/threads for the CPU.
    pub adapter: String,
    pub input_files: Vec<String>,
    /// Settings as TOML text, so a run can be repeated.
    pub settings: String,
}

/// The one spelling of pixels in every file tecpiv writes.
pub const PIXEL_UNIT: &str = "px";

/// Whether a file's unit means pixels: tecpiv's own, older files' "pix", or other tools'.
pub fn is_pixel_unit(unit: &str) -> bool {
    matches!(unit.trim(), "px" | "pix" | "pixel" | "pixels" | "")
}

/// What a field's positions and displacements are measured in.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum Space {
    /// Pixels of the frames that were correlated: x right, y down (DESIGN §2); positions are
    /// the grid's window centres.
    #[default]
    Pixels,
    /// A physical plane (the calibration board): x right, y up, positions and displacements
    /// in one length unit.
    Physical(PhysicalPositions),
}

/// Positions of the vectors of a physical field. They are kept per vector because a
/// calibration that is not affine bends the grid's rows and columns.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhysicalPositions {
    /// Length unit of positions and displacements ("mm").
    pub unit: String,
    /// x of every vector, index `iy * nx + ix`.
    pub x: Vec<f64>,
    /// y of every vector (up).
    pub y: Vec<f64>,
}

impl PhysicalPositions {
    /// The error of positions that do not belong to a field of `vectors` vectors.
    pub fn count_error(&self, vectors: usize) -> Error {
        Error::Mismatch(format!(
            "{} positions ({}, {}) for {} vectors",
            self.unit,
            self.x.len(),
            self.y.len(),
            vectors
        ))
    }

    /// Checks that there is one position per vector of a field of `vectors`.
    pub fn check_count(&self, vectors: usize) -> Result<()> {
        if self.x.len() == vectors && self.y.len() == vectors {
            Ok(())
        } else {
            Err(self.count_error(vectors))
        }
    }
}

/// Displacement (pixels per pair, or mm once calibrated: see [`Space`]) with per-vector
/// quality.
#[derive(Clone, Debug, PartialEq)]
pub struct VectorField {
    /// The window layout on the correlated frames; in pixels whatever `space` says.
    pub grid: Grid,
    /// Displacement along +x (right), in pixels or the physical unit.
    pub u: Vec<f32>,
    /// Displacement along +y: down in pixels, up in physical space.
    pub v: Vec<f32>,
    pub status: Vec<Status>,
    /// Set when replacement filled the vector; its status keeps the rejection reason.
    pub interpolated: Vec<bool>,
    /// (max − mean) / std of the correlation plane (TecPIV eq. 2).
    pub snr: Vec<f32>,
    /// Highest over second-highest correlation peak.
    pub peak_ratio: Vec<f32>,
    /// Derived quantities, in the order they are written.
    pub extra: Vec<ExtraField>,
    /// Time between the two frames (time units), when known.
    pub delta_t: Option<f64>,
    pub provenance: Provenance,
    /// Where each stage that made the field ran ([`crate::stages::describe`]), written with
    /// the provenance as the `stages` attribute; empty where not recorded.
    pub stages: String,
    /// Units and axes of positions and displacements.
    pub space: Space,
}

impl VectorField {
    /// A field of zeros, all valid.
    pub fn zeros(grid: Grid) -> Self {
        let n = grid.len();
        VectorField {
            grid,
            u: vec![0.0; n],
            v: vec![0.0; n],
            status: vec![Status::Valid; n],
            interpolated: vec![false; n],
            snr: vec![0.0; n],
            peak_ratio: vec![0.0; n],
            extra: Vec::new(),
            delta_t: None,
            provenance: Provenance::default(),
            stages: String::new(),
            space: Space::Pixels,
        }
    }

    pub fn len(&self) -> usize {
        self.u.len()
    }

    pub fn is_empty(&self) -> bool {
        self.u.is_empty()
    }

    /// Index of vector (ix, iy).
    #[inline]
    pub fn index(&self, ix: usize, iy: usize) -> usize {
        iy * self.grid.nx + ix
    }

    /// 1 where the vector is valid or was filled by replacement, 0 otherwise (pivpy's `chc`).
    pub fn chc(&self, k: usize) -> u8 {
        u8::from(self.status[k] == Status::Valid || self.interpolated[k])
    }

    /// Adds or replaces a named extra quantity.
    pub fn set_extra(&mut self, name: &str, units: &str, long_name: &str, values: Vec<f32>) {
        assert_eq!(values.len(), self.len());
        let field = ExtraField {
            name: name.into(),
            units: units.into(),
            long_name: long_name.into(),
            values,
        };
        match self.extra.iter_mut().find(|e| e.name == name) {
            Some(e) => *e = field,
            None => self.extra.push(field),
        }
    }

    pub fn extra(&self, name: &str) -> Option<&ExtraField> {
        self.extra.iter().find(|e| e.name == name)
    }

    /// Position of vector (ix, iy) in the field's space.
    pub fn position(&self, ix: usize, iy: usize) -> (f64, f64) {
        match &self.space {
            Space::Pixels => (self.grid.x(ix), self.grid.y(iy)),
            Space::Physical(p) => {
                let k = self.index(ix, iy);
                (p.x[k], p.y[k])
            }
        }
    }

    /// Unit of positions and displacements: [`PIXEL_UNIT`] in pixel space.
    pub fn length_unit(&self) -> &str {
        match &self.space {
            Space::Pixels => PIXEL_UNIT,
            Space::Physical(p) => &p.unit,
        }
    }

    /// The x of each column and the y of each row, when every vector sits at one of them
    /// (always in pixels; for a rectified or affine calibration in physical space).
    pub fn axes(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        let p = match &self.space {
            Space::Pixels => return Some((self.grid.xs(), self.grid.ys())),
            Space::Physical(p) => p,
        };
        let (nx, ny) = (self.grid.nx, self.grid.ny);
        if p.x.len() != nx * ny || p.y.len() != nx * ny {
            return None;
        }
        let xs: Vec<f64> = p.x[..nx].to_vec();
        let ys: Vec<f64> = (0..ny).map(|iy| p.y[iy * nx]).collect();
        let span = xs
            .iter()
            .chain(&ys)
            .fold(0.0f64, |m, v| m.max(v.abs()))
            .max(1.0);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * span;
        let on_axes = (0..ny).all(|iy| {
            (0..nx).all(|ix| {
                let k = iy * nx + ix;
                close(p.x[k], xs[ix]) && close(p.y[k], ys[iy])
            })
        });
        on_axes.then_some((xs, ys))
    }

    /// Number of vectors with status valid.
    pub fn valid_count(&self) -> usize {
        self.status.iter().filter(|s| **s == Status::Valid).count()
    }
}
