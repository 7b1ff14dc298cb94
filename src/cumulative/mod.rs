//! Cumulative displacement and finite strain of a time series of incremental fields
//! (TecPIV §3.6): the Eulerian sum on the fixed grid, Lagrangian tracking of material points,
//! the polar decomposition of the deformation gradient, and a series file holding all of them.
//!
//! Everything streams: each type holds a few numbers per vector or point and takes one
//! increment at a time, so memory does not grow with the number of pairs.
//!
//! ```
//! use tecpiv::cumulative::{Eulerian, Lagrangian};
//! use tecpiv::grid::{Grid, GridSpec};
//! use tecpiv::synth::{exact_field, Flow};
//! let grid = Grid::new(&GridSpec::square(32, 16), 256, 256).unwrap();
//! let flow = Flow::Uniform { u: 0.5, v: 0.25 };
//! let (mut eul, mut lag) = (Eulerian::new(grid), Lagrangian::on_grid(&grid));
//! for _ in 0..4 {
//!     let inc = exact_field(&flow, &grid);
//!     eul.add(&inc).unwrap();
//!     lag.advance(&inc).unwrap();
//! }
//! assert_eq!(eul.total().u[0], 2.0);
//! assert_eq!(lag.displacement_field().unwrap().v[0], 1.0);
//! ```

mod eulerian;
mod lagrangian;
mod sample;
mod series;
pub mod strain;
mod units;

pub use eulerian::Eulerian;
pub use lagrangian::{Lagrangian, Track};
pub use sample::{Interpolation, Sample, Sampler};
pub use series::{
    missing_increment, write_cumulative_series, Cumulative, SeriesOptions, SeriesReport,
    EULERIAN_NAMES, LAGRANGIAN_NAMES,
};
pub use strain::{
    add_finite_strain, add_finite_strain_with, board_deformation_gradients, deformation_gradients,
    polar, set_finite_strain, Mat2, Polar,
};
pub use units::IncrementUnits;

/// Time covered by a cumulative result after one more increment; unknown once any is unknown.
fn summed_time(total: Option<f64>, increment: Option<f64>) -> Option<f64> {
    Some(total? + increment?)
}
