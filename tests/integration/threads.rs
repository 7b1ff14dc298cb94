//! `--threads N` holds for every stage of a run: decoding, enhancement, correlation, the
//! deformation and its B-spline prefilter, validation, replacement, smoothing, derivatives and
//! the series. Watched from outside: the process's thread count (Linux `/proc`), sampled while
//! it runs, never exceeds the main thread plus the N workers (rayon's global pool, had any
//! stage fallen back to it, would add one thread per core and keep them to the end).

use crate::fixtures;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::Duration;
use tecpiv::image_io::{write_image, BitDepth};
use tecpiv::synth::{render_pair, Flow, ParticleSettings};

/// Runs `cmd` to the end; its output and the most threads it had at once.
fn run_watching_threads(cmd: &mut Command) -> (Output, usize) {
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let status_file = format!("/proc/{}/status", child.id());
    let mut most = 0;
    while child.try_wait().unwrap().is_none() {
        if let Ok(text) = std::fs::read_to_string(&status_file) {
            if let Some(n) = text
                .lines()
                .find_map(|l| l.strip_prefix("Threads:"))
                .and_then(|n| n.trim().parse::<usize>().ok())
            {
                most = most.max(n);
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    (child.wait_with_output().unwrap(), most)
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tecpiv"))
}

fn assert_success(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

const STAGES: [&str; 13] = [
    "--passes",
    "64,32",
    "--background",
    "31,4",
    "--normalize",
    "--validate",
    "median",
    "--replace",
    "laplacian",
    "--smooth",
    "--derivatives",
    "--backend",
    "cpu",
];

/// Whether /proc shows this process's thread count; if not, says that the test does not run.
fn threads_watchable() -> bool {
    let here = Path::new("/proc/self/status").exists();
    if !here {
        eprintln!("no /proc: the thread count cannot be watched here, not run");
    }
    here
}

#[test]
fn one_thread_means_one_worker_in_every_stage_of_a_pair() {
    if !threads_watchable() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let flow = Flow::rankine((300.0, 260.0), 150.0, 3.5);
    let (a, b) = render_pair(640, 512, &ParticleSettings::default(), &flow, 23);
    let (pa, pb) = (dir.path().join("a.tif"), dir.path().join("b.tif"));
    write_image(&pa, &a, BitDepth::U16).unwrap();
    write_image(&pb, &b, BitDepth::U16).unwrap();
    for threads in [1usize, 2] {
        let out_path = dir.path().join(format!("t{threads}.nc"));
        let (out, most) = run_watching_threads(
            bin()
                .arg("piv")
                .args([&pa, &pb])
                .arg("-o")
                .arg(&out_path)
                .args(["--threads", &threads.to_string()])
                .args(STAGES),
        );
        assert_success(&out);
        assert!(out_path.is_file());
        println!("--threads {threads}: at most {most} threads");
        assert!(
            most <= threads + 1,
            "--threads {threads} ran {most} threads at once (main + {threads} workers allowed)"
        );
    }
}

#[test]
fn one_thread_means_one_worker_in_a_batch_and_its_series() {
    if !threads_watchable() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let flow = Flow::Uniform { u: 1.3, v: -0.7 };
    fixtures::write_frames(dir.path(), (256, 192), &flow, 3, 4, |i| format!("f{i}.tif"));
    let project = dir.path().join("p.toml");
    std::fs::write(
        &project,
        "[images]\nglob = \"frames/*.tif\"\n[piv]\npasses = [64, 32]\n\
         [[filters]]\nfilter = \"normalised_median\"\n[replacement]\nmethod = \"laplacian\"\n\
         [output]\ndirectory = \"out\"\nseries = true\ncumulative = true\n",
    )
    .unwrap();
    let (out, most) = run_watching_threads(
        bin()
            .args(["run", "--threads", "1", "--backend", "cpu", "-q"])
            .arg(&project),
    );
    assert_success(&out);
    assert!(dir.path().join("out/series.nc").is_file());
    println!("batch --threads 1: at most {most} threads");
    // The main thread, the frame reader, and the one worker.
    assert!(
        most <= 3,
        "a batch with --threads 1 ran {most} threads at once"
    );
}
