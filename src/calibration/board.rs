//! What the board looks like: a plain chessboard given by its inner corners, or a ChArUco
//! board given by its squares and markers. Sizes are in millimetres.

use crate::error::{require, Error, Result};
use serde::{Deserialize, Serialize};

/// A calibration target.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Board {
    /// `cols × rows` inner corners (OpenCV's pattern size, e.g. 9×6), squares of `square_mm`.
    Chessboard {
        cols: u32,
        rows: u32,
        square_mm: f64,
    },
    /// `squares_x × squares_y` squares of `square_mm` with ArUco markers of `marker_mm` from
    /// `dictionary` (e.g. "DICT_4X4_50") in the white squares, numbered row by row. OpenCV's
    /// layout has a black top-left square; `legacy` boards (OpenCV's legacy pattern, MATLAB's
    /// and PIVlab's white origin) a white one.
    Charuco {
        squares_x: u32,
        squares_y: u32,
        square_mm: f64,
        marker_mm: f64,
        dictionary: String,
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        legacy: bool,
    },
}

impl Board {
    /// A chessboard from `COLSxROWS` (inner corners) and the square size.
    pub fn chessboard(pattern: &str, square_mm: f64) -> Result<Self> {
        let (cols, rows) = parse_pattern(pattern)?;
        if cols < 2 || rows < 2 {
            return Err(Error::Settings(format!(
                "board '{pattern}': a chessboard needs at least 2×2 inner corners"
            )));
        }
        check_size("square", square_mm)?;
        Ok(Board::Chessboard {
            cols,
            rows,
            square_mm,
        })
    }

    /// A ChArUco board from `SQUARES_XxSQUARES_Y`, square and marker sizes and dictionary.
    pub fn charuco(
        squares: &str,
        square_mm: f64,
        marker_mm: f64,
        dictionary: &str,
    ) -> Result<Self> {
        let (squares_x, squares_y) = parse_pattern(squares)?;
        if squares_x < 3 || squares_y < 3 {
            return Err(Error::Settings(format!(
                "board '{squares}': a ChArUco board needs at least 3×3 squares"
            )));
        }
        check_size("square", square_mm)?;
        check_size("marker", marker_mm)?;
        if marker_mm >= square_mm {
            return Err(Error::Settings(format!(
                "ChArUco marker {marker_mm} mm must be smaller than the square {square_mm} mm"
            )));
        }
        if calib_targets::aruco::resolve_dictionary(dictionary).is_none() {
            return Err(Error::Settings(format!(
                "unknown ArUco dictionary '{dictionary}' (e.g. DICT_4X4_50, DICT_5X5_100, \
                 DICT_6X6_250, DICT_APRILTAG_36h11)"
            )));
        }
        Ok(Board::Charuco {
            squares_x,
            squares_y,
            square_mm,
            marker_mm,
            dictionary: dictionary.to_string(),
            legacy: false,
        })
    }

    /// The same ChArUco board with the legacy (white top-left square) layout or not.
    pub fn with_legacy_layout(mut self, on: bool) -> Self {
        if let Board::Charuco { legacy, .. } = &mut self {
            *legacy = on;
        }
        self
    }

    pub fn square_mm(&self) -> f64 {
        match self {
            Board::Chessboard { square_mm, .. } | Board::Charuco { square_mm, .. } => *square_mm,
        }
    }

    /// Inner corners along x and y.
    pub fn inner_corners(&self) -> (u32, u32) {
        match self {
            Board::Chessboard { cols, rows, .. } => (*cols, *rows),
            Board::Charuco {
                squares_x,
                squares_y,
                ..
            } => (squares_x - 1, squares_y - 1),
        }
    }

    /// Short description for messages: "9×6 chessboard, 30 mm squares".
    pub fn describe(&self) -> String {
        match self {
            Board::Chessboard {
                cols,
                rows,
                square_mm,
            } => format!("{cols}×{rows} chessboard (inner corners), {square_mm} mm squares"),
            Board::Charuco {
                squares_x,
                squares_y,
                square_mm,
                marker_mm,
                dictionary,
                legacy,
            } => format!(
                "{squares_x}×{squares_y} ChArUco board{}, {square_mm} mm squares, {marker_mm} mm \
                 {dictionary} markers",
                if *legacy { " (legacy layout)" } else { "" }
            ),
        }
    }

    /// Checks a board read from a file.
    pub fn validate(&self) -> Result<()> {
        match self {
            Board::Chessboard {
                cols,
                rows,
                square_mm,
            } => Board::chessboard(&format!("{cols}x{rows}"), *square_mm).map(|_| ()),
            Board::Charuco {
                squares_x,
                squares_y,
                square_mm,
                marker_mm,
                dictionary,
                ..
            } => Board::charuco(
                &format!("{squares_x}x{squares_y}"),
                *square_mm,
                *marker_mm,
                dictionary,
            )
            .map(|_| ()),
        }
    }
}

fn check_size(what: &str, mm: f64) -> Result<()> {
    require(mm.is_finite() && mm > 0.0, || {
        format!("{what} size {mm} mm must be a positive number")
    })
}

/// Parses `9x6` (also `9X6`, `9×6`).
pub fn parse_pattern(text: &str) -> Result<(u32, u32)> {
    let norm = text.trim().replace(['X', '×'], "x");
    let parts: Vec<&str> = norm.split('x').map(str::trim).collect();
    match parts.as_slice() {
        [a, b] => match (a.parse::<u32>(), b.parse::<u32>()) {
            (Ok(a), Ok(b)) if a > 0 && b > 0 => Ok((a, b)),
            _ => Err(Error::Settings(format!(
                "board '{text}': expected COLSxROWS such as 9x6"
            ))),
        },
        _ => Err(Error::Settings(format!(
            "board '{text}': expected COLSxROWS such as 9x6"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_patterns_and_refuses_nonsense() {
        assert_eq!(parse_pattern("9x6").unwrap(), (9, 6));
        assert_eq!(parse_pattern(" 10×7 ").unwrap(), (10, 7));
        for bad in ["9", "9x", "x6", "0x6", "9x6x2", "a x b"] {
            assert!(parse_pattern(bad).is_err(), "{bad}");
        }
        assert!(Board::chessboard("9x6", -1.0).is_err());
        assert!(Board::charuco("11x8", 8.0, 6.0, "DICT_4X4_50").is_ok());
        assert!(Board::charuco("11x8", 8.0, 9.0, "DICT_4X4_50").is_err());
        assert!(Board::charuco("11x8", 8.0, 6.0, "DICT_NOPE").is_err());
        assert_eq!(
            Board::charuco("11x8", 8.0, 6.0, "DICT_4X4_50")
                .unwrap()
                .inner_corners(),
            (10, 7)
        );
    }
}
