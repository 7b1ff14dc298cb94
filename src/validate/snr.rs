//! Correlation-quality thresholds: SNR (TecPIV eq. 2) and first-to-second peak ratio. Both set
//! status 5; a non-finite quality counts as failing.

use crate::field::{Status, VectorField};

pub(super) fn apply(
    field: &mut VectorField,
    quality: impl Fn(&VectorField, usize) -> f32,
    min: f64,
) -> usize {
    let mut rejected = 0;
    for k in 0..field.len() {
        if field.status[k] != Status::Valid {
            continue;
        }
        let q = f64::from(quality(field, k));
        if !(q.is_finite() && q >= min) {
            field.status[k] = Status::Snr;
            rejected += 1;
        }
    }
    rejected
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Grid, GridSpec};

    #[test]
    fn low_or_nan_quality_is_rejected() {
        let grid = Grid::new(&GridSpec::square(8, 8), 32, 8).unwrap();
        let mut f = VectorField::zeros(grid);
        f.snr = vec![5.0, 1.0, f32::NAN, 3.0];
        assert_eq!(apply(&mut f, |f, k| f.snr[k], 3.0), 2);
        assert_eq!(
            f.status,
            vec![Status::Valid, Status::Snr, Status::Snr, Status::Valid]
        );
    }
}
