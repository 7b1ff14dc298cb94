//! The synthetic calibration board the tests draw: a 9×6 chessboard of 30 mm squares (inner
//! corners at X = 30i, Y = 30j, Y up), white paper one square around it, grey beyond.

/// Grey level (0–255) of the board plane at world point `w` (mm).
pub fn shade(w: [f64; 2]) -> f64 {
    let (x, y) = (w[0], w[1]);
    if (-30.0..270.0).contains(&x) && (-30.0..180.0).contains(&y) {
        let (i, j) = ((x / 30.0).floor() as i64, (y / 30.0).floor() as i64);
        if (i + j).rem_euclid(2) == 0 {
            30.0
        } else {
            220.0
        }
    } else if (-60.0..300.0).contains(&x) && (-60.0..210.0).contains(&y) {
        220.0
    } else {
        110.0
    }
}
