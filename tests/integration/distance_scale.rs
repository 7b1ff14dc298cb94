//! A scale without a board: `tecpiv calibrate --distance` on a synthetic pair of known
//! displacement, then `tecpiv piv --calib` gives u, v in mm within 0.5 % and positions on the
//! scaled axes (x right, y up from the bottom-left pixel).

use crate::bin::{tecpiv, tecpiv_ok};
use tecpiv::field::Status;
use tecpiv::image_io::{write_image, BitDepth};
use tecpiv::synth::{render_pair, Flow, ParticleSettings};

#[test]
fn a_reference_distance_gives_displacements_and_positions_in_mm() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (384, 320);
    let (u_px, v_px) = (3.3, -2.15);
    let (a, b) = render_pair(
        w,
        h,
        &ParticleSettings::default(),
        &Flow::Uniform { u: u_px, v: v_px },
        11,
    );
    let depth = if a.min_max().1 > 255.0 {
        BitDepth::U16
    } else {
        BitDepth::U8
    };
    let (pa, pb) = (dir.path().join("a.tif"), dir.path().join("b.tif"));
    write_image(&pa, &a, depth).unwrap();
    write_image(&pb, &b, depth).unwrap();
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
    tecpiv_ok(&[
        "piv".as_ref(),
        pa.as_os_str(),
        pb.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--passes".as_ref(),
        "64,32".as_ref(),
        "--calib".as_ref(),
        cal.as_os_str(),
    ]);
    let field = tecpiv::output::read_field(&out).unwrap();
    assert_eq!(field.length_unit(), "mm");
    let g = field.grid;
    let s = 0.25;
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
    // y up: the downward pixel displacement −2.15 is +0.5375 mm.
    let (want_u, want_v) = (s * u_px, -s * v_px);
    println!("mean u {u:.5} mm (exact {want_u}), v {v:.5} mm (exact {want_v}) over {n} vectors");
    assert!((u / want_u - 1.0).abs() < 0.005, "u {u} vs {want_u}");
    assert!((v / want_v - 1.0).abs() < 0.005, "v {v} vs {want_v}");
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
