//! Value parsers the commands share: each syntax is read by one function, so a window size,
//! an image size and a pair of numbers are spelled the same way on every command.

use crate::image_io::BitDepth;

/// The largest side a size may give (image sizes are checked against memory afterwards).
const MAX_SIDE: usize = 200_000;

/// `N` (N×N) or `WxH` (also `WXH`, `W×H`), whole numbers from 1 to 200000.
pub fn size(text: &str) -> Result<(usize, usize), String> {
    let side = |t: &str| {
        t.trim()
            .parse::<usize>()
            .ok()
            .filter(|n| (1..=MAX_SIDE).contains(n))
            .ok_or_else(|| {
                format!("'{text}': expected a size like 64 or 64x32, whole numbers from 1 to {MAX_SIDE}")
            })
    };
    match text.split_once(['x', 'X', '×']) {
        Some((w, h)) => Ok((side(w)?, side(h)?)),
        None => side(text).map(|n| (n, n)),
    }
}

/// `A,B`: two finite numbers.
pub fn number_pair(text: &str) -> Result<(f64, f64), String> {
    let (a, b) = text
        .split_once(',')
        .ok_or_else(|| format!("'{text}': expected two numbers A,B"))?;
    let num = |s: &str| {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("'{s}' in '{text}' is not a finite number"))
    };
    Ok((num(a)?, num(b)?))
}

/// `8` or `16`: the bits per sample of written images.
pub fn bits(text: &str) -> Result<u32, String> {
    match text.trim() {
        "8" => Ok(8),
        "16" => Ok(16),
        _ => Err(format!("'{text}': the bit depth is 8 or 16")),
    }
}

/// [`bits`] as the depth the image writer takes.
pub fn depth(text: &str) -> Result<BitDepth, String> {
    Ok(if bits(text)? == 8 {
        BitDepth::U8
    } else {
        BitDepth::U16
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_square_or_two_sides() {
        assert_eq!(size("64"), Ok((64, 64)));
        assert_eq!(size("64x32"), Ok((64, 32)));
        assert_eq!(size(" 1024X768 "), Ok((1024, 768)));
        assert_eq!(size("20×10"), Ok((20, 10)));
        for bad in ["0", "0x10", "10x", "x", "-4", "3.5", "200001x2", ""] {
            assert!(size(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn pairs_and_depths() {
        assert_eq!(number_pair("-1.5, 2e3"), Ok((-1.5, 2000.0)));
        for bad in ["1", "1,", "a,2", "inf,1", "NaN,0"] {
            assert!(number_pair(bad).is_err(), "{bad}");
        }
        assert_eq!(depth("16"), Ok(BitDepth::U16));
        assert!(depth("12").is_err());
    }
}
