//! Peer codes on the report's own frames: the frames are written to the report's directory, a
//! Python with `openpiv` (and, where it imports, `fluidimage`) runs `benches/validate_peers.py`
//! on them for each code, and the vectors come back as points measured against the same
//! analytic fields.

use crate::error::{Error, Result};
use crate::image::Image;
use crate::image_io::{write_image, BitDepth};
use crate::synth::Flow;
use std::path::{Path, PathBuf};
use std::process::Command;

const SCRIPT: &str = include_str!("../../benches/validate_peers.py");
const COMMON: &str = include_str!("../../benches/windef_common.py");

/// A peer code the report runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Code {
    /// OpenPIV's multi-pass with image deformation (`openpiv.windef`).
    Windef,
    /// fluidimage's multi-pass with window offset (`fluidimage.works.piv.WorkPIV`).
    Fluidimage,
}

impl Code {
    /// The code's name in `validate_peers.py`.
    fn arg(self) -> &'static str {
        match self {
            Code::Windef => "windef",
            Code::Fluidimage => "fluidimage",
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Code::Windef => "OpenPIV windef",
            Code::Fluidimage => "fluidimage",
        }
    }

    /// Prints the package's version.
    fn probe(self) -> &'static str {
        match self {
            Code::Windef => "import openpiv, PIL; print(openpiv.__version__)",
            Code::Fluidimage => {
                "import fluidimage, fluidimage.works.piv; print(fluidimage.__version__)"
            }
        }
    }
}

/// A Python with OpenPIV (and perhaps fluidimage) and the directory its inputs go to.
pub struct Peers {
    pub python: PathBuf,
    /// The codes that import, with their versions, in the tables' order.
    pub codes: Vec<(Code, String)>,
    /// The codes that do not import, with the error the import gave.
    pub missing: Vec<(Code, String)>,
    dir: PathBuf,
}

/// A peer's vectors (pixels, y down) and the seconds its correlation took.
pub struct PeerRun {
    /// The code and its version, as the tables name it.
    pub label: String,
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
    /// Checks that `python` imports OpenPIV (required) and fluidimage (run where it imports)
    /// and writes the scripts next to the report.
    pub fn new(python: &Path, report: &Path) -> Result<Peers> {
        let mut peers = Peers {
            python: python.to_path_buf(),
            codes: Vec::new(),
            missing: Vec::new(),
            dir: report.join("peers"),
        };
        for code in [Code::Windef, Code::Fluidimage] {
            let what = format!("{} importing {}", python.display(), code.name());
            match run(Command::new(python).args(["-c", code.probe()]), &what) {
                Ok(version) => peers.codes.push((code, version)),
                Err(e) if code == Code::Windef => return Err(e),
                Err(e) => {
                    let reason = e.to_string();
                    let last = reason.lines().last().unwrap_or(&reason).trim().to_string();
                    peers.missing.push((code, last));
                }
            }
        }
        let dir = &peers.dir;
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        for (name, text) in [("validate_peers.py", SCRIPT), ("windef_common.py", COMMON)] {
            let path = dir.join(name);
            std::fs::write(&path, text).map_err(|e| Error::io(&path, e))?;
        }
        Ok(peers)
    }

    /// The codes run and their versions, and those not run with why, as the header says it.
    pub fn describe(&self) -> String {
        let mut parts: Vec<String> = self
            .codes
            .iter()
            .map(|(c, v)| format!("{} {v}", c.name()))
            .collect();
        parts.extend(
            self.missing
                .iter()
                .map(|(c, why)| format!("{} not run (`{why}`)", c.name())),
        );
        format!("{} through `{}`", parts.join("; "), self.python.display())
    }

    /// Removes the scripts and scratch files from the report's directory.
    pub fn clean(&self) -> Result<()> {
        std::fs::remove_dir_all(&self.dir).map_err(|e| Error::io(&self.dir, e))
    }

    /// Every code on the pair, with one pass per window of `windows` at `overlap` percent.
    pub fn run(
        &self,
        name: &str,
        (a, b): (&Image, &Image),
        windows: &[usize],
        overlap: f64,
    ) -> Result<Vec<PeerRun>> {
        let (pa, pb) = (
            self.dir.join(format!("{name}_a.tif")),
            self.dir.join(format!("{name}_b.tif")),
        );
        write_image(&pa, a, BitDepth::U8)?;
        write_image(&pb, b, BitDepth::U8)?;
        let list = windows
            .iter()
            .map(|w| w.to_string())
            .collect::<Vec<_>>()
            .join(",");
        let mut runs = Vec::new();
        for (code, version) in &self.codes {
            let out = self.dir.join(format!("{name}_{}.csv", code.arg()));
            let stdout = run(
                Command::new(&self.python)
                    .arg(self.dir.join("validate_peers.py"))
                    .arg(code.arg())
                    .args([&pa, &pb])
                    .arg(&list)
                    .arg(overlap.to_string())
                    .arg(&out),
                &format!("{} on {}", code.name(), pa.display()),
            )?;
            let seconds = stdout
                .lines()
                .last()
                .and_then(|l| l.trim().parse().ok())
                .unwrap_or(f64::NAN);
            let mut r = PeerRun::read(&out, a.width, a.height)?;
            r.label = format!("{} {version}", code.name());
            r.seconds = seconds;
            runs.push(r);
        }
        std::fs::remove_file(&pa)
            .and_then(|_| std::fs::remove_file(&pb))
            .map_err(|e| Error::io(&pa, e))?;
        Ok(runs)
    }
}

impl PeerRun {
    /// The vectors of `validate_peers.py`'s CSV (x, y, u, v; NaN where the code has none).
    fn read(path: &Path, width: usize, height: usize) -> Result<PeerRun> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let mut r = PeerRun {
            label: String::new(),
            x: vec![],
            y: vec![],
            u: vec![],
            v: vec![],
            seconds: f64::NAN,
            width,
            height,
        };
        for (i, line) in text.lines().enumerate().skip(1) {
            let bad = || Error::BadData {
                path: path.to_path_buf(),
                reason: format!("line {}: expected x,y,u,v numbers, found `{line}`", i + 1),
            };
            let vals = line
                .split(',')
                .map(|c| c.trim().parse::<f64>())
                .collect::<std::result::Result<Vec<f64>, _>>()
                .map_err(|_| bad())?;
            if vals.len() != 4 {
                return Err(bad());
            }
            r.x.push(vals[0]);
            r.y.push(vals[1]);
            r.u.push(vals[2]);
            r.v.push(vals[3]);
        }
        Ok(r)
    }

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peer_vectors_are_read_and_measured_and_the_peers_described() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.csv");
        std::fs::write(
            &path,
            "x,y,u,v\n100,100,1.5,-0.25\n200,100,1.0,-0.5\n150,150,nan,nan\n5,100,9,9\n",
        )
        .unwrap();
        let r = PeerRun::read(&path, 300, 300).unwrap();
        assert_eq!(r.x.len(), 4);
        let flow = Flow::Uniform { u: 1.5, v: -0.5 };
        // The NaN vector and the one 5 px from the edge are left out.
        let (rms, n) = r.error(&flow, 64.0);
        assert_eq!(n, 2);
        assert!((rms - (0.25f64.powi(2) / 2.0 + 0.5f64.powi(2) / 2.0).sqrt()).abs() < 1e-12);
        assert_eq!(r.column_profile(64.0), [(100.0, -0.25), (200.0, -0.5)]);
        let peers = Peers {
            python: "py".into(),
            codes: vec![(Code::Windef, "0.27.1".into())],
            missing: vec![(Code::Fluidimage, "No module named 'fluidimage'".into())],
            dir: dir.path().into(),
        };
        assert_eq!(
            peers.describe(),
            "OpenPIV windef 0.27.1; fluidimage not run (`No module named 'fluidimage'`) through `py`"
        );
        for (text, found) in [
            ("x,y,u,v\n1,2,3\n", "`1,2,3`"),
            ("x,y,u,v\n1,2,3,oops\n", "`1,2,3,oops`"),
        ] {
            std::fs::write(&path, text).unwrap();
            let e = PeerRun::read(&path, 300, 300).err().unwrap().to_string();
            assert!(
                e.contains("unreadable data: line 2: expected x,y,u,v"),
                "{e}"
            );
            assert!(e.contains(found) && e.contains("p.csv"), "{e}");
        }
    }
}
