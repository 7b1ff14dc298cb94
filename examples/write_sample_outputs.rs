//! Writes one field in every output format, and a three-frame NetCDF series, for checking with
//! other tools' readers (`tools/check_outputs.py`).
//!
//! The field is a solid rotation about (128, 96) by 0.01 rad per pair, u = −Ω(y − 96),
//! v = Ω(x − 128), on a 256×192 image with 32-px windows and a 16-px step, so a reader can
//! recompute every value from the coordinates. Status pattern (vector k, column ix): ix = 0
//! masked; else k % 7 = 3 rejected by the median test; k % 11 = 5 rejected and interpolated;
//! k = 20 no correlation with NaN displacement. Extra field `omega` = 2Ω everywhere.
//! Frame i of the series adds i px to u and has time 10·i.
//!
//! `cargo run --example write_sample_outputs -- DIR`

use std::path::PathBuf;
use tecpiv::field::{Provenance, Status, VectorField};
use tecpiv::grid::{Grid, GridSpec};
use tecpiv::output::{write_field, write_series};

const OMEGA: f32 = 0.01;

fn sample() -> VectorField {
    let grid = Grid::new(&GridSpec::square(32, 16), 256, 192).expect("valid grid");
    let mut f = VectorField::zeros(grid);
    for iy in 0..grid.ny {
        for ix in 0..grid.nx {
            let k = f.index(ix, iy);
            let (x, y) = (grid.x(ix) as f32, grid.y(iy) as f32);
            f.u[k] = -OMEGA * (y - 96.0);
            f.v[k] = OMEGA * (x - 128.0);
            f.snr[k] = 10.0 + k as f32 * 0.5;
            f.peak_ratio[k] = 1.5 + ix as f32 * 0.25;
            f.status[k] = if ix == 0 {
                Status::Masked
            } else if k == 20 {
                f.u[k] = f32::NAN;
                f.v[k] = f32::NAN;
                Status::NoCorrelation
            } else if k % 7 == 3 || k % 11 == 5 {
                Status::Median
            } else {
                Status::Valid
            };
            f.interpolated[k] = ix != 0 && k != 20 && k % 11 == 5;
        }
    }
    let n = f.len();
    f.set_extra("omega", "1/frame", "vorticity", vec![2.0 * OMEGA; n]);
    f.delta_t = Some(1.0);
    f.provenance = Provenance {
        tool_version: tecpiv::VERSION.into(),
        engine: "cpu".into(),
        adapter: "example".into(),
        input_files: vec!["frame_a.tif".into(), "frame_b.tif".into()],
        settings: "[grid]\nwindow = 32\nstep = 16\n".into(),
    };
    f
}

fn main() -> tecpiv::Result<()> {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "sample-outputs".into()),
    );
    std::fs::create_dir_all(&dir).map_err(|e| tecpiv::Error::io(&dir, e))?;
    let field = sample();
    for name in [
        "field.csv",
        "field.nc",
        "field.txt",
        "field.pivlab.txt",
        "field.pivpy.txt",
        "field.vec",
        "field.vtk",
    ] {
        write_field(&dir.join(name), &field)?;
    }
    let frames: Vec<VectorField> = (0..3)
        .map(|i| {
            let mut f = field.clone();
            f.u.iter_mut().for_each(|u| *u += i as f32);
            f
        })
        .collect();
    write_series(&dir.join("series.nc"), &frames, &[0.0, 10.0, 20.0])?;
    println!("wrote sample outputs to {}", dir.display());
    Ok(())
}
