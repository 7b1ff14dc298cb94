//! A warning when a field has many unusable vectors: a run that looks finished but whose
//! settings do not suit its images should say so, with the likely cause.

use crate::field::{Status, VectorField};

/// Share of the unmasked vectors that may be rejected or uncorrelated before the run warns.
pub const WARN_FRACTION: f64 = 0.15;

/// The warning for `field`, when more than [`WARN_FRACTION`] of its unmasked vectors were
/// rejected by validation or had no measurable correlation peak.
pub fn warning(field: &VectorField) -> Option<String> {
    let count = |f: &dyn Fn(Status) -> bool| field.status.iter().filter(|&&s| f(s)).count();
    let unmasked = count(&|s| s != Status::Masked);
    let rejected = count(&|s| {
        matches!(
            s,
            Status::MinMax | Status::GlobalStd | Status::Median | Status::Snr
        )
    });
    let no_peak = count(&|s| s == Status::NoCorrelation);
    if unmasked == 0 || ((rejected + no_peak) as f64) <= WARN_FRACTION * unmasked as f64 {
        return None;
    }
    let pc = |n: usize| 100.0 * n as f64 / unmasked as f64;
    let w = &field.grid;
    Some(format!(
        "warning: {:.0} % of the vectors are not valid ({:.0} % rejected by validation, {:.0} % \
         without a measurable correlation peak): the {}×{} px window may be too small for the \
         displacement (a single pass measures less than half a window), or the particles too \
         sparse or faint for it; try a larger window, --passes, or --window-offset",
        pc(rejected + no_peak),
        pc(rejected),
        pc(no_peak),
        w.window_x,
        w.window_y
    ))
}
