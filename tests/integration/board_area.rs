//! A board-fitted calibration stores the area of its detected corners and `piv` counts the
//! vectors outside it: the count equals the grid points outside the stored polygon, counted
//! here by ray casting on a real board photograph (Bouguet's left01, a 9×6 chessboard).

use crate::bin::tecpiv_ok;
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/calibration")
        .join(name)
}

/// Even-odd ray casting, independent of the convex-polygon test the code uses.
fn inside(polygon: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut inside = false;
    for i in 0..polygon.len() {
        let (a, b) = (polygon[i], polygon[(i + 1) % polygon.len()]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

#[test]
fn vectors_outside_the_board_area_are_counted() {
    let dir = tempfile::tempdir().unwrap();
    let frame = data("bouguet_left01.jpg");
    let cal = dir.path().join("poly.toml");
    tecpiv_ok(&[
        "calibrate".as_ref(),
        frame.as_os_str(),
        "--board".as_ref(),
        "9x6".as_ref(),
        "--square".as_ref(),
        "30".as_ref(),
        "--method".as_ref(),
        "poly3".as_ref(),
        "-o".as_ref(),
        cal.as_os_str(),
    ]);
    let loaded = tecpiv::calibration::load(&cal).unwrap();
    let hull = loaded.board_area_px.clone().expect("board area stored");
    assert!(hull.len() >= 4, "{hull:?}");

    let out = dir.path().join("field.nc");
    let piv = |cal: &Path| {
        tecpiv_ok(&[
            "piv".as_ref(),
            frame.as_os_str(),
            frame.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
            "--window".as_ref(),
            "32".as_ref(),
            "--step".as_ref(),
            "24".as_ref(),
            "--calib".as_ref(),
            cal.as_os_str(),
        ])
    };
    let run = piv(&cal);
    let field = tecpiv::output::read_field(&out).unwrap();
    let g = field.grid;
    let expected = (0..g.ny)
        .flat_map(|iy| (0..g.nx).map(move |ix| (ix, iy)))
        .filter(|&(ix, iy)| !inside(&hull, [g.x(ix), g.y(iy)]))
        .count();
    println!(
        "{expected} of {} grid points outside the board area",
        g.nx * g.ny
    );
    assert!(expected > 0 && expected < g.nx * g.ny, "{expected}");
    let stderr = String::from_utf8_lossy(&run.stderr);
    let line = format!("warning: {expected} of {} vectors lie outside", g.nx * g.ny);
    assert!(stderr.contains(&line), "{stderr}");
    assert!(stderr.contains(&cal.display().to_string()), "{stderr}");
    let settings: toml::Value = toml::from_str(&field.provenance.settings).unwrap();
    assert_eq!(
        settings["board_area"]["vectors_outside"].as_integer(),
        Some(expected as i64)
    );

    // A file written before the area was stored still loads, and gives no warning.
    let text = std::fs::read_to_string(&cal).unwrap();
    let start = text.find("board_area_px").expect("field in the file");
    let end = start + text[start..].find("]]").unwrap() + 2;
    let old = dir.path().join("old.toml");
    std::fs::write(&old, format!("{}{}", &text[..start], &text[end..])).unwrap();
    assert!(tecpiv::calibration::load(&old)
        .unwrap()
        .board_area_px
        .is_none());
    let run = piv(&old);
    assert!(!String::from_utf8_lossy(&run.stderr).contains("outside the board"));
}
