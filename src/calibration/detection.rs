//! Finding the board in a photograph: ChESS corners labelled into a grid (calib-targets),
//! refined to sub-pixel accuracy on the full-depth image ([`super::refine`]), then given board
//! coordinates in mm.
//!
//! Board axes: x along the grid's first index (rightwards in the image as detected), y up
//! (against the grid's second index), origin at the bottom-left inner corner of a chessboard as
//! seen, or at the bottom-left outer corner of a ChArUco board (whose markers fix its origin).

use super::board::Board;
use super::refine::{nearest_spacing, refine_corner};
use crate::error::{Error, Result};
use crate::image::Image;
use calib_targets::charuco::{CharucoBoardSpec, CharucoParams};
use calib_targets::chessboard::ChessboardParams;
use calib_targets::detect;
use calib_targets::image::GrayImage;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One detected corner: where it was seen and where it is on the board.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Corner {
    /// Sub-pixel image position, px (pixel centres at integers).
    pub pixel: [f64; 2],
    /// Board position, mm (x right, y up).
    pub world: [f64; 2],
    /// Grid label (column, row) as the detector numbered it.
    pub label: [i32; 2],
}

/// All corners found in one image.
#[derive(Clone, Debug, PartialEq)]
pub struct Detection {
    pub corners: Vec<Corner>,
    /// Inner corners the board has.
    pub expected: usize,
    pub width: usize,
    pub height: usize,
}

impl Detection {
    pub fn pixels(&self) -> Vec<[f64; 2]> {
        self.corners.iter().map(|c| c.pixel).collect()
    }

    pub fn world(&self) -> Vec<[f64; 2]> {
        self.corners.iter().map(|c| c.world).collect()
    }

    /// Centre of the detected corners in board coordinates, mm.
    pub fn world_centre(&self) -> [f64; 2] {
        let n = self.corners.len().max(1) as f64;
        let (sx, sy) = self
            .corners
            .iter()
            .fold((0.0, 0.0), |a, c| (a.0 + c.world[0], a.1 + c.world[1]));
        [sx / n, sy / n]
    }

    /// Bounding box of the detected corners in board coordinates: (min, max), mm.
    pub fn world_bounds(&self) -> ([f64; 2], [f64; 2]) {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for c in &self.corners {
            for k in 0..2 {
                lo[k] = lo[k].min(c.world[k]);
                hi[k] = hi[k].max(c.world[k]);
            }
        }
        (lo, hi)
    }
}

/// The grey plane stretched to 8 bits (the corner detector's input): minimum to 0, maximum to
/// 255, so that 16-bit and dim photographs are treated alike.
fn to_gray8(img: &Image) -> GrayImage {
    let (lo, hi) = img.min_max();
    let scale = if hi > lo { 255.0 / (hi - lo) } else { 0.0 };
    let buf: Vec<u8> = img
        .data
        .iter()
        .map(|&v| {
            if v.is_finite() {
                ((v - lo) * scale).round().clamp(0.0, 255.0) as u8
            } else {
                0
            }
        })
        .collect();
    GrayImage::from_raw(img.width as u32, img.height as u32, buf)
        .unwrap_or_else(|| unreachable!("buffer sized from the image"))
}

/// Detects `board` in `img`; `path` names the image in errors.
///
/// A chessboard may be partly hidden: the visible corners are labelled from the top-left one
/// seen, so board coordinates of a partial detection are relative to it. A ChArUco board's
/// markers give absolute labels however much of it is seen.
pub fn detect_board(img: &Image, path: &Path, board: &Board) -> Result<Detection> {
    let gray = to_gray8(img);
    let (mut corners, window) = match board {
        Board::Chessboard { .. } => (detect_chessboard(&gray, path, board)?, 0.35),
        // Markers sit 1/8 of a square from the corners: keep their edges out of the window.
        Board::Charuco { .. } => (detect_charuco(&gray, path, board)?, 0.15),
    };
    let pixels: Vec<[f64; 2]> = corners.iter().map(|c| c.pixel).collect();
    for (c, spacing) in corners.iter_mut().zip(nearest_spacing(&pixels)) {
        let radius = (window * spacing).clamp(2.5, 20.0);
        if let Some(p) = refine_corner(img, c.pixel, radius) {
            c.pixel = p;
        }
    }
    let (nx, ny) = board.inner_corners();
    if corners.len() < 6 {
        return Err(Error::bad_image(
            path,
            format!(
                "only {} corners of the {} were found; at least 6 are needed",
                corners.len(),
                board.describe()
            ),
        ));
    }
    Ok(Detection {
        corners,
        expected: (nx * ny) as usize,
        width: img.width,
        height: img.height,
    })
}

fn no_board(path: &Path, board: &Board, why: impl std::fmt::Display) -> Error {
    Error::bad_image(
        path,
        format!("no {} was found in the image ({why})", board.describe()),
    )
}

fn detect_chessboard(gray: &GrayImage, path: &Path, board: &Board) -> Result<Vec<Corner>> {
    let (nx, ny) = board.inner_corners();
    let s = board.square_mm();
    let found = detect::detect_chessboard_best(
        gray,
        &detect::default_chess_config(),
        &ChessboardParams::sweep_default(),
    )
    .map_err(|e| no_board(path, board, e))?;
    let (mut umin, mut vmin, mut umax, mut vmax) = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);
    for c in &found.corners {
        umin = umin.min(c.grid.u);
        vmin = vmin.min(c.grid.v);
        umax = umax.max(c.grid.u);
        vmax = vmax.max(c.grid.v);
    }
    let (w, h) = ((umax - umin + 1) as u32, (vmax - vmin + 1) as u32);
    // The board may be seen turned by 90°: either orientation of the pattern fits.
    let fits = (w <= nx && h <= ny) || (w <= ny && h <= nx);
    if !fits {
        return Err(no_board(
            path,
            board,
            format!("the grid found spans {w}×{h} corners, more than the board has"),
        ));
    }
    Ok(found
        .corners
        .iter()
        .map(|c| {
            let (i, j) = (c.grid.u - umin, c.grid.v - vmin);
            Corner {
                pixel: [f64::from(c.position.x), f64::from(c.position.y)],
                world: [f64::from(i) * s, f64::from(vmax - vmin - j) * s],
                label: [i, j],
            }
        })
        .collect())
}

fn detect_charuco(gray: &GrayImage, path: &Path, board: &Board) -> Result<Vec<Corner>> {
    let Board::Charuco {
        squares_x,
        squares_y,
        square_mm,
        marker_mm,
        dictionary,
        legacy,
    } = board
    else {
        unreachable!("called for ChArUco boards only")
    };
    let dict = calib_targets::aruco::resolve_dictionary(dictionary)
        .ok_or_else(|| Error::Settings(format!("unknown ArUco dictionary '{dictionary}'")))?;
    let spec = CharucoBoardSpec::new(
        *squares_y,
        *squares_x,
        *square_mm as f32,
        (*marker_mm / *square_mm) as f32,
        dict,
    );
    let found = detect::detect_charuco_best(gray, &CharucoParams::sweep_for_board(&spec))
        .map_err(|e| no_board(path, board, e))?;
    let offset = if *legacy {
        legacy_offset(&found, *squares_x, *squares_y).ok_or_else(|| {
            no_board(
                path,
                board,
                "the decoded markers do not fit the legacy layout; is the board a modern one?",
            )
        })?
    } else {
        [0, 0]
    };
    let s = *square_mm;
    let rows = i32::try_from(*squares_y).unwrap_or(i32::MAX);
    let mut corners: Vec<Corner> = found
        .corners
        .iter()
        .map(|c| (c, [c.grid.u + offset[0], c.grid.v + offset[1]]))
        .filter(|(_, [u, v])| {
            *u >= 1 && *v >= 1 && (*u as u32) < *squares_x && (*v as u32) < *squares_y
        })
        .map(|(c, [u, v])| Corner {
            pixel: [f64::from(c.position.x), f64::from(c.position.y)],
            world: [f64::from(u) * s, f64::from(rows - v) * s],
            label: [u, v],
        })
        .collect();
    corners.sort_by_key(|c| (c.label[1], c.label[0]));
    corners.dedup_by_key(|c| c.label);
    Ok(corners)
}

/// A legacy-layout board (white top-left square) decodes under the modern layout with its
/// labels shifted: along each row the two layouts differ by one square, and the detector keeps
/// the markers that agree. The IDs of the kept markers give that shift; `None` without a
/// majority.
fn legacy_offset(
    found: &calib_targets::charuco::CharucoDetection,
    squares_x: u32,
    squares_y: u32,
) -> Option<[i32; 2]> {
    use calib_targets::core::Coord;
    // Legacy numbering: white squares at even (row + column), row by row.
    let cells: Vec<[i32; 2]> = (0..squares_y as i32)
        .flat_map(|r| (0..squares_x as i32).map(move |c| [c, r]))
        .filter(|[c, r]| (c + r) % 2 == 0)
        .collect();
    let mut votes: Vec<([i32; 2], usize)> = Vec::new();
    for m in &found.markers {
        let Some(cell) = cells.get(m.id as usize) else {
            continue;
        };
        // The board cell the detector gave the marker: the smallest corner of its square.
        let mapped = [(0, 0), (1, 0), (0, 1), (1, 1)]
            .map(|(a, b)| found.alignment.apply(Coord::new(m.gc.u + a, m.gc.v + b)));
        let bu = mapped.iter().map(|k| k.u).min()?;
        let bv = mapped.iter().map(|k| k.v).min()?;
        let shift = [cell[0] - bu, cell[1] - bv];
        match votes.iter_mut().find(|(s, _)| *s == shift) {
            Some((_, n)) => *n += 1,
            None => votes.push((shift, 1)),
        }
    }
    let (shift, n) = votes.into_iter().max_by_key(|(_, n)| *n)?;
    (2 * n > found.markers.len()).then_some(shift)
}
