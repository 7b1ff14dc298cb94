//! `docs/slurm/tecpiv-array.sh` on a real Slurm: the array of shards and the cumulate job that
//! waits for them make the same per-pair files and series as one plain `tecpiv run`.
//!
//! Needs a cluster that accepts jobs from this machine (`tools/ci/slurm-single-node.sh` starts a
//! one-node one, as `.ci/run` does). Without `sbatch` the test says so and returns; with
//! `TECPIV_REQUIRE_SLURM=1` (set by `.ci/run`) a missing or silent cluster fails it.

use crate::bin::succeed;
use crate::fixtures;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};
use tecpiv::synth::Flow;

fn required() -> bool {
    std::env::var("TECPIV_REQUIRE_SLURM").is_ok_and(|v| v == "1")
}

fn cluster_answers() -> bool {
    Command::new("sinfo")
        .arg("-h")
        .output()
        .is_ok_and(|o| o.status.success())
}

fn write_project(dir: &Path, out: &str) -> std::path::PathBuf {
    let path = dir.join(format!("{out}.toml"));
    let text = format!(
        "dt = 1.5\n[images]\nglob = \"frames/*.tif\"\n[piv]\nwindow = 32\nstep = 16\n\
         [[filters]]\nfilter = \"normalised_median\"\n[replacement]\nmethod = \"laplacian\"\n\
         [output]\ndirectory = \"{out}\"\nseries = true\ncumulative = true\n"
    );
    std::fs::write(&path, text).unwrap();
    path
}

/// Waits until none of `jobs` is queued or running; false on time-out.
fn wait_for(jobs: &[String], limit: Duration) -> bool {
    let start = Instant::now();
    while start.elapsed() < limit {
        let out = Command::new("squeue")
            .args(["-h", "-o", "%i", "-j", &jobs.join(",")])
            .output()
            .unwrap();
        if out.status.success() && String::from_utf8_lossy(&out.stdout).trim().is_empty() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    false
}

#[test]
fn slurm_array_equals_a_plain_run() {
    if !cluster_answers() {
        assert!(
            !required(),
            "TECPIV_REQUIRE_SLURM=1 but `sinfo` finds no Slurm cluster"
        );
        eprintln!(
            "slurm_array_equals_a_plain_run: no Slurm cluster (sinfo), not run; set \
             TECPIV_REQUIRE_SLURM=1 to make this a failure"
        );
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let flow = Flow::Uniform { u: 0.75, v: -1.25 };
    fixtures::write_frames(dir.path(), (128, 128), &flow, 11, 7, |i| {
        format!("f{i:03}.tif")
    });
    let plain = write_project(dir.path(), "plain");
    let arrayed = write_project(dir.path(), "arrayed");
    let bin = env!("CARGO_BIN_EXE_tecpiv");

    succeed(
        Command::new(bin)
            .args(["run", "--backend", "cpu", "--threads", "1", "-q"])
            .arg(&plain),
    );

    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/slurm/tecpiv-array.sh");
    // The script's resource defaults suit a workstation node; a test node has fewer cores.
    let out = Command::new("bash")
        .arg(&script)
        .arg("submit")
        .arg(&arrayed)
        .args(["3", "--cpus-per-task=1", "--mem=1G"])
        .args(["--time=10"])
        .current_dir(dir.path())
        .env("TECPIV", bin)
        .env("TECPIV_BACKEND", "cpu")
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "submit failed: {said}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // "array job N (3 shards of …), cumulate job M"
    let jobs: Vec<String> = said
        .split("job ")
        .skip(1)
        .map(|t| {
            t.chars()
                .take_while(char::is_ascii_digit)
                .collect::<String>()
        })
        .filter(|id| !id.is_empty())
        .collect();
    assert_eq!(jobs.len(), 2, "two job ids in {said:?}");
    if !wait_for(&jobs, Duration::from_secs(300)) {
        let queue = Command::new("squeue").output().unwrap();
        let _ = Command::new("scancel").args(&jobs).status();
        panic!(
            "jobs {jobs:?} still queued after 300 s:\n{}",
            String::from_utf8_lossy(&queue.stdout)
        );
    }

    let logs: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "log"))
        .collect();
    // Three shard logs and the cumulate job's.
    assert_eq!(logs.len(), 4, "{logs:?}");
    let logs_text: String = logs
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    for k in 1..=3 {
        assert!(
            logs_text.contains(&format!("tecpiv shard {k}/3")),
            "{logs_text}"
        );
    }

    let names: Vec<String> = crate::batch::files(&dir.path().join("plain"))
        .into_keys()
        .collect();
    assert!(names.iter().any(|n| n == "series.nc"), "{names:?}");
    assert_eq!(
        names
            .iter()
            .filter(|n| n.starts_with("pairs/pair_"))
            .count(),
        6
    );
    crate::batch::assert_same_files(&dir.path().join("plain"), &dir.path().join("arrayed"));
}
