//! OpenPIV windef on the report's own frames: the frames are written to the report's
//! directory, a Python with `openpiv` runs `benches/validate_peers.py` on them, and its vectors
//! come back as points measured against the same analytic fields.

use crate::error::{Error, Result};
use crate::image::Image;
use crate::image_io::{write_image, BitDepth};
use crate::synth::Flow;
use std::path::{Path, PathBuf};
use std::process::Command;

const SCRIPT: &str = include_str!("../../benches/validate_peers.py");
const COMMON: &str = include_str!("../../benches/windef_common.py");

/// A Python with OpenPIV and the directory its inputs go to.
pub struct Peers {
    pub python: PathBuf,
    pub version: String,
    dir: PathBuf,
}

/// A peer's vectors (pixels, y down) and the seconds its correlation took.
pub struct PeerRun {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub u: Vec<f64>,
    pub v: Vec<f64>,
    pub seconds: f64,
    width: usize,
    height: usize,
}

fn run(cmd: &mut Command, what: &str) -> Result<String> {
    let out = cmd
        .output()
        .map_err(|e| Error::Settings(format!("{what}: cannot start: {e}")))?;
    if !out.status.success() {
        return Err(Error::Settings(format!(
            "{what} failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    Ok(String::from_utf8_lossy(&out.stdout).trim().to_string())
}

impl Peers {
    /// Checks that `python` imports OpenPIV and writes the scripts next to the report.
    pub fn new(python: &Path, report: &Path) -> Result<Peers> {
        let version = run(
            Command::new(python).args(["-c", "import openpiv, PIL; print(openpiv.__version__)"]),
            &format!("{} with openpiv and Pillow", python.display()),
        )?;
        let dir = report.join("peers");
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        for (name, text) in [("validate_peers.py", SCRIPT), ("windef_common.py", COMMON)] {
            let path = dir.join(name);
            std::fs::write(&path, text).map_err(|e| Error::io(&path, e))?;
        }
        Ok(Peers {
            python: python.to_path_buf(),
            version,
            dir,
        })
    }

    /// Removes the scripts and scratch files from the report's directory.
    pub fn clean(&self) -> Result<()> {
        std::fs::remove_dir_all(&self.dir).map_err(|e| Error::io(&self.dir, e))
    }

    /// windef with one pass per window of `windows` at `overlap` percent on the pair.
    pub fn windef(
        &self,
        name: &str,
        (a, b): (&Image, &Image),
        windows: &[usize],
        overlap: f64,
    ) -> Result<PeerRun> {
        let (pa, pb, out) = (
            self.dir.join(format!("{name}_a.tif")),
            self.dir.join(format!("{name}_b.tif")),
            self.dir.join(format!("{name}_windef.csv")),
        );
        write_image(&pa, a, BitDepth::U8)?;
        write_image(&pb, b, BitDepth::U8)?;
        let list = windows
            .iter()
            .map(|w| w.to_string())
            .collect::<Vec<_>>()
            .join(",");
        let stdout = run(
            Command::new(&self.python)
                .arg(self.dir.join("validate_peers.py"))
                .args([&pa, &pb])
                .arg(&list)
                .arg(overlap.to_string())
                .arg(&out),
            &format!("OpenPIV windef on {}", pa.display()),
        )?;
        let seconds = stdout
            .lines()
            .last()
            .and_then(|l| l.trim().parse().ok())
            .unwrap_or(f64::NAN);
        let text = std::fs::read_to_string(&out).map_err(|e| Error::io(&out, e))?;
        let mut r = PeerRun {
            x: vec![],
            y: vec![],
            u: vec![],
            v: vec![],
            seconds,
            width: a.width,
            height: a.height,
        };
        for (i, line) in text.lines().enumerate().skip(1) {
            let vals: Vec<f64> = line
                .split(',')
                .map(|c| c.trim().parse().unwrap_or(f64::NAN))
                .collect();
            if vals.len() != 4 {
                return Err(Error::Output {
                    path: out.clone(),
                    reason: format!("line {}: expected x,y,u,v", i + 1),
                });
            }
            r.x.push(vals[0]);
            r.y.push(vals[1]);
            r.u.push(vals[2]);
            r.v.push(vals[3]);
        }
        std::fs::remove_file(&pa)
            .and_then(|_| std::fs::remove_file(&pb))
            .map_err(|e| Error::io(&pa, e))?;
        Ok(r)
    }
}

impl PeerRun {
    /// Indices of the finite vectors at least `margin` px from every edge.
    fn inner(&self, margin: f64) -> impl Iterator<Item = usize> + '_ {
        let (w, h) = (self.width as f64 - 1.0, self.height as f64 - 1.0);
        (0..self.x.len()).filter(move |&k| {
            let (x, y) = (self.x[k], self.y[k]);
            self.u[k].is_finite()
                && self.v[k].is_finite()
                && x >= margin
                && y >= margin
                && x <= w - margin
                && y <= h - margin
        })
    }

    /// RMS error against `flow` at the vectors `margin` px inside, and their count.
    pub fn error(&self, flow: &Flow, margin: f64) -> (f64, usize) {
        let (mut sum, mut n) = (0.0, 0);
        for k in self.inner(margin) {
            let (u, v) = flow.displacement(self.x[k], self.y[k]);
            sum += (self.u[k] - u).powi(2) + (self.v[k] - v).powi(2);
            n += 1;
        }
        ((sum / n.max(1) as f64).sqrt(), n)
    }

    /// The along-strike mean of v per column of vectors `margin` px inside, x increasing.
    pub fn column_profile(&self, margin: f64) -> Vec<(f64, f64)> {
        let mut cols: std::collections::BTreeMap<i64, (f64, usize)> = Default::default();
        for k in self.inner(margin) {
            let e = cols
                .entry((self.x[k] * 1000.0).round() as i64)
                .or_insert((0.0, 0));
            e.0 += self.v[k];
            e.1 += 1;
        }
        cols.into_iter()
            .map(|(x, (s, n))| (x as f64 / 1000.0, s / n as f64))
            .collect()
    }
}
