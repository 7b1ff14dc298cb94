//! Output formats: exact text of every format for a hand-made 3×2 field, round trips through the
//! readers, an independent read of the NetCDF file with the netcdf3 crate, and atomic writes.

use crate::fixtures::names as entries;
use netcdf3::{DataType, FileReader};
use std::path::Path;
use tecpiv::field::{PhysicalPositions, Provenance, Space, Status, VectorField};
use tecpiv::grid::Grid;
use tecpiv::output::{
    read_field, read_series, sidecar_path, write_field, write_field_as, write_series,
    write_series_with, Format,
};
use tecpiv::Error;

/// Window 16, step 8, origin (2, 3): x = 2 + 7.5 + 8·ix = 9.5, 17.5, 25.5; y = 10.5, 18.5.
fn grid() -> Grid {
    Grid {
        nx: 3,
        ny: 2,
        window_x: 16,
        window_y: 16,
        step_x: 8,
        step_y: 8,
        origin_x: 2,
        origin_y: 3,
        image_width: 36,
        image_height: 30,
    }
}

/// One vector of each kind: valid, rejected, no correlation (NaN), interpolated, masked, valid.
fn field() -> VectorField {
    let mut f = VectorField::zeros(grid());
    f.u = vec![1.5, 2.0, f32::NAN, 0.125, -3.75, 0.0];
    f.v = vec![-0.25, 0.5, f32::NAN, -1.0, 2.0, 0.0];
    f.status = vec![
        Status::Valid,
        Status::Median,
        Status::NoCorrelation,
        Status::Median,
        Status::Masked,
        Status::Valid,
    ];
    f.interpolated = vec![false, false, false, true, false, false];
    f.snr = vec![12.5, 2.5, f32::NAN, 8.0, 0.0, 20.0];
    f.peak_ratio = vec![3.0, 1.25, f32::NAN, 2.0, 0.0, 4.5];
    f.set_extra(
        "exx",
        "1/frame",
        "strain rate along x",
        vec![0.5, -0.25, f32::NAN, 0.0, 0.125, 3.0],
    );
    f.delta_t = Some(2.5);
    f.provenance = Provenance {
        tool_version: "0.1.0".into(),
        engine: "cpu".into(),
        adapter: "2 threads".into(),
        input_files: vec!["a.tif".into(), "b.tif".into()],
        settings: "[grid]\nwindow = 16\nstep = 8\n".into(),
    };
    f
}

/// Equality with NaN equal to NaN (VectorField's PartialEq says NaN ≠ NaN).
fn assert_same(a: &VectorField, b: &VectorField) {
    fn same(p: &[f32], q: &[f32]) -> bool {
        p.len() == q.len()
            && p.iter()
                .zip(q)
                .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
    }
    assert_eq!(a.grid, b.grid);
    assert!(same(&a.u, &b.u), "u {:?} vs {:?}", a.u, b.u);
    assert!(same(&a.v, &b.v), "v {:?} vs {:?}", a.v, b.v);
    assert_eq!(a.status, b.status);
    assert_eq!(a.interpolated, b.interpolated);
    assert!(same(&a.snr, &b.snr));
    assert!(same(&a.peak_ratio, &b.peak_ratio));
    assert_eq!(a.extra.len(), b.extra.len());
    for (p, q) in a.extra.iter().zip(&b.extra) {
        assert_eq!(
            (&p.name, &p.units, &p.long_name),
            (&q.name, &q.units, &q.long_name)
        );
        assert!(same(&p.values, &q.values), "{}", p.name);
    }
    assert_eq!(a.delta_t, b.delta_t);
    assert_eq!(a.provenance, b.provenance);
    assert_eq!(a.space, b.space);
}

fn lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect()
}

#[test]
fn csv_has_one_header_line_and_x_varies_fastest() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("field.csv");
    write_field(&path, &field()).unwrap();
    assert_eq!(
        lines(&path),
        [
            "x,y,u,v,status,snr,peak_ratio,interpolated,chc,exx",
            "9.5,10.5,1.5,-0.25,0,12.5,3,0,1,0.5",
            "17.5,10.5,2,0.5,4,2.5,1.25,0,0,-0.25",
            "25.5,10.5,NaN,NaN,6,NaN,NaN,0,0,NaN",
            "9.5,18.5,0.125,-1,4,8,2,1,1,0",
            "17.5,18.5,-3.75,2,1,0,0,0,0,0.125",
            "25.5,18.5,0,0,0,20,4.5,0,1,3",
        ]
    );
    // Provenance and units live in the sidecar.
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sidecar_path(&path)).unwrap()).unwrap();
    assert_eq!(side["format"], "tecpiv-csv");
    assert_eq!(side["delta_t"], 2.5);
    assert_eq!(side["provenance"]["input_files"][1], "b.tif");
    assert_eq!(side["grid"]["window_x"], 16);
    assert_eq!(side["columns"][9]["name"], "exx");
    assert_eq!(side["columns"][9]["units"], "1/frame");
    assert_eq!(side["columns"][2]["units"], "px");
    assert_eq!(entries(dir.path()), ["field.csv", "field.csv.json"]);
}

#[test]
fn csv_round_trips_with_and_without_its_sidecar() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.csv");
    let f = field();
    write_field(&path, &f).unwrap();
    assert_same(&read_field(&path).unwrap(), &f);

    // Without the sidecar the grid is rebuilt from the coordinates: same positions, the window
    // is a guess (here the step), units and provenance are unknown.
    std::fs::remove_file(sidecar_path(&path)).unwrap();
    let back = read_field(&path).unwrap();
    assert_eq!(back.grid.xs(), f.grid.xs());
    assert_eq!(back.grid.ys(), f.grid.ys());
    assert_eq!(back.grid.step_x, 8);
    assert_eq!(back.status, f.status);
    assert_eq!(back.extra[0].name, "exx");
    assert_eq!(back.extra[0].units, "");
    assert_eq!(back.delta_t, None);
}

#[test]
fn netcdf_round_trips_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.nc");
    let f = field();
    write_field(&path, &f).unwrap();
    assert_same(&read_field(&path).unwrap(), &f);
    assert_eq!(entries(dir.path()), ["f.nc"]);
}

#[test]
fn netcdf_layout_read_independently() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.nc");
    write_field(&path, &field()).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[..4], b"CDF\x01", "classic format");

    let mut r = FileReader::open(&path).unwrap();
    {
        let d = r.data_set();
        assert_eq!(d.dim_names(), ["y", "x"]);
        assert_eq!((d.dim_size("y"), d.dim_size("x")), (Some(2), Some(3)));
        for name in "x y u v chc status interpolated snr peak_ratio exx".split(' ') {
            assert!(d.has_var(name), "{name}");
            let units = d.get_var_attr_as_string(name, "units");
            assert!(units.is_some(), "{name} has units");
            assert!(
                d.get_var_attr_as_string(name, "long_name").is_some(),
                "{name} long_name"
            );
        }
        assert_eq!(d.get_var("u").unwrap().dim_names(), ["y", "x"]);
        assert_eq!(d.get_var("x").unwrap().dim_names(), ["x"]);
        assert_eq!(d.var_data_type("u"), Some(DataType::F32));
        assert_eq!(d.var_data_type("chc"), Some(DataType::I32));
        assert_eq!(d.get_var_attr_as_string("u", "units").unwrap(), "px");
        assert_eq!(d.get_var_attr_as_string("x", "units").unwrap(), "px");
        assert_eq!(d.get_var_attr_as_string("exx", "units").unwrap(), "1/frame");
        assert!(d.get_var_attr_f32("u", "_FillValue").unwrap()[0].is_nan());
        assert!(d.get_var_attr_f32("exx", "_FillValue").unwrap()[0].is_nan());
        assert_eq!(
            d.get_var_attr_i32("status", "flag_values").unwrap(),
            [0, 1, 2, 3, 4, 5, 6]
        );
        assert_eq!(
            d.get_var_attr_as_string("status", "flag_meanings").unwrap(),
            "valid masked rejected_min_max rejected_global_std rejected_normalised_median \
             rejected_snr_or_peak_ratio no_correlation"
        );
        assert_eq!(
            d.get_global_attr_as_string("pivpy_schema_version").unwrap(),
            "1"
        );
        assert_eq!(d.get_global_attr_f64("delta_t").unwrap(), [2.5]);
        assert_eq!(
            d.get_global_attr_as_string("tool_version").unwrap(),
            "0.1.0"
        );
        assert_eq!(d.get_global_attr_as_string("engine").unwrap(), "cpu");
        assert_eq!(d.get_global_attr_as_string("adapter").unwrap(), "2 threads");
        assert_eq!(
            d.get_global_attr_as_string("input_files").unwrap(),
            r#"["a.tif","b.tif"]"#
        );
        assert!(d
            .get_global_attr_as_string("settings")
            .unwrap()
            .contains("window = 16"));
        assert!(d
            .get_global_attr_as_string("title")
            .unwrap()
            .contains("tecpiv"));
        assert_eq!(d.get_global_attr_i32("grid_window_x").unwrap(), [16]);
        assert_eq!(d.get_global_attr_i32("grid_origin_y").unwrap(), [3]);
    }
    assert_eq!(r.read_var_f64("x").unwrap(), [9.5, 17.5, 25.5]);
    assert_eq!(r.read_var_f64("y").unwrap(), [10.5, 18.5]);
    let u = r.read_var_f32("u").unwrap();
    assert_eq!(&u[..2], [1.5, 2.0]);
    assert!(u[2].is_nan());
    assert_eq!(&u[3..], [0.125, -3.75, 0.0]);
    assert_eq!(r.read_var_f32("v").unwrap()[3], -1.0);
    // chc by hand: valid, rejected, no correlation, interpolated, masked, valid.
    assert_eq!(r.read_var_i32("chc").unwrap(), [1, 0, 0, 1, 0, 1]);
    assert_eq!(r.read_var_i32("status").unwrap(), [0, 4, 6, 4, 1, 0]);
    assert_eq!(r.read_var_i32("interpolated").unwrap(), [0, 0, 0, 1, 0, 0]);
    assert_eq!(r.read_var_f32("peak_ratio").unwrap()[5], 4.5);
}

#[test]
fn netcdf_without_delta_t_has_no_delta_t_attribute() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.nc");
    let mut f = field();
    f.delta_t = None;
    f.extra.clear();
    write_field(&path, &f).unwrap();
    let r = FileReader::open(&path).unwrap();
    assert!(!r.data_set().has_global_attr("delta_t"));
    assert_same(&read_field(&path).unwrap(), &f);
}

#[test]
fn series_has_dims_t_y_x_and_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.nc");
    let frames: Vec<VectorField> = (0..3)
        .map(|i| {
            let mut f = field();
            f.u.iter_mut().for_each(|u| *u += i as f32);
            f
        })
        .collect();
    write_series(&path, &frames, &[0.0, 10.0, 20.0]).unwrap();

    let mut r = FileReader::open(&path).unwrap();
    {
        let d = r.data_set();
        assert_eq!(d.dim_names(), ["t", "y", "x"]);
        assert!(d.get_dim("t").unwrap().is_unlimited());
        assert_eq!(d.num_records(), Some(3));
        assert_eq!(d.get_var("u").unwrap().dim_names(), ["t", "y", "x"]);
        assert_eq!(d.get_var_attr_as_string("t", "units").unwrap(), "frame");
    }
    assert_eq!(r.read_var_f64("t").unwrap(), [0.0, 10.0, 20.0]);
    assert_eq!(r.read_record_f32("u", 2).unwrap()[0], 3.5);

    let s = read_series(&path).unwrap();
    assert_eq!(s.times, [0.0, 10.0, 20.0]);
    assert_eq!(s.fields.len(), 3);
    for (a, b) in s.fields.iter().zip(&frames) {
        assert_same(a, b);
    }
    let e = read_field(&path).unwrap_err();
    assert!(e.to_string().contains("series of 3 frames"), "{e}");
}

#[test]
fn series_failing_midway_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.nc");
    let f = field();
    let e = write_series_with(&path, &f, &[0.0, 1.0, 2.0], "s", |i| {
        if i == 1 {
            Err(Error::bad_image("frame1.tif", "truncated"))
        } else {
            Ok(field())
        }
    })
    .unwrap_err();
    assert!(e.to_string().contains("frame1.tif"), "{e}");
    assert!(entries(dir.path()).is_empty(), "{:?}", entries(dir.path()));

    // A frame on another grid is refused.
    let mut other = field();
    other.grid.origin_x = 3;
    let e = write_series(&path, &[f, other], &[0.0, 1.0]).unwrap_err();
    assert!(e.to_string().contains("frame 1"), "{e}");
    assert!(entries(dir.path()).is_empty());
}

#[test]
fn failed_writes_leave_no_file_and_no_temporary() {
    let dir = tempfile::tempdir().unwrap();
    let f = field();
    // A directory where the file should go: the final rename fails.
    for name in ["d.csv", "d.nc", "d.txt", "d.vtk"] {
        let target = dir.path().join(name);
        std::fs::create_dir(&target).unwrap();
        let e = write_field(&target, &f).unwrap_err();
        assert!(e.to_string().contains(name), "{e}");
        assert!(target.is_dir());
        std::fs::remove_dir(&target).unwrap();
    }
    assert!(entries(dir.path()).is_empty(), "{:?}", entries(dir.path()));

    // Arrays that disagree with the grid are refused before anything is written.
    let mut broken = field();
    broken.v.pop();
    let e = write_field(&dir.path().join("b.nc"), &broken).unwrap_err();
    assert!(matches!(e, Error::Output { .. }), "{e}");
    assert!(e.to_string().contains("'v' has 5 values"), "{e}");
    let mut bad_name = field();
    bad_name.set_extra("e x", "1", "bad", vec![0.0; 6]);
    assert!(write_field(&dir.path().join("b.csv"), &bad_name).is_err());
    bad_name.extra.clear();
    bad_name.set_extra("status", "1", "clash", vec![0.0; 6]);
    assert!(write_field(&dir.path().join("b.csv"), &bad_name).is_err());
    assert!(entries(dir.path()).is_empty());

    // A missing directory names the file.
    let e = write_field(&dir.path().join("no/such/f.csv"), &f).unwrap_err();
    assert!(e.to_string().contains("f.csv"), "{e}");

    // Overwriting works and leaves only the new file.
    let path = dir.path().join("f.nc");
    std::fs::write(&path, b"old").unwrap();
    write_field(&path, &f).unwrap();
    assert_eq!(entries(dir.path()), ["f.nc"]);
    assert_same(&read_field(&path).unwrap(), &f);
}

#[test]
fn openpiv_text_matches_tools_save() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.txt");
    write_field(&path, &field()).unwrap();
    // y reversed within the grid (top row gets y = 18.5) and v negated, as after OpenPIV's
    // transform_coordinates; flags 0 valid, 1 invalid, 2 interpolated; mask 1 where masked.
    assert_eq!(
        lines(&path),
        [
            "# x\ty\tu\tv\tflags\tmask",
            "9.5000e+00\t1.8500e+01\t1.5000e+00\t2.5000e-01\t0.0000e+00\t0.0000e+00",
            "1.7500e+01\t1.8500e+01\t2.0000e+00\t-5.0000e-01\t1.0000e+00\t0.0000e+00",
            "2.5500e+01\t1.8500e+01\tnan\tnan\t1.0000e+00\t0.0000e+00",
            "9.5000e+00\t1.0500e+01\t1.2500e-01\t1.0000e+00\t2.0000e+00\t0.0000e+00",
            "1.7500e+01\t1.0500e+01\t-3.7500e+00\t-2.0000e+00\t1.0000e+00\t1.0000e+00",
            "2.5500e+01\t1.0500e+01\t0.0000e+00\t-0.0000e+00\t0.0000e+00\t0.0000e+00",
        ]
    );
}

#[test]
fn pivlab_ascii_is_crlf_with_y_fastest_and_nan_for_unusable() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.pivlab.txt");
    write_field(&path, &field()).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let expected = [
        "tecpiv 0.1.0 displacement field, ASCII chart output (PIVlab layout)",
        "FRAME: 1, filenames: a.tif & b.tif, conversion factor xy (px -> m): 1, \
         conversion factor uv (px/frame -> m/s): 1",
        "x [px],y [px],u [px/frame],v [px/frame],Vector type [-],exx [1/frame]",
        "9.5,10.5,1.5,-0.25,1,0.5",
        "9.5,18.5,0.125,-1,2,0",
        "17.5,10.5,NaN,NaN,2,-0.25",
        "17.5,18.5,NaN,NaN,0,0.125",
        "25.5,10.5,NaN,NaN,2,NaN",
        "25.5,18.5,0,0,1,3",
    ]
    .map(|l| format!("{l}\r\n"))
    .concat();
    assert_eq!(text, expected);
}

#[test]
fn tecplot_point_zone_with_one_line_header() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.dat");
    write_field(&path, &field()).unwrap();
    assert_eq!(
        lines(&path),
        [
            "TITLE=\"tecpiv\" VARIABLES=\"x px\", \"y px\", \"u px\", \"v px\", \"chc\", \
             \"status\", \"interpolated\", \"snr\", \"peak_ratio\", \"exx 1/frame\" \
             ZONE I=3, J=2, F=POINT",
            "9.5, 10.5, 1.5, -0.25, 1, 0, 0, 12.5, 3, 0.5",
            "17.5, 10.5, 2, 0.5, 0, 4, 0, 2.5, 1.25, -0.25",
            "25.5, 10.5, 0, 0, 0, 6, 0, 0, 0, 0",
            "9.5, 18.5, 0.125, -1, 1, 4, 1, 8, 2, 0",
            "17.5, 18.5, -3.75, 2, 0, 1, 0, 0, 0, 0.125",
            "25.5, 18.5, 0, 0, 1, 0, 0, 20, 4.5, 3",
        ]
    );
}

#[test]
fn vtk_structured_points() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.vtk");
    write_field(&path, &field()).unwrap();
    let l = lines(&path);
    assert_eq!(
        l[..12],
        [
            "# vtk DataFile Version 3.0",
            "tecpiv 0.1.0 displacement field [px]",
            "ASCII",
            "DATASET STRUCTURED_POINTS",
            "DIMENSIONS 3 2 1",
            "ORIGIN 9.5 10.5 0",
            "SPACING 8 8 1",
            "POINT_DATA 6",
            "VECTORS displacement float",
            "1.5 -0.25 0",
            "2 0.5 0",
            "nan nan 0",
        ]
    );
    let section = |name: &str| -> Vec<String> {
        let at = l
            .iter()
            .position(|s| s.starts_with(&format!("SCALARS {name} ")))
            .unwrap();
        assert_eq!(l[at + 1], "LOOKUP_TABLE default");
        l[at + 2..at + 8].to_vec()
    };
    assert_eq!(l.iter().filter(|s| s.starts_with("SCALARS")).count(), 6);
    assert_eq!(section("chc"), ["1", "0", "0", "1", "0", "1"]);
    assert_eq!(section("status"), ["0", "4", "6", "4", "1", "0"]);
    assert_eq!(section("exx"), ["0.5", "-0.25", "nan", "0", "0.125", "3"]);
    assert!(l.contains(&"SCALARS snr float 1".to_string()));
    assert!(l.contains(&"SCALARS interpolated int 1".to_string()));
}

#[test]
fn pivpy_text_has_five_columns() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.pivpy.txt");
    write_field(&path, &field()).unwrap();
    assert_eq!(
        lines(&path),
        [
            "# x\ty\tu\tv\tchc",
            "9.5\t10.5\t1.5\t-0.25\t1",
            "17.5\t10.5\t2\t0.5\t0",
            "25.5\t10.5\tNaN\tNaN\t0",
            "9.5\t18.5\t0.125\t-1\t1",
            "17.5\t18.5\t-3.75\t2\t0",
            "25.5\t18.5\t0\t0\t1",
        ]
    );
}

#[test]
fn explicit_format_overrides_the_extension() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("field.out");
    assert!(write_field(&path, &field()).is_err());
    write_field_as(&path, &field(), "pivpy".parse::<Format>().unwrap()).unwrap();
    assert_eq!(lines(&path)[0], "# x\ty\tu\tv\tchc");
    let e = read_field(&dir.path().join("field.txt")).unwrap_err();
    assert!(e.to_string().contains("unsupported"), "{e}");
}

#[test]
fn bad_files_give_errors_that_name_them() {
    let dir = tempfile::tempdir().unwrap();
    let nc = dir.path().join("garbage.nc");
    std::fs::write(&nc, b"this is not a netcdf file at all, just text").unwrap();
    let e = read_field(&nc).unwrap_err();
    assert!(e.to_string().contains("garbage.nc"), "{e}");

    // A truncated NetCDF file: header intact, data cut short.
    let good = dir.path().join("good.nc");
    write_field(&good, &field()).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    for cut in [10, bytes.len() / 2, bytes.len() - 8] {
        let t = dir.path().join(format!("cut{cut}.nc"));
        std::fs::write(&t, &bytes[..cut]).unwrap();
        let e = read_field(&t).unwrap_err();
        assert!(e.to_string().contains(&format!("cut{cut}.nc")), "{e}");
    }

    let csv = dir.path().join("bad.csv");
    std::fs::write(&csv, "x,y,u,v\n1,1,0.5,abc\n").unwrap();
    let e = read_field(&csv).unwrap_err();
    assert!(e.to_string().contains("bad.csv: line 2"), "{e}");
    std::fs::write(&csv, "x,y,u,v\n1,1,0.5,0\n2,1,0.5,0\n1,2,0.5,0\n").unwrap();
    let e = read_field(&csv).unwrap_err();
    assert!(e.to_string().contains("x must vary fastest"), "{e}");
    std::fs::write(&csv, "a,b\n1,2\n").unwrap();
    assert!(read_field(&csv).is_err());
    std::fs::write(&csv, "").unwrap();
    assert!(read_field(&csv).is_err());
}

#[test]
fn corrupted_netcdf_headers_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.nc");
    write_field(&good, &field()).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let path = dir.path().join("corrupt.nc");
    // The data after the header: x (3 doubles), y (2 doubles), 8 variables of 6 4-byte values.
    let header_len = bytes.len() - (3 * 8 + 2 * 8 + 8 * 6 * 4);
    // Header fields are 4-byte big-endian words: a huge value in the high byte of each word
    // (0x7f) and a small change in its low byte (+5) wreck counts, lengths, tags, types
    // and ids in turn.
    for at in 0..header_len {
        let values = match at % 4 {
            0 => vec![0x7f],
            3 => vec![bytes[at].wrapping_add(5)],
            _ => continue,
        };
        for value in values {
            let mut b = bytes.clone();
            b[at] = value;
            std::fs::write(&path, &b).unwrap();
            if let Err(e) = read_field(&path) {
                assert!(e.to_string().contains("corrupt.nc"), "{e}");
            }
        }
    }
}

/// The 3×2 field in mm on the board, as a calibration leaves it: positions per vector, y up.
/// `bend` tilts the rows, as seen through a perspective view.
fn physical(bend: f64) -> VectorField {
    let mut f = field();
    let g = f.grid;
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for iy in 0..g.ny {
        for ix in 0..g.nx {
            // 0.25 mm/px about a board origin; row 0 is the highest.
            x.push(12.0 + 0.25 * g.x(ix));
            y.push(40.0 - 0.25 * g.y(iy) + bend * ix as f64);
        }
    }
    f.space = Space::Physical(PhysicalPositions {
        unit: "mm".into(),
        x,
        y,
    });
    f
}

#[test]
fn calibrated_field_round_trips_with_mm_axes_and_y_up() {
    let dir = tempfile::tempdir().unwrap();
    let f = physical(0.0);
    let (xs, ys) = f.axes().unwrap();
    assert_eq!(xs, [14.375, 16.375, 18.375]);
    assert_eq!(ys, [37.375, 35.375]);
    let nc = dir.path().join("mm.nc");
    write_field(&nc, &f).unwrap();
    assert_same(&read_field(&nc).unwrap(), &f);
    let mut r = FileReader::open(&nc).unwrap();
    let d = r.data_set();
    for name in ["x", "y", "u", "v"] {
        assert_eq!(
            d.get_var_attr_as_string(name, "units").unwrap(),
            "mm",
            "{name}"
        );
    }
    assert!(d
        .get_var_attr_as_string("y", "long_name")
        .unwrap()
        .contains("up"));
    assert!(d
        .get_var_attr_as_string("v", "long_name")
        .unwrap()
        .contains("up"));
    assert!(!d.has_var("x_world"));
    assert_eq!(d.get_var_attr_as_string("snr", "units").unwrap(), "1");
    assert_eq!(r.read_var_f64("y").unwrap(), [37.375, 35.375]);
    assert_eq!(r.read_var_f64("x").unwrap(), [14.375, 16.375, 18.375]);

    let csv = dir.path().join("mm.csv");
    write_field(&csv, &f).unwrap();
    assert_same(&read_field(&csv).unwrap(), &f);
    assert_eq!(lines(&csv)[1], "14.375,37.375,1.5,-0.25,0,12.5,3,0,1,0.5");
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sidecar_path(&csv)).unwrap()).unwrap();
    for c in 0..4 {
        assert_eq!(side["columns"][c]["units"], "mm");
    }
    assert_eq!(
        side["columns"][1]["long_name"],
        "board y of the vector (up)"
    );
}

#[test]
fn bent_calibrated_grid_keeps_every_position() {
    let dir = tempfile::tempdir().unwrap();
    let f = physical(0.125);
    assert!(f.axes().is_none());
    let nc = dir.path().join("bent.nc");
    write_field(&nc, &f).unwrap();
    assert_same(&read_field(&nc).unwrap(), &f);
    let mut r = FileReader::open(&nc).unwrap();
    let d = r.data_set();
    assert_eq!(d.get_var_attr_as_string("x", "units").unwrap(), "px");
    assert_eq!(d.get_var("x_world").unwrap().dim_names(), ["y", "x"]);
    assert_eq!(d.get_var_attr_as_string("y_world", "units").unwrap(), "mm");
    assert_eq!(d.get_var_attr_as_string("u", "units").unwrap(), "mm");
    assert_eq!(
        d.get_var_attr_as_string("u", "coordinates").unwrap(),
        "x_world y_world"
    );
    let Space::Physical(p) = &f.space else {
        unreachable!()
    };
    assert_eq!(r.read_var_f64("y_world").unwrap(), p.y);
    let csv = dir.path().join("bent.csv");
    write_field(&csv, &f).unwrap();
    assert_same(&read_field(&csv).unwrap(), &f);
    // A series of calibrated fields keeps the positions once.
    let series = dir.path().join("bent_series.nc");
    write_series(&series, &[f.clone(), f.clone()], &[0.0, 1.0]).unwrap();
    let back = read_series(&series).unwrap();
    assert_same(&back.fields[1], &f);
    let mut other = f.clone();
    other.space = Space::Pixels;
    assert!(write_series(&series, &[f.clone(), other], &[0.0, 1.0]).is_err());
    // Positions that do not match the grid are refused.
    let mut short = f.clone();
    if let Space::Physical(p) = &mut short.space {
        p.x.pop();
    }
    let e = write_field(&dir.path().join("short.nc"), &short).unwrap_err();
    assert!(e.to_string().contains("'x' has 5 values"), "{e}");
}

#[test]
fn peer_formats_carry_the_calibrated_units() {
    let dir = tempfile::tempdir().unwrap();
    let f = physical(0.125);
    let text = |name: &str, format: Format| {
        let p = dir.path().join(name);
        write_field_as(&p, &f, format).unwrap();
        lines(&p)
    };
    let tec = text("f.dat", Format::Tecplot);
    assert!(
        tec[0].contains("VARIABLES=\"x mm\", \"y mm\", \"u mm\", \"v mm\""),
        "{}",
        tec[0]
    );
    assert!(
        tec[1].starts_with("14.375, 37.375, 1.5, -0.25"),
        "{}",
        tec[1]
    );
    let vtk = text("f.vtk", Format::Vtk);
    assert_eq!(vtk[1], "tecpiv 0.1.0 displacement field [mm]");
    assert_eq!(vtk[3], "DATASET STRUCTURED_GRID");
    assert_eq!(vtk[5], "POINTS 6 double");
    assert_eq!(vtk[7], "16.375 37.5 0");
    // OpenPIV's y-up convention is the board's already: nothing is flipped.
    let openpiv = text("f.txt", Format::OpenPiv);
    assert_eq!(
        openpiv[1],
        "1.4375e+01\t3.7375e+01\t1.5000e+00\t-2.5000e-01\t0.0000e+00\t0.0000e+00"
    );
    let pivlab = text("f.pivlab.txt", Format::PivLab);
    assert!(
        pivlab[1].contains("calibrated: board axes in mm, y up"),
        "{}",
        pivlab[1]
    );
    assert!(pivlab[2].starts_with("x [mm],y [mm],u [mm/frame],v [mm/frame]"));
    let pivpy = text("f.pivpy.txt", Format::PivpyText);
    assert_eq!(pivpy[1], "14.375\t37.375\t1.5\t-0.25\t1");
}

/// Every variable of a series file with cumulative fields and per-pair derivatives: pixels
/// spelt `px`, and long names that fit an xarray plot label (units beside them, not inside).
#[test]
fn series_attributes_are_short_and_spell_pixels_one_way() {
    use tecpiv::cumulative::{write_cumulative_series, SeriesOptions};
    use tecpiv::grid::GridSpec;
    use tecpiv::synth::{exact_field, Flow};
    let dir = tempfile::tempdir().unwrap();
    let grid = Grid::new(&GridSpec::square(32, 16), 256, 192).unwrap();
    let flow = Flow::SolidRotation {
        cx: 120.0,
        cy: 90.0,
        angle_rad: 0.004,
    };
    let increments = (0..3).map(|_| {
        let mut f = exact_field(&flow, &grid);
        tecpiv::derivatives::compute(&mut f, None, None)?;
        Ok(f)
    });
    let path = dir.path().join("series.nc");
    write_cumulative_series(
        &path,
        increments,
        &[1.0, 2.0, 3.0],
        &SeriesOptions::default(),
    )
    .unwrap();
    let r = FileReader::open(&path).unwrap();
    let d = r.data_set();
    let names = d.get_var_names();
    for name in [
        "u",
        "omega",
        "eul_exy",
        "eul_gmax",
        "eul_e1",
        "eul_theta_p",
        "u_lag",
        "s1",
    ] {
        assert!(names.iter().any(|n| n == name), "{name} in {names:?}");
    }
    for name in &names {
        let units = d.get_var_attr_as_string(name, "units").unwrap_or_default();
        assert!(!units.contains("pix"), "{name}: units {units}");
        let long = d.get_var_attr_as_string(name, "long_name").unwrap();
        assert!(
            long.chars().count() <= 40,
            "{name}: '{long}' is {} chars",
            long.len()
        );
        for unit in ["[", "px", "pix", "1/pair", "degree"] {
            assert!(!long.contains(unit), "{name}: '{long}' names a unit");
        }
    }
    for name in ["x", "y", "u", "v", "u_eul", "v_lag", "path_length"] {
        assert_eq!(
            d.get_var_attr_as_string(name, "units").unwrap(),
            "px",
            "{name}"
        );
    }
}
