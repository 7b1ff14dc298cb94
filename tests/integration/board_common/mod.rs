//! The synthetic calibration board the tests draw: a 9×6 chessboard of 30 mm squares (inner
//! corners at X = 30i, Y = 30j, Y up), white paper one square around it, grey beyond; and
//! particle frames on the board plane seen through a calibration.

use crate::fixtures::xorshift_uniform;
use std::path::{Path, PathBuf};
use tecpiv::calibration::homography::Homography;
use tecpiv::calibration::Calibration;
use tecpiv::field::{Space, VectorField};
use tecpiv::image::Image;
use tecpiv::image_io::{write_image, BitDepth};
use tecpiv::output::Series;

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

/// Frames `dir/frames/f<i>.tif` of particles on the board plane, particle p at frame i at
/// `motion(p, i)` (board mm), drawn where the calibration's map puts it in the camera image.
/// The particles are seeded (by `seed`) over the image and a margin that the motion brings in.
#[allow(dead_code)] // not every test file that shares the board draws particles
pub fn write_board_frames(
    dir: &Path,
    cal: &Calibration,
    motion: &dyn Fn([f64; 2], f64) -> [f64; 2],
    n: usize,
    seed: u64,
) {
    use tecpiv::synth::{splat_particles, Particle};
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let (w, h) = (cal.image_width, cal.image_height);
    let mut uniform = xorshift_uniform(seed);
    let margin = 20.0;
    let count = (0.03 * (w as f64 + 2.0 * margin) * (h as f64 + 2.0 * margin)) as usize;
    let seeds: Vec<([f64; 2], f32, f32)> = (0..count)
        .filter_map(|_| {
            let p = [
                uniform() * (w as f64 + 2.0 * margin) - margin,
                uniform() * (h as f64 + 2.0 * margin) - margin,
            ];
            let (sigma, peak) = (0.65 + 0.2 * uniform(), 90.0 + 60.0 * uniform());
            Some((cal.model.to_world(p)?, sigma as f32, peak as f32))
        })
        .collect();
    for i in 0..n {
        let moved: Vec<Particle> = seeds
            .iter()
            .map(|&(world, sigma, peak)| {
                let q = cal.model.to_image(motion(world, i as f64));
                Particle {
                    x: q[0],
                    y: q[1],
                    sigma,
                    peak,
                }
            })
            .collect();
        let img = splat_particles(w, h, &moved);
        let data = img.data.iter().map(|v| v.clamp(0.0, 255.0)).collect();
        let img = Image::from_vec(w, h, data).unwrap();
        write_image(&frames.join(format!("f{i:03}.tif")), &img, BitDepth::U8).unwrap();
    }
}

/// The board seen through `h` (world mm → camera pixels), 3×3 samples per pixel.
#[allow(dead_code)]
pub fn render_board(h: &Homography, w: usize, ht: usize) -> Image {
    let inv = h.inverse().unwrap();
    let mut data = Vec::with_capacity(w * ht);
    for y in 0..ht {
        for x in 0..w {
            let mut acc = 0.0;
            for s in 0..9 {
                let p = [
                    x as f64 + (s % 3) as f64 / 3.0 - 1.0 / 3.0,
                    y as f64 + (s / 3) as f64 / 3.0 - 1.0 / 3.0,
                ];
                acc += shade(inv.apply(p));
            }
            data.push((acc / 9.0) as f32);
        }
    }
    Image::from_vec(w, ht, data).unwrap()
}

/// `tecpiv`'s own homography calibration (rectified over the board) of the board rendered
/// through `view` in a `w`×`h` image, saved to `path`.
#[allow(dead_code)]
pub fn board_calibration(path: &Path, view: &Homography, w: usize, h: usize) -> Calibration {
    use tecpiv::calibration::{calibrate_images, Board, CalibrateOptions, Extent, Method};
    let mut opts = CalibrateOptions::new(Board::chessboard("9x6", 30.0).unwrap());
    opts.method = Some(Method::Homography);
    opts.extent = Extent::Board;
    let img = render_board(view, w, h);
    let cal = calibrate_images(&[(PathBuf::from("board.png"), img)], &opts)
        .unwrap()
        .calibration;
    cal.save(path).unwrap();
    cal
}

/// Writes `dir/name`, a project of the board frames in `dir/frames` and the calibration
/// `dir/cal.toml`, rectified or correlated as taken, whose series goes to `dir/out`.
pub fn write_series_project(dir: &Path, name: &str, rectify: bool) -> PathBuf {
    let project = dir.join(name);
    std::fs::write(
        &project,
        format!(
            "dt = 0.5\n[images]\nglob = \"frames/*.tif\"\n[calibration]\nfile = \"cal.toml\"\n\
             rectify = {rectify}\n[piv]\nwindow = 32\nstep = 16\nwindow_offset = true\n\
             [[filters]]\nfilter = \"normalised_median\"\n\
             [output]\ndirectory = \"out\"\nseries = true\ncumulative = true\n"
        ),
    )
    .unwrap();
    project
}

/// The last field of the series of a run over `frames` frames of the board, checked to be in mm
/// and to have its cumulative fields in mm.
pub fn last_field_in_mm(series: &Series, frames: usize) -> &VectorField {
    assert_eq!(series.fields.len(), frames - 1);
    let last = &series.fields[frames - 2];
    let Space::Physical(pos) = &last.space else {
        panic!("the series is not in physical units");
    };
    assert_eq!(pos.unit, "mm");
    for name in ["u_eul", "v_eul", "u_lag", "v_lag", "path_length"] {
        assert_eq!(last.extra(name).unwrap().units, "mm", "{name}");
    }
    last
}
