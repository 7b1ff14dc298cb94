//! A scale without a board: `tecpiv calibrate --distance` on a synthetic pair of known
//! displacement, then `tecpiv piv --calib` gives u, v in mm within 0.5 % and positions on the
//! scaled axes (x right, y up from the bottom-left pixel); `piv --scale` does the same from a
//! number of pixels per mm.

use crate::bin::{tecpiv, tecpiv_ok};
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use tecpiv::field::{Status, VectorField};
use tecpiv::image_io::{write_image, BitDepth};
use tecpiv::synth::{render_pair, Flow, ParticleSettings};

/// A synthetic pair of `w × h` px moved by (u, v) px, written as TIFFs in `dir`.
fn synthetic_pair(dir: &Path, (w, h): (usize, usize), (u, v): (f64, f64)) -> (PathBuf, PathBuf) {
    let (a, b) = render_pair(
        w,
        h,
        &ParticleSettings::default(),
        &Flow::Uniform { u, v },
        11,
    );
    let depth = if a.min_max().1 > 255.0 {
        BitDepth::U16
    } else {
        BitDepth::U8
    };
    let (pa, pb) = (dir.join("a.tif"), dir.join("b.tif"));
    write_image(&pa, &a, depth).unwrap();
    write_image(&pb, &b, depth).unwrap();
    (pa, pb)
}

/// `tecpiv piv A B -o OUT --passes 64,32` and `extra`, read back.
fn piv(pa: &Path, pb: &Path, out: &Path, extra: &[&OsStr]) -> VectorField {
    let mut args: Vec<&OsStr> = vec![
        "piv".as_ref(),
        pa.as_os_str(),
        pb.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--passes".as_ref(),
        "64,32".as_ref(),
    ];
    args.extend_from_slice(extra);
    tecpiv_ok(&args);
    tecpiv::output::read_field(out).unwrap()
}

/// The field is in mm at `s` mm per px on the image's axes turned y up (image height `h`),
/// and its mean displacement is (u_px, v_px) scaled, within 0.5 %; returns the mean (u, v).
fn assert_in_mm(field: &VectorField, s: f64, h: usize, (u_px, v_px): (f64, f64)) -> (f64, f64) {
    assert_eq!(field.length_unit(), "mm");
    let g = field.grid;
    let (mut su, mut sv, mut n) = (0.0, 0.0, 0usize);
    for iy in 2..g.ny - 2 {
        for ix in 2..g.nx - 2 {
            let k = field.index(ix, iy);
            let (x, y) = field.position(ix, iy);
            assert!((x - s * g.x(ix)).abs() < 1e-9, "x {x} at column {ix}");
            assert!(
                (y - s * (h as f64 - 1.0 - g.y(iy))).abs() < 1e-9,
                "y {y} at row {iy}"
            );
            if field.status[k] == Status::Valid {
                su += f64::from(field.u[k]);
                sv += f64::from(field.v[k]);
                n += 1;
            }
        }
    }
    assert!(n > 100, "{n} valid vectors");
    let (u, v) = (su / n as f64, sv / n as f64);
    // y up: a downward pixel displacement is an upward one in mm.
    let (want_u, want_v) = (s * u_px, -s * v_px);
    println!("mean u {u:.5} mm (exact {want_u}), v {v:.5} mm (exact {want_v}) over {n} vectors");
    assert!((u / want_u - 1.0).abs() < 0.005, "u {u} vs {want_u}");
    assert!((v / want_v - 1.0).abs() < 0.005, "v {v} vs {want_v}");
    (u, v)
}

#[test]
fn a_reference_distance_gives_displacements_and_positions_in_mm() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (384, 320);
    let shift = (3.3, -2.15);
    let (pa, pb) = synthetic_pair(dir.path(), (w, h), shift);
    // 200 px across and 150 px down: 250 px, given as 62.5 mm, so 0.25 mm per px.
    let cal = dir.path().join("scale.toml");
    let out = tecpiv_ok(&[
        "calibrate".as_ref(),
        pa.as_os_str(),
        "--distance".as_ref(),
        "10,20,210,170,62.5".as_ref(),
        "-o".as_ref(),
        cal.as_os_str(),
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("4.00000 px/mm"), "{text}");
    let loaded = tecpiv::calibration::load(&cal).unwrap();
    assert_eq!(loaded.px_per_mm, 4.0);
    assert!(loaded.board.is_none() && loaded.reference.is_some());

    let out = dir.path().join("field.nc");
    let field = piv(&pa, &pb, &out, &["--calib".as_ref(), cal.as_os_str()]);
    assert_in_mm(&field, 0.25, h, shift);

    // The same file as the value of --scale gives the same field.
    let again = piv(&pa, &pb, &out, &["--scale".as_ref(), cal.as_os_str()]);
    assert_eq!(again.u, field.u);
    assert_eq!(again.v, field.v);
}

/// `piv --scale PX_PER_MM` puts u, v, the axes and the magnitude in mm in every format that
/// records units.
#[test]
fn a_numeric_scale_gives_displacements_and_axes_in_mm() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (320, 288);
    let shift = (2.7, 1.35);
    let (pa, pb) = synthetic_pair(dir.path(), (w, h), shift);
    let px_per_mm = 7.5;
    let s = 1.0 / px_per_mm;
    for name in ["field.nc", "field.csv"] {
        let out = dir.path().join(name);
        let field = piv(
            &pa,
            &pb,
            &out,
            &["--scale".as_ref(), "7.5".as_ref(), "--derivatives".as_ref()],
        );
        println!("{name}:");
        let (u, v) = assert_in_mm(&field, s, h, shift);
        let mag = field.extra("mag").expect("mag");
        assert_eq!(mag.units, "mm", "{name}");
        let k = field.index(field.grid.nx / 2, field.grid.ny / 2);
        assert!(
            (f64::from(mag.values[k]) / u.hypot(v) - 1.0).abs() < 0.02,
            "{name}"
        );
    }
    // Scale and calibration both setting the units are refused.
    let cal = dir.path().join("scale.toml");
    tecpiv_ok(&[
        "calibrate".as_ref(),
        pa.as_os_str(),
        "--distance".as_ref(),
        "0,0,100,0,10".as_ref(),
        "-o".as_ref(),
        cal.as_os_str(),
    ]);
    let out = dir.path().join("both.nc");
    let run = tecpiv(&[
        "piv".as_ref(),
        pa.as_os_str(),
        pb.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--scale".as_ref(),
        "7.5".as_ref(),
        "--calib".as_ref(),
        cal.as_os_str(),
    ]);
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("--scale"));
    assert!(!out.exists());
}

/// Bad reference distances are refused with the option named, and nothing is written.
#[test]
fn bad_reference_distances_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (a, _) = render_pair(
        64,
        48,
        &ParticleSettings::default(),
        &Flow::Uniform { u: 1.0, v: 0.5 },
        3,
    );
    let pa = dir.path().join("a.png");
    write_image(&pa, &a, BitDepth::U16).unwrap();
    let cal = dir.path().join("scale.toml");
    for bad in ["1,2,3", "5,5,5,5,10", "0,0,10,0,-2", "0,0,100,0,10"] {
        let out = tecpiv(&[
            "calibrate".as_ref(),
            pa.as_os_str(),
            "--distance".as_ref(),
            bad.as_ref(),
            "-o".as_ref(),
            cal.as_os_str(),
        ]);
        assert!(!out.status.success(), "{bad}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("distance"),
            "{bad}"
        );
        assert!(!cal.exists(), "{bad}");
    }
}
