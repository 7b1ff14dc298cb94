//! Where a batch keeps its results, and how a rerun knows which pairs are finished.
//!
//! Per-pair files are `DIR/pairs/pair_AAAAA_BBBBB.EXT` (frame indices from 0). Each is written
//! to a hidden temporary name and renamed when complete (see `image_io::atomic`), so a file
//! under the final name is always complete: a run killed while writing leaves only a
//! temporary, which the next run over the same pairs removes. A CSV is finished only when its
//! JSON sidecar, written after it, is there too.
//!
//! `DIR/batch.toml` records what the results were made from (settings, pairing, format);
//! a rerun with different settings refuses to mix old and new results in one directory.

use crate::error::{Error, Result};
use crate::image_io::atomic::write_atomically;
use crate::output::{sidecar_path, Format};
use crate::project::{Pair, Project};
use std::collections::HashSet;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Name of the series file in the output directory.
pub const SERIES_NAME: &str = "series.nc";

/// The layout of one project's output directory.
#[derive(Clone, Debug)]
pub struct Store {
    pub directory: PathBuf,
    pub format: Format,
}

impl Store {
    pub fn new(project: &Project) -> Store {
        Store {
            directory: project.output.directory.clone(),
            format: project.output.format,
        }
    }

    pub fn pairs_dir(&self) -> PathBuf {
        self.directory.join("pairs")
    }

    /// The deterministic file of `pair`.
    pub fn pair_path(&self, pair: Pair) -> PathBuf {
        self.pairs_dir().join(format!(
            "pair_{:05}_{:05}{}",
            pair.a,
            pair.b,
            self.format.extension()
        ))
    }

    pub fn series_path(&self) -> PathBuf {
        self.directory.join(SERIES_NAME)
    }

    /// True when the result of `pair` is complete on disk.
    pub fn is_finished(&self, pair: Pair) -> bool {
        let path = self.pair_path(pair);
        path.is_file() && (self.format != Format::Csv || sidecar_path(&path).is_file())
    }

    /// Creates the directories and checks (or writes) the record of what the results are
    /// made from.
    pub fn prepare(&self, project: &Project) -> Result<()> {
        let pairs = self.pairs_dir();
        std::fs::create_dir_all(&pairs).map_err(|e| Error::io(&pairs, e))?;
        let record = record(project);
        let path = self.directory.join("batch.toml");
        match std::fs::read_to_string(&path) {
            Ok(old) if old == record => Ok(()),
            Ok(_) => Err(Error::Settings(format!(
                "{}: the results in {} were made with other settings, pairing or format than \
                 {}; remove that directory or set another output.directory",
                path.display(),
                self.directory.display(),
                project.path.display()
            ))),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => write_atomically(&path, |w| {
                w.write_all(record.as_bytes())
                    .map_err(|e| Error::io(&path, e))
            }),
            Err(e) => Err(Error::io(&path, e)),
        }
    }

    /// Removes temporary files left by a killed run for the pairs in `pairs` (a concurrent
    /// run over other pairs keeps its own).
    pub fn remove_stale_temporaries(&self, pairs: &[Pair]) -> Result<usize> {
        let dir = self.pairs_dir();
        let mut owned: HashSet<String> = HashSet::new();
        for &p in pairs {
            let path = self.pair_path(p);
            owned.insert(file_name(&path));
            owned.insert(file_name(&sidecar_path(&path)));
        }
        let mut removed = 0;
        let entries = std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, e))?;
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if target_of_temporary(&name).is_some_and(|t| owned.contains(t))
                && std::fs::remove_file(entry.path()).is_ok()
            {
                removed += 1;
            }
        }
        Ok(removed)
    }
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// `.NAME.PID.N.tmp` (the atomic writer's temporary) → `NAME`.
fn target_of_temporary(name: &str) -> Option<&str> {
    let inner = name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let mut parts = inner.rsplitn(3, '.');
    let (n, pid, target) = (parts.next()?, parts.next()?, parts.next()?);
    let numeric = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    (numeric(n) && numeric(pid)).then_some(target)
}

/// What a pair's result depends on besides its frames, as text. Frames are left out so that
/// a series still being recorded can grow between runs.
fn record(project: &Project) -> String {
    // Only with a mask, so that the record of an unmasked project stays as it was.
    let mask = project
        .mask
        .as_ref()
        .map(|m| format!("mask = {:?}\n", format!("{m:?}")))
        .unwrap_or_default();
    format!(
        "# What the results in this directory were made from; `tecpiv run` refuses to add\n\
         # results made otherwise.\n\
         pairing = {:?}\n\
         dt = {:?}\n\
         format = {:?}\n\
         {mask}\
         [settings]\n{}",
        format!("{:?}", project.pairing),
        project.dt.map(|d| d.to_string()).unwrap_or_default(),
        format!("{:?}", project.output.format),
        toml::to_string(&project.settings).unwrap_or_default()
    )
}

#[cfg(test)]
mod tests {
    use super::target_of_temporary;

    #[test]
    fn temporaries_name_their_target() {
        assert_eq!(
            target_of_temporary(".pair_00001_00002.nc.4242.7.tmp"),
            Some("pair_00001_00002.nc")
        );
        assert_eq!(
            target_of_temporary(".pair_00001_00002.csv.json.1.0.tmp"),
            Some("pair_00001_00002.csv.json")
        );
        assert_eq!(target_of_temporary("pair_00001_00002.nc"), None);
        assert_eq!(target_of_temporary(".pair.nc.x.0.tmp"), None);
    }
}
