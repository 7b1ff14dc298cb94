//! Number formatting that matches what peers' readers and writers produce: C's `%.Ne` (NumPy's
//! `savetxt`, used by OpenPIV) and `%.Ng` (MATLAB's `dlmwrite`, used by PIVlab). Rust's own `{:e}`
//! writes `1.5e1`, which is valid but not what those tools write.

/// Shortest text that reads back to the same `f32`; `NaN`, `inf`, `-inf` for non-finite values.
pub fn shortest(v: f32) -> String {
    format!("{v}")
}

/// C `%.{prec}e`: `1.5500e+01`, `-2.0000e-03`; `nan`, `inf`, `-inf` as Python writes them.
pub fn c_exp(v: f64, prec: usize) -> String {
    if v.is_nan() {
        return "nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let (mantissa, exp) = split_exp(v, prec);
    format!(
        "{mantissa}e{}{:02}",
        if exp < 0 { '-' } else { '+' },
        exp.abs()
    )
}

/// C `%.{sig}g` with MATLAB's names for non-finite values (`NaN`, `Inf`, `-Inf`).
pub fn c_general(v: f64, sig: usize) -> String {
    if v.is_nan() {
        return "NaN".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "Inf".into() } else { "-Inf".into() };
    }
    let sig = sig.max(1);
    if v == 0.0 {
        return if v.is_sign_negative() { "-0" } else { "0" }.into();
    }
    // The exponent after rounding to `sig` significant digits decides the style (C99 7.21.6.1).
    let (_, exp) = split_exp(v, sig - 1);
    if exp < -4 || exp >= sig as i32 {
        let (mantissa, exp) = split_exp(v, sig - 1);
        format!(
            "{}e{}{:02}",
            trim_zeros(&mantissa),
            if exp < 0 { '-' } else { '+' },
            exp.abs()
        )
    } else {
        let decimals = (sig as i32 - 1 - exp).max(0) as usize;
        trim_zeros(&format!("{v:.decimals$}"))
    }
}

/// Mantissa text with `prec` decimals and the decimal exponent, rounded as C rounds.
fn split_exp(v: f64, prec: usize) -> (String, i32) {
    let text = format!("{v:.prec$e}");
    let (mantissa, exp) = text
        .split_once('e')
        .expect("Rust's exponent format always has an 'e'");
    (
        mantissa.to_string(),
        exp.parse().expect("Rust's exponent is an integer"),
    )
}

/// `%g` drops trailing zeros of the fraction, and the point when nothing follows it.
fn trim_zeros(text: &str) -> String {
    if !text.contains('.') {
        return text.to_string();
    }
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponent_format_matches_c() {
        // Values checked against Python's '%.4e' % v.
        assert_eq!(c_exp(15.5, 4), "1.5500e+01");
        assert_eq!(c_exp(-0.002, 4), "-2.0000e-03");
        assert_eq!(c_exp(0.0, 4), "0.0000e+00");
        assert_eq!(c_exp(1.23456e105, 4), "1.2346e+105");
        assert_eq!(c_exp(9.99995, 4), "1.0000e+01");
        assert_eq!(c_exp(f64::NAN, 4), "nan");
        assert_eq!(c_exp(f64::NEG_INFINITY, 4), "-inf");
    }

    #[test]
    fn general_format_matches_c() {
        // Values checked against C's printf("%.10g") / MATLAB's num2str(v, 10).
        assert_eq!(c_general(15.5, 10), "15.5");
        assert_eq!(c_general(1.0, 10), "1");
        assert_eq!(c_general(-2.37, 10), "-2.37");
        assert_eq!(c_general(0.1f32 as f64, 10), "0.1000000015");
        assert_eq!(c_general(1e-5, 10), "1e-05");
        assert_eq!(c_general(0.0001, 10), "0.0001");
        assert_eq!(c_general(12345678901.0, 10), "1.23456789e+10");
        assert_eq!(c_general(9999999999.5, 10), "1e+10");
        assert_eq!(c_general(0.0, 10), "0");
        assert_eq!(c_general(f64::NAN, 10), "NaN");
        assert_eq!(c_general(f64::INFINITY, 10), "Inf");
    }

    #[test]
    fn shortest_round_trips() {
        for v in [0.1f32, -2.37, 1e-7, 3.4e38, 15.5] {
            assert_eq!(shortest(v).parse::<f32>().unwrap(), v);
        }
        assert_eq!(shortest(f32::NAN), "NaN");
    }
}
