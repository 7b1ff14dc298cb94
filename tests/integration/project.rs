//! Project files: every key error names the key and the file; pairing; `tecpiv init` writes a
//! template that `tecpiv run` accepts as is.

use crate::bin::{command as bin, succeed};
use crate::fixtures;
use std::path::{Path, PathBuf};
use tecpiv::project::{Pair, Pairing, Project};
use tecpiv::synth::Flow;

/// `n` frames of a uniform flow (u, v) in `dir/frames/img_<i>.tif` (unpadded numbers).
fn write_frames(dir: &Path, n: usize, size: usize, (u, v): (f64, f64)) -> Vec<PathBuf> {
    let flow = Flow::Uniform { u, v };
    fixtures::write_frames(dir, (size, size), &flow, 11, n, |i| format!("img_{i}.tif"))
}

const MINIMAL: &str = "[images]\nlist = [\"a.tif\", \"b.tif\", \"c.tif\"]\n[piv]\nwindow = 32\n";

fn parse(text: &str) -> Result<Project, String> {
    Project::parse(text, Path::new("/data/exp1/project.toml")).map_err(|e| e.to_string())
}

#[test]
fn errors_name_the_key_and_the_file() {
    let cases: &[(&str, &str)] = &[
        ("[piv]\nwindw = 64\n", "piv.windw"),
        ("[piv]\nwindow = \"big\"\n", "piv.window"),
        ("[piv]\nwindow = 64\nstep = 0\n", "piv.step"),
        ("[piv]\nwindow = [64, 0]\n", "piv.window"),
        ("[piv]\nwindow = 64\noverlap = 150\n", "piv.overlap"),
        (
            "[piv]\nwindow = 64\nstep = 16\noverlap = 50\n",
            "piv.overlap",
        ),
        ("[piv]\nwindow = 64\nroi = [10, 0, 5, 20]\n", "piv.roi"),
        ("[piv]\nwindow = 64\nsubpixel = \"cubic\"\n", "piv.subpixel"),
        ("[piv]\npasses = [64, 0]\n", "piv.passes"),
        ("[piv]\nstep = 8\n", "piv.window"),
        (
            "[piv]\nwindow = 32\n[pairing]\nmode = \"sideways\"\n",
            "pairing.mode",
        ),
        (
            "[piv]\nwindow = 32\n[pairing]\nmode = \"reference\"\nreference = 99\n",
            "pairing.reference",
        ),
        (
            "[piv]\nwindow = 32\n[pairing]\nmode = \"reference\"\n",
            "pairing.reference",
        ),
        ("[piv]\nwindow = 32\n[pairing]\nskip = -1\n", "pairing.skip"),
        (
            "[piv]\nwindow = 32\n[output]\nformat = \"xls\"\n",
            "output.format",
        ),
        (
            "[piv]\nwindow = 32\n[output]\nformat = \"vtk\"\nseries = true\n",
            "output.format",
        ),
        (
            "[piv]\nwindow = 32\n[output]\nseriess = true\n",
            "output.seriess",
        ),
        (
            "[piv]\nwindow = 32\n[output]\ncumulative = \"yes\"\n",
            "output.cumulative",
        ),
        ("dt = -1.0\n[piv]\nwindow = 32\n", "dt"),
        ("colour = 1\n[piv]\nwindow = 32\n", "colour"),
        (
            "[piv]\nwindow = 32\n[[filters]]\nfilter = \"normalised_median\"\nthreshhold = 2.0\n",
            "filters.threshhold",
        ),
        (
            "[piv]\nwindow = 32\n[[filters]]\nfilter = \"magic\"\n",
            "filters",
        ),
        (
            "[piv]\nwindow = 32\n[replacement]\nmethod = \"magic\"\n",
            "replacement",
        ),
        (
            "[piv]\nwindow = 32\n[enhance]\nbackground = { window = 100, sigmaa = 10.0 }\n",
            "sigmaa",
        ),
        (
            "[piv]\nwindow = 32\n[enhance]\ninvert = 1\n",
            "enhance.invert",
        ),
        (
            "[piv]\nwindow = 32\n[derivatives]\nscale_px_per_mm = 0.0\n",
            "derivatives.scale_px_per_mm",
        ),
        (
            "[piv]\nwindow = 32\n[calibration]\nfile = \"c.toml\"\nrectfy = true\n",
            "calibration.rectfy",
        ),
        (
            "[piv]\nwindow = 32\n[derivatives]\nscheme = \"sixth_order\"\n",
            "derivatives.scheme",
        ),
    ];
    for (body, key) in cases {
        let text = format!("[images]\nlist = [\"a.tif\", \"b.tif\"]\n{body}");
        let e = parse(&text).expect_err(body);
        assert!(
            e.contains(&format!("`{key}`")) || e.contains(key),
            "{body:?}: {e}"
        );
        assert!(e.contains("/data/exp1/project.toml"), "{body:?}: {e}");
    }
    // Missing sections and images name their key too.
    let e = parse("[piv]\nwindow = 32\n").unwrap_err();
    assert!(e.contains("images"), "{e}");
    let e = parse("[images]\nlist = [\"a.tif\", \"b.tif\"]\n").unwrap_err();
    assert!(e.contains("piv"), "{e}");
    let e = parse("[images]\nlist = [\"a.tif\"]\n[piv]\nwindow = 32\n").unwrap_err();
    assert!(e.contains("`images`") && e.contains("at least 2"), "{e}");
    // Cumulative sums need a chain of pairs.
    let e = parse(
        "[images]\nlist = [\"a\", \"b\", \"c\"]\n[pairing]\nmode = \"reference\"\nreference = 0\n\
         [piv]\nwindow = 32\n[output]\ncumulative = true\n",
    )
    .unwrap_err();
    assert!(e.contains("output.cumulative"), "{e}");
}

#[test]
fn derivative_scheme_reaches_the_settings() {
    use tecpiv::derivatives::Scheme;
    let scheme = |body: &str| {
        parse(&format!("{MINIMAL}{body}"))
            .unwrap()
            .settings
            .post
            .derivatives
            .map(|d| d.scheme)
    };
    assert_eq!(
        scheme("[derivatives]\nscheme = \"fourth_order\"\n"),
        Some(Scheme::FourthOrder)
    );
    assert_eq!(
        scheme("[derivatives]\ndt = 2.0\n"),
        Some(Scheme::SecondOrder)
    );
    assert_eq!(scheme(""), None);
    // The error names the line and the key, and what would have been accepted.
    let e = parse(&format!("{MINIMAL}[derivatives]\nscheme = \"fourth\"\n")).unwrap_err();
    assert!(
        e.contains("`derivatives.scheme`") && e.contains("project.toml:6"),
        "{e}"
    );
    assert!(e.contains("fourth_order"), "{e}");
}

/// `[derivatives] scheme` reaches the per-pair derivatives and the series' strain: the series
/// equals one made from the per-pair files with that scheme, and differs from second order.
#[test]
fn derivative_scheme_reaches_the_pairs_and_the_series() {
    use tecpiv::cumulative::{write_cumulative_series, SeriesOptions};
    use tecpiv::derivatives::Scheme;
    let dir = tempfile::tempdir().unwrap();
    write_frames(dir.path(), 4, 160, (0.8, -0.45));
    let run = |name: &str, scheme: &str| {
        let project = dir.path().join(format!("{name}.toml"));
        std::fs::write(
            &project,
            format!(
                "[images]\nglob = \"frames/*.tif\"\n[piv]\nwindow = 32\nstep = 8\n\
                 [derivatives]\nscheme = \"{scheme}\"\n\
                 [output]\ndirectory = \"{name}\"\ncumulative = true\n"
            ),
        )
        .unwrap();
        succeed(
            bin()
                .args(["run", "--backend", "cpu", "--threads", "1"])
                .arg(&project),
        );
        let out = dir.path().join(name);
        let pairs: Vec<_> = (0..3)
            .map(|a| {
                tecpiv::output::read_field(&out.join(format!("pairs/pair_{a:05}_{:05}.nc", a + 1)))
                    .unwrap()
            })
            .collect();
        let series = tecpiv::output::read_series(&out.join("series.nc")).unwrap();
        (pairs, series)
    };
    let (second_pairs, second) = run("second", "second_order");
    let (fourth_pairs, fourth) = run("fourth", "fourth_order");
    // The per-pair derivatives: the same displacements, other stencils.
    assert_eq!(second_pairs[0].u, fourth_pairs[0].u);
    let exx = |f: &tecpiv::field::VectorField| f.extra("exx").unwrap().values.clone();
    assert_ne!(exx(&second_pairs[0]), exx(&fourth_pairs[0]));
    let mut again = tecpiv::field::VectorField::clone(&fourth_pairs[0]);
    again.extra.clear();
    tecpiv::derivatives::compute_with(&mut again, None, None, Scheme::FourthOrder).unwrap();
    assert_eq!(exx(&again), exx(&fourth_pairs[0]));
    // The series' strain.
    let path = dir.path().join("again.nc");
    let options = SeriesOptions {
        derivatives: Scheme::FourthOrder,
        ..SeriesOptions::default()
    };
    let times: Vec<f64> = (1..4).map(f64::from).collect();
    write_cumulative_series(&path, fourth_pairs.into_iter().map(Ok), &times, &options).unwrap();
    let again = tecpiv::output::read_series(&path).unwrap();
    for name in ["eul_exx", "eul_exy", "f_xy"] {
        // Bits, so that NaN (points that left the field) compares equal to itself.
        let last = |s: &tecpiv::output::Series| -> Vec<u32> {
            let e = s.fields[2].extra(name).unwrap();
            e.values.iter().map(|x| x.to_bits()).collect()
        };
        assert_eq!(last(&again), last(&fourth), "{name}");
        assert_ne!(last(&second), last(&fourth), "{name}");
    }
}

#[test]
fn minimal_project_resolves_paths_and_defaults() {
    let p = parse(MINIMAL).unwrap();
    assert_eq!(p.frames[0], Path::new("/data/exp1/a.tif"));
    assert_eq!(p.output.directory, Path::new("/data/exp1/results"));
    assert_eq!(p.settings.grid.window_x, 32);
    assert_eq!(
        p.settings.grid.step_x, 8,
        "default step: a quarter of the window"
    );
    assert_eq!(p.pairing, Pairing::Consecutive { skip: 0 });
    assert_eq!(p.pairs(), vec![Pair { a: 0, b: 1 }, Pair { a: 1, b: 2 }]);
    assert!(p.settings.multipass.is_none());
    // Multi-pass: the grid is the last pass; by default (coarse predictors) the earlier passes
    // run without overlap and the last window once without overlap before its own step.
    let head = "[images]\nlist = [\"a\", \"b\"]\n[piv]\npasses = [64, [32, 8]]\noverlap = 50\n";
    let steps = |text: &str| {
        let p = parse(text).unwrap();
        assert_eq!((p.settings.grid.window_x, p.settings.grid.step_x), (32, 8));
        let m = p.settings.multipass.unwrap();
        m.passes
            .iter()
            .map(|p| (p.window.0, p.step.0))
            .collect::<Vec<_>>()
    };
    assert_eq!(steps(head), [(64, 64), (32, 32), (32, 8)]);
    let overlapped = format!("{head}predictors = \"overlapped\"\n");
    assert_eq!(steps(&overlapped), [(64, 32), (32, 8)]);
    let e = parse(&format!("{head}predictors = \"dense\"\n")).unwrap_err();
    assert!(e.contains("predictors"), "{e}");
}

#[test]
fn pairings_skip_and_reference() {
    let list: Vec<String> = (0..7).map(|i| format!("\"f{i}.tif\"")).collect();
    let head = format!(
        "[images]\nlist = [{}]\n[piv]\nwindow = 32\n",
        list.join(", ")
    );
    let p = parse(&format!("{head}[pairing]\nskip = 1\n")).unwrap();
    let ab: Vec<(usize, usize)> = p.pairs().iter().map(|p| (p.a, p.b)).collect();
    assert_eq!(ab, [(0, 2), (2, 4), (4, 6)]);
    let p = parse(&format!(
        "dt = 0.5\n{head}[pairing]\nmode = \"reference\"\nreference = 4\n"
    ))
    .unwrap();
    let ab: Vec<(usize, usize)> = p.pairs().iter().map(|p| (p.a, p.b)).collect();
    assert_eq!(ab, [(4, 5), (4, 6)]);
    assert_eq!(p.pair_dt(p.pairs()[1]), Some(1.0));
    assert_eq!(p.pair_settings(p.pairs()[1]).dt, Some(1.0));
    let p = parse(&format!(
        "{head}[pairing]\nmode = \"reference\"\nreference = 0\nskip = 2\n"
    ))
    .unwrap();
    let ab: Vec<(usize, usize)> = p.pairs().iter().map(|p| (p.a, p.b)).collect();
    assert_eq!(ab, [(0, 3), (0, 6)]);
}

#[test]
fn glob_sorts_frames_naturally() {
    let dir = tempfile::tempdir().unwrap();
    let frames = write_frames(dir.path(), 12, 64, (0.5, 0.0));
    let path = dir.path().join("p.toml");
    std::fs::write(
        &path,
        "[images]\nglob = \"frames/img_*.tif\"\n[piv]\nwindow = 32\n",
    )
    .unwrap();
    let p = Project::load(&path).unwrap();
    assert_eq!(p.frames.len(), 12);
    for (got, want) in p.frames.iter().zip(&frames) {
        assert_eq!(got.canonicalize().unwrap(), want.canonicalize().unwrap());
    }
    std::fs::write(
        &path,
        "[images]\nglob = \"nothing/*.tif\"\n[piv]\nwindow = 32\n",
    )
    .unwrap();
    let e = Project::load(&path).unwrap_err().to_string();
    assert!(e.contains("images.glob") && e.contains("p.toml"), "{e}");
}

#[test]
fn init_creates_the_project_directory_and_names_a_blocked_one() {
    let dir = tempfile::tempdir().unwrap();
    let project = dir.path().join("exp42/run1/tecpiv.toml");
    succeed(bin().arg("init").arg(&project));
    let text = std::fs::read_to_string(&project).unwrap();
    assert_eq!(text, tecpiv::project::TEMPLATE);
    // A file where the directory should be: an error naming the path, nothing written.
    std::fs::write(dir.path().join("blocker"), "not a directory").unwrap();
    let blocked = dir.path().join("blocker/tecpiv.toml");
    let out = bin().arg("init").arg(&blocked).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("blocker"), "{stderr}");
}

#[test]
fn init_template_runs_as_is() {
    let dir = tempfile::tempdir().unwrap();
    let project = dir.path().join("tecpiv.toml");
    succeed(bin().arg("init").arg(&project));
    // A second init does not overwrite the file.
    let again = bin().arg("init").arg(&project).output().unwrap();
    assert_eq!(again.status.code(), Some(2));
    let (u, v) = (1.3, -0.7);
    write_frames(dir.path(), 4, 192, (u, v));
    succeed(
        bin()
            .args(["run", "--backend", "cpu", "--threads", "1"])
            .arg(&project),
    );
    let results = dir.path().join("results");
    for (a, b) in [(0, 1), (1, 2), (2, 3)] {
        let f = results.join(format!("pairs/pair_{a:05}_{b:05}.nc"));
        let field = tecpiv::output::read_field(&f).unwrap();
        // The template's settings measure the exact uniform displacement.
        for k in 0..field.len() {
            assert!(
                (field.u[k] as f64 - u).abs() < 0.1,
                "{f:?} u[{k}] = {}",
                field.u[k]
            );
            assert!(
                (field.v[k] as f64 - v).abs() < 0.1,
                "{f:?} v[{k}] = {}",
                field.v[k]
            );
        }
    }
    // The series with cumulative fields: three steps, the Eulerian sum after each.
    let series = tecpiv::output::read_series(&results.join("series.nc")).unwrap();
    assert_eq!(series.fields.len(), 3);
    let last = &series.fields[2];
    let u_eul = last.extra("u_eul").unwrap();
    let mid = last.len() / 2;
    assert!(
        (u_eul.values[mid] as f64 - 3.0 * u).abs() < 0.3,
        "{}",
        u_eul.values[mid]
    );
}

#[test]
fn calibration_and_output_resolve_against_the_project_file() {
    let p = parse(
        "[images]\nlist = [\"a\", \"b\"]\n[calibration]\nfile = \"cal/board.toml\"\nrectify = true\n\
         [piv]\nwindow = 32\n[output]\ndirectory = \"/scratch/out\"\nformat = \"csv\"\n",
    )
    .unwrap();
    let cal = p.settings.calibration.as_ref().unwrap();
    assert_eq!(cal.file, Path::new("/data/exp1/cal/board.toml"));
    assert!(cal.rectify);
    assert_eq!(p.output.directory, Path::new("/scratch/out"));
    assert_eq!(p.output.format, tecpiv::output::Format::Csv);
}

#[test]
fn run_refuses_a_bad_project_with_exit_code_2_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(
        &path,
        "[images]\nlist = [\"a\", \"b\"]\n[piv]\nwindow = 32\nstpe = 8\n",
    )
    .unwrap();
    let out = bin().arg("run").arg(&path).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("bad.toml:5") && stderr.contains("`piv.stpe`"),
        "{stderr}"
    );
    assert!(!dir.path().join("results").exists(), "nothing is written");
}

#[test]
fn mask_and_roi_keys_are_checked_and_named() {
    let cases: &[(&str, &str)] = &[
        ("[mask]\npolygn = \"0,0;1,0;1,1\"\n", "mask.polygn"),
        ("[mask]\npolygon = \"0,0;1,x;1,1\"\n", "mask.polygon"),
        (
            "[mask]\nmax_fraction = 1.5\nimage = \"m.png\"\n",
            "mask.max_fraction",
        ),
        ("[mask]\noutside = true\n", "mask"),
        ("[roi]\nfollow = \"circle\"\n", "roi.follow"),
        ("[roi]\nfollow = \"rectangle\"\n", "roi.rectangle"),
        (
            "[roi]\nfollow = \"rectangle\"\nrectangle = [5.0, 0.0, 1.0, 9.0]\n",
            "roi.rectangle",
        ),
        (
            "[roi]\nfollow = \"polygon\"\npolygon = \"0,0;1,1\"\n",
            "roi.polygon",
        ),
        (
            "[pairing]\nmode = \"reference\"\nreference = 0\n[roi]\nfollow = \"polygon\"\n\
             polygon = \"0,0;9,0;9,9\"\n",
            "roi.follow",
        ),
    ];
    for (extra, key) in cases {
        let err = parse(&format!("{MINIMAL}{extra}")).unwrap_err();
        assert!(err.contains(&format!("`{key}`")), "{extra:?}: {err}");
        assert!(err.contains("/data/exp1/project.toml"), "{err}");
    }
    let p = parse(&format!(
        "{MINIMAL}[mask]\nimage = \"m.png\"\npolygon = \"0,0;9,0;9,9\"\noutside = true\n\
         [roi]\nfollow = \"rectangle\"\nrectangle = [1.0, 2.0, 30.0, 40.0]\n"
    ))
    .unwrap();
    let mask = p.mask.unwrap();
    assert_eq!(mask.image.as_deref(), Some(Path::new("/data/exp1/m.png")));
    assert!(mask.outside && mask.max_fraction == 0.5);
    assert_eq!(
        p.roi,
        Some(tecpiv::project::FollowRegion::Rectangle([
            1.0, 2.0, 30.0, 40.0
        ]))
    );
    // The followed region is applied in the series, which it therefore implies.
    assert!(p.output.series);
}

#[test]
fn calibrated_cumulative_series_is_allowed_as_taken_and_rectified() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cal.toml");
    let base = "[images]\nlist = [\"a.tif\", \"b.tif\"]\n[calibration]\nfile = \"board.toml\"\n\
                [piv]\nwindow = 32\n";
    // Frames correlated as taken: the series goes back to pixels through the map.
    let p = Project::parse(
        &format!("{base}[output]\nseries = true\ncumulative = true\n"),
        &path,
    )
    .unwrap();
    assert!(p.output.cumulative && !p.settings.calibration.as_ref().unwrap().rectify);
    // Rectified frames map to mm by a scale and a flip: the cumulative series is allowed.
    let rectified = base.replace("board.toml\"\n", "board.toml\"\nrectify = true\n");
    let p = Project::parse(
        &format!("{rectified}[output]\nseries = true\ncumulative = true\n"),
        &path,
    )
    .unwrap();
    assert!(p.output.cumulative && p.settings.calibration.as_ref().unwrap().rectify);
    // A series of the mm increments alone needs no accumulation and is allowed.
    let p = Project::parse(&format!("{base}[output]\nseries = true\n"), &path).unwrap();
    assert!(p.output.series && !p.output.cumulative);
    // A followed region moves on the pixel grid, the increments taken back to pixels.
    let roi = "[roi]\nfollow = \"rectangle\"\nrectangle = [0.0, 0.0, 9.0, 9.0]\n";
    let p = Project::parse(&format!("{base}{roi}"), &path).unwrap();
    assert!(p.roi.is_some() && p.output.series);
}
