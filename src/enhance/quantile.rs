//! Order statistics of a frame's grey levels, for the steps that set levels by rank.

/// The q-quantile (0 ≤ q ≤ 1) of the finite values, linear between neighbouring order
/// statistics (the convention of numpy's default); 0 for an image without finite values.
pub fn quantile(data: &[f32], q: f64) -> f32 {
    quantiles(data, [q])[0]
}

/// Several quantiles from one copy of the data, each found by selection in the part the
/// previous one left (`qs` ascending).
pub fn quantiles<const N: usize>(data: &[f32], qs: [f64; N]) -> [f32; N] {
    let mut v: Vec<f32> = data.iter().copied().filter(|x| x.is_finite()).collect();
    let mut out = [0.0; N];
    if v.is_empty() {
        return out;
    }
    let last = (v.len() - 1) as f64;
    let mut start = 0;
    for (o, q) in out.iter_mut().zip(qs) {
        let pos = q.clamp(0.0, 1.0) * last;
        let k = (pos.floor() as usize).max(start);
        let (_, &mut below, upper) = v[start..].select_nth_unstable_by(k - start, f32::total_cmp);
        let frac = pos - k as f64;
        *o = if frac <= 0.0 || upper.is_empty() {
            below
        } else {
            let above = upper.iter().copied().fold(f32::INFINITY, f32::min);
            (below as f64 + frac * (above as f64 - below as f64)) as f32
        };
        start = k;
    }
    out
}

/// Mean and population standard deviation of the finite values, in f64 (16-bit squares).
pub fn mean_std(data: &[f32]) -> (f64, f64) {
    let (mut n, mut s, mut s2) = (0usize, 0.0f64, 0.0f64);
    for &x in data.iter().filter(|x| x.is_finite()) {
        n += 1;
        s += x as f64;
        s2 += (x as f64) * (x as f64);
    }
    if n == 0 {
        return (0.0, 0.0);
    }
    let mean = s / n as f64;
    (mean, (s2 / n as f64 - mean * mean).max(0.0).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_between_order_statistics() {
        let data = [5.0, 1.0, 3.0, 2.0, f32::NAN, 4.0];
        assert_eq!(quantile(&data, 0.5), 3.0);
        assert_eq!(quantile(&data, 0.0), 1.0);
        assert_eq!(quantile(&data, 1.0), 5.0);
        assert!((quantile(&data, 0.1) - 1.4).abs() < 1e-6);
        assert_eq!(quantile(&[2.0, 4.0], 0.5), 3.0);
        assert_eq!(
            quantiles(&data, [0.1, 0.5, 0.5, 1.0]),
            [quantile(&data, 0.1), 3.0, 3.0, 5.0]
        );
    }
}
