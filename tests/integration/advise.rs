//! The settings advisor on real textures with exact truth made here: PIVlab's photograph of
//! sand and its Kármán-street particle image, each moved by a field the advisor never uses (a
//! sinusoidal field, a rotation with a translation) of other magnitudes. Every candidate is run
//! on that pair: the recommended one must be within 1.3× of the best candidate's measured
//! error, and the advisor's estimate within a factor 2.5 of the recommended one's.

use crate::bin::{tecpiv, tecpiv_ok};
use std::path::Path;
use tecpiv::advise::{self, AdviseOptions, Candidate};
use tecpiv::cli::advise::{candidate_settings, piv_settings};
use tecpiv::correlate::cpu::CpuEngine;
use tecpiv::field::{Status, VectorField};
use tecpiv::image::Image;
use tecpiv::image_io::{read_image, write_image, BitDepth};
use tecpiv::pipeline::Pipeline;
use tecpiv::project::Project;
use tecpiv::synth::warp;

fn data(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// 8-bit frame A (the file's grey rounded) and frame B moved by `flow`, quantised alike.
fn pair(name: &str, flow: &(dyn Fn(f64, f64) -> (f64, f64) + Sync)) -> (Image, Image) {
    let mut a = read_image(&data(name)).unwrap();
    a.data.iter_mut().for_each(|v| *v = v.round());
    let b = warp::to_image(a.width, a.height, &warp::warp(&a, flow), Some(255.0));
    (a, b)
}

/// RMS error (px) of `field` against `flow` over the vectors at least `margin` px from the
/// frame's edges; infinite when fewer than 97 % of them are valid.
fn rms(field: &VectorField, flow: &dyn Fn(f64, f64) -> (f64, f64), margin: f64) -> f64 {
    let g = &field.grid;
    let (w, h) = (g.image_width as f64, g.image_height as f64);
    let (mut s2, mut n, mut compared) = (0.0, 0usize, 0usize);
    for iy in 0..g.ny {
        for ix in 0..g.nx {
            let (x, y) = field.position(ix, iy);
            if x < margin || y < margin || x > w - 1.0 - margin || y > h - 1.0 - margin {
                continue;
            }
            compared += 1;
            let k = field.index(ix, iy);
            if field.status[k] != Status::Valid {
                continue;
            }
            let (u, v) = flow(x, y);
            s2 += (f64::from(field.u[k]) - u).powi(2) + (f64::from(field.v[k]) - v).powi(2);
            n += 1;
        }
    }
    if (n as f64) < 0.97 * compared as f64 {
        return f64::INFINITY;
    }
    (s2 / n as f64).sqrt()
}

fn measured(c: &Candidate, (a, b): &(Image, Image), flow: &dyn Fn(f64, f64) -> (f64, f64)) -> f64 {
    let pipeline = Pipeline::new(candidate_settings(c).unwrap()).unwrap();
    let (field, _) = pipeline.process(&CpuEngine::new(), (a, b)).unwrap();
    rms(&field, flow, 68.0)
}

fn check_texture(name: &str, flow: &(dyn Fn(f64, f64) -> (f64, f64) + Sync)) {
    let frame = read_image(&data(name)).unwrap();
    let engine = CpuEngine::new();
    let advice = advise::advise(
        &engine,
        &frame,
        &AdviseOptions::default(),
        &candidate_settings,
    )
    .unwrap();
    let test = pair(name, flow);
    let mut best = f64::INFINITY;
    for m in advice.measured.iter().filter(|m| m.usable()) {
        let e = measured(&m.candidate, &test, flow);
        println!(
            "{name}: {:<48} advisor {:.4} px, measured {e:.4} px",
            m.candidate.label(),
            m.rms_px
        );
        best = best.min(e);
    }
    let rec = advice.recommended().expect("a recommendation");
    let e = measured(&rec.candidate, &test, flow);
    println!(
        "{name}: recommended {}: advisor {:.4} px, measured {e:.4} px, best measured {best:.4} px",
        rec.candidate.label(),
        rec.rms_px
    );
    assert!(e <= 1.3 * best, "{name}: recommended {e} vs best {best}");
    let ratio = rec.rms_px / e;
    assert!(
        (1.0 / 2.5..=2.5).contains(&ratio),
        "{name}: estimate {} vs measured {e}",
        rec.rms_px
    );
}

#[test]
fn recommendation_holds_on_real_sand_moved_by_a_sinusoidal_field() {
    use std::f64::consts::TAU;
    let flow = |x: f64, y: f64| {
        (
            1.1 + 0.6 * (TAU * (x + 0.3 * y) / 300.0).sin(),
            -0.7 + 0.5 * (TAU * y / 260.0 + 0.4).cos(),
        )
    };
    check_texture("Fuerteventura_000000.jpeg", &flow);
}

#[test]
fn recommendation_holds_on_real_particles_moved_by_a_rotation() {
    let (xc, yc, omega) = (512.0, 382.0, 0.0035);
    let flow = move |x: f64, y: f64| (0.9 - omega * (y - yc), 1.6 + omega * (x - xc));
    check_texture("karman_source.bmp", &flow);
}

/// `tecpiv advise --json` prints exactly the documented keys; its recommended arguments run
/// through `tecpiv piv` to the error it estimated (within 2.5×), and its project block gives
/// the same settings as those arguments.
#[test]
fn the_command_prints_json_that_tecpiv_piv_runs() {
    let dir = tempfile::tempdir().unwrap();
    let frame = data("Fuerteventura_000000.jpeg");
    let project = dir.path().join("advice.toml");
    let out = tecpiv_ok(&[
        "advise".as_ref(),
        frame.as_os_str(),
        "--max-displacement".as_ref(),
        "3".as_ref(),
        "--resolution".as_ref(),
        "16".as_ref(),
        "--json".as_ref(),
        "--write-project".as_ref(),
        project.as_os_str(),
    ]);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let keys = |v: &serde_json::Value| -> Vec<String> {
        let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
        k.sort();
        k
    };
    assert_eq!(keys(&json), ["candidates", "recommended"]);
    let candidates = json["candidates"].as_array().unwrap();
    assert!(candidates.len() >= 8, "{}", candidates.len());
    for c in candidates {
        assert_eq!(keys(c), ["args", "bias_px", "rms_px", "seconds", "step_px"]);
        assert!(c["step_px"].as_f64().unwrap() <= 16.0);
        assert!(c["seconds"].as_f64().unwrap() > 0.0);
    }
    let rec = &json["recommended"];
    assert_eq!(keys(rec), ["args", "rms_px", "step_px"]);
    let least = candidates
        .iter()
        .map(|c| c["rms_px"].as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert_eq!(rec["rms_px"].as_f64().unwrap(), least);
    let args: Vec<String> = rec["args"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_str().unwrap().to_string())
        .collect();

    let flow = |x: f64, y: f64| (-1.3 + 0.004 * (y - 180.0), 2.1 - 0.003 * (x - 320.0));
    let (a, b) = pair("Fuerteventura_000000.jpeg", &flow);
    let (pa, pb) = (dir.path().join("a.png"), dir.path().join("b.png"));
    write_image(&pa, &a, BitDepth::U8).unwrap();
    write_image(&pb, &b, BitDepth::U8).unwrap();
    let field_path = dir.path().join("field.nc");
    let mut line = vec![
        "piv".into(),
        pa.clone().into_os_string(),
        pb.clone().into_os_string(),
        "-o".into(),
        field_path.clone().into_os_string(),
    ];
    line.extend(args.iter().map(std::ffi::OsString::from));
    tecpiv_ok(&line);
    let field = tecpiv::output::read_field(&field_path).unwrap();
    let e = rms(&field, &flow, 68.0);
    let estimate = rec["rms_px"].as_f64().unwrap();
    println!(
        "tecpiv piv {}: {e:.4} px, advisor {estimate:.4} px",
        args.join(" ")
    );
    assert!(
        (1.0 / 2.5..=2.5).contains(&(estimate / e)),
        "{estimate} vs {e}"
    );

    let block = std::fs::read_to_string(&project).unwrap();
    let text = format!("[images]\nlist = [\"a.png\", \"b.png\"]\n\n{block}");
    let from_project = Project::parse(&text, &dir.path().join("p.toml"))
        .unwrap()
        .settings;
    let from_args = piv_settings(&args).unwrap();
    if from_args.multipass.is_none() {
        assert_eq!(from_project.grid, from_args.grid, "{block}");
    }
    assert_eq!(from_project.multipass, from_args.multipass, "{block}");
    assert_eq!(
        from_project.enhance.steps, from_args.enhance.steps,
        "{block}"
    );
    assert_eq!(
        from_project.correlation.subpixel,
        from_args.correlation.subpixel
    );
    assert_eq!(
        from_project.correlation.window_offset,
        from_args.correlation.window_offset
    );
    // An existing file is not overwritten.
    let again = tecpiv(&[
        "advise".as_ref(),
        frame.as_os_str(),
        "--write-project".as_ref(),
        project.as_os_str(),
    ]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("advice.toml"));
    assert_eq!(std::fs::read_to_string(&project).unwrap(), block);
}

/// Every candidate's arguments parse as `tecpiv piv` arguments, and its project keys as a
/// project's [piv] and [enhance] tables with the same grid, passes, chain and fit.
#[test]
fn every_candidate_reads_the_same_from_arguments_and_project_keys() {
    let dir = tempfile::tempdir().unwrap();
    let roi = tecpiv::grid::Roi {
        x0: 4,
        y0: 6,
        x1: 600,
        y1: 350,
    };
    for c in advise::candidates(5.0, Some(12.0), 256, Some(roi)) {
        let from_args = candidate_settings(&c).unwrap();
        let text = format!(
            "[images]\nlist = [\"a.png\", \"b.png\"]\n\n{}",
            c.project_block()
        );
        let p = Project::parse(&text, &dir.path().join("p.toml"))
            .unwrap()
            .settings;
        if from_args.multipass.is_none() {
            assert_eq!(p.grid, from_args.grid, "{c:?}");
        }
        assert_eq!(p.multipass, from_args.multipass, "{c:?}");
        assert_eq!(p.enhance.steps, from_args.enhance.steps, "{c:?}");
        assert_eq!(p.correlation.subpixel, from_args.correlation.subpixel);
        assert_eq!(
            p.correlation.window_offset,
            from_args.correlation.window_offset
        );
    }
}
