//! `tecpiv plan`: the traffic model on the command line, against counts made here from the
//! frame and window sizes.

use crate::cli::tecpiv;
use serde_json::Value;

fn model(args: &[&str]) -> Value {
    let mut all = vec!["plan", "--json"];
    all.extend_from_slice(args);
    let out = tecpiv(&all);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn stage<'a>(pass: &'a Value, name: &str) -> Option<&'a Value> {
    pass["stages"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == name)
}

#[test]
fn a_single_pass_of_small_windows_is_fused_and_reads_its_frames_once() {
    let m = model(&["--size", "1024", "--window", "32", "--step", "16"]);
    let passes = m["passes"].as_array().unwrap();
    assert_eq!(passes.len(), 1);
    let p = &passes[0];
    assert_eq!(p["kernels"], "fused");
    assert_eq!(p["vectors"], 63 * 63);
    // The grid covers all 1024 rows of both frames: 8 MiB up, read once by the kernel.
    let frames = 2 * 1024 * 1024 * 4;
    assert_eq!(stage(p, "upload").unwrap()["host_bytes"], frames);
    let fused = stage(p, "correlate_fused").unwrap();
    assert_eq!(fused["dispatches"], p["chunks"]);
    assert_eq!(fused["write_bytes"], 63 * 63 * 32);
    let per_vector = p["kernel_bytes_per_vector"].as_f64().unwrap();
    let windows = p["window_pair_bytes"].as_f64().unwrap();
    assert_eq!(windows, 2.0 * 32.0 * 32.0 * 4.0);
    assert!(per_vector <= 2.0 * windows, "{per_vector} B per vector");
    // Bound by bandwidth: the device bytes over 3350 GB/s, stage by stage.
    let total: f64 = p["stages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| (s["read_bytes"].as_f64().unwrap() + s["write_bytes"].as_f64().unwrap()) / 3350e9)
        .sum();
    assert!((m["seconds"].as_f64().unwrap() - total).abs() < 1e-12);

    let chain = model(&[
        "--size",
        "1024",
        "--window",
        "32",
        "--step",
        "16",
        "--kernels",
        "unfused",
    ]);
    let c = &chain["passes"][0];
    assert!(stage(c, "fft").is_some() && stage(c, "correlate_fused").is_none());
    assert!(c["kernel_bytes_per_vector"].as_f64().unwrap() > 10.0 * per_vector);
}

#[test]
fn a_multi_pass_deforms_on_the_device_in_bands_where_a_frame_exceeds_one_binding() {
    let args = [
        "--size",
        "8688x5792",
        "--passes",
        "128,64,32",
        "--step",
        "16",
    ];
    let m = model(&args);
    let windows: Vec<(u64, u64)> = m["passes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p["window"].as_u64().unwrap(), p["step"].as_u64().unwrap()))
        .collect();
    // Predictors without overlap, the last window once without overlap, then its own step.
    assert_eq!(windows, [(128, 128), (64, 64), (32, 32), (32, 16)]);
    let frame = 8688 * 5792 * 4;
    for (i, p) in m["passes"].as_array().unwrap().iter().enumerate() {
        let deform = stage(p, "deform");
        assert_eq!(deform.is_some(), i > 0, "pass {i}");
        if let Some(d) = deform {
            assert!(d["host_bytes"].as_u64().unwrap() >= 2 * frame);
            assert_eq!(d["dispatches"], 1, "pass {i}");
        }
    }
    assert_eq!(m["passes"][0]["kernels"], "unfused");
    assert_eq!(m["passes"][1]["kernels"], "fused");
    // A device binding 128 MiB deforms a 201 MB frame in two bands.
    let mut small = args.to_vec();
    small.extend(["--binding-limit", "134217728"]);
    let m = model(&small);
    for (i, p) in m["passes"].as_array().unwrap().iter().enumerate().skip(1) {
        assert_eq!(stage(p, "deform").unwrap()["dispatches"], 2, "pass {i}");
    }
    // 64² windows do not fit 32 KiB of workgroup memory.
    small.extend(["--workgroup-storage", "32768"]);
    assert_eq!(model(&small)["passes"][1]["kernels"], "unfused");
}

#[test]
fn bad_bandwidth_is_a_clear_error() {
    let out = tecpiv(&[
        "plan",
        "--size",
        "1024",
        "--window",
        "32",
        "--bandwidth",
        "0",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--bandwidth"), "{err}");
}
