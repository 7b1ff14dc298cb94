//! Global standard-deviation filter (TecPIV eq. 5): |D − mean| < k·σ per component, with the
//! mean and σ of the valid vectors before the filter runs (one pass, population σ).

use crate::field::{Status, VectorField};

pub(super) fn apply(field: &mut VectorField, k: f64) -> usize {
    let valid: Vec<usize> = (0..field.len())
        .filter(|&i| field.status[i] == Status::Valid)
        .collect();
    if valid.len() < 2 {
        return 0;
    }
    let (mu, su) = mean_std(valid.iter().map(|&i| f64::from(field.u[i])));
    let (mv, sv) = mean_std(valid.iter().map(|&i| f64::from(field.v[i])));
    let mut rejected = 0;
    for &i in &valid {
        let du = (f64::from(field.u[i]) - mu).abs();
        let dv = (f64::from(field.v[i]) - mv).abs();
        if du > k * su || dv > k * sv {
            field.status[i] = Status::GlobalStd;
            rejected += 1;
        }
    }
    rejected
}

/// Mean and population standard deviation (two-pass, for accuracy on large offsets).
fn mean_std(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = values.clone().count() as f64;
    let mean = values.clone().sum::<f64>() / n;
    let var = values.map(|x| (x - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Grid, GridSpec};

    #[test]
    fn rejects_beyond_k_sigma_of_valid_vectors_only() {
        let grid = Grid::new(&GridSpec::square(8, 8), 8 * 11, 8).unwrap();
        let mut f = VectorField::zeros(grid);
        // Ten vectors at u = 0 and one at u = 10: mean 10/11, σ = √(100·10/121) ≈ 2.87.
        f.u[10] = 10.0;
        // A masked vector with a huge value must not enter the statistics.
        f.status[4] = Status::Masked;
        f.u[4] = 1000.0;
        assert_eq!(apply(&mut f, 2.0), 1);
        assert_eq!(f.status[10], Status::GlobalStd);
        assert_eq!(f.status[4], Status::Masked);
        assert_eq!(f.valid_count(), 9);
    }

    #[test]
    fn constant_field_rejects_nothing() {
        let grid = Grid::new(&GridSpec::square(8, 8), 40, 40).unwrap();
        let mut f = VectorField::zeros(grid);
        f.u.iter_mut().for_each(|u| *u = 1.5);
        assert_eq!(apply(&mut f, 2.0), 0);
    }
}
