//! Min/max filter (TecPIV eq. 4): a physical bound on the displacement the experiment can have.

use crate::field::{Status, VectorField};

pub(super) fn apply(field: &mut VectorField, umin: f64, umax: f64, vmin: f64, vmax: f64) -> usize {
    let mut rejected = 0;
    for k in 0..field.len() {
        if field.status[k] != Status::Valid {
            continue;
        }
        let (u, v) = (f64::from(field.u[k]), f64::from(field.v[k]));
        if !(umin..=umax).contains(&u) || !(vmin..=vmax).contains(&v) {
            field.status[k] = Status::MinMax;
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
    fn bounds_are_inclusive_and_only_valid_vectors_change() {
        let grid = Grid::new(&GridSpec::square(8, 8), 32, 8).unwrap();
        let mut f = VectorField::zeros(grid);
        f.u = vec![-2.0, 2.0, 2.5, 0.0];
        f.v = vec![0.0, 1.0, 0.0, -1.5];
        f.status[3] = Status::Masked;
        assert_eq!(apply(&mut f, -2.0, 2.0, -1.0, 1.0), 1);
        assert_eq!(
            f.status,
            vec![Status::Valid, Status::Valid, Status::MinMax, Status::Masked]
        );
    }
}
