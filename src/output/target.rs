//! Checks on an output name made before any work: a run of a 50-Mpixel multi-pass pair must not
//! be lost because its output cannot be written, and an output must never replace an input.

use crate::error::{Error, Result};
use std::fs::OpenOptions;
use std::path::{Path, PathBuf};

/// `path` can be written and is none of `inputs`: its directory exists and takes new files,
/// it is not a directory itself, and it does not name (or link to) an input file.
pub fn check_target(path: &Path, inputs: &[&Path]) -> Result<()> {
    let refuse = |reason: String| Error::Output {
        path: path.to_path_buf(),
        reason,
    };
    if path.as_os_str().is_empty() {
        return Err(refuse("the output name is empty".into()));
    }
    if path.is_dir() {
        return Err(refuse(
            "is a directory; name a file inside it instead".into(),
        ));
    }
    for input in inputs {
        if same_file(path, input) {
            return Err(refuse(format!(
                "is the input {}; writing it would destroy that input",
                input.display()
            )));
        }
    }
    let dir = directory_of(path);
    if !dir.is_dir() {
        return Err(refuse(format!(
            "directory {} does not exist",
            dir.display()
        )));
    }
    probe_writable(&dir, path)
}

/// The directory a file name lands in (`.` for a bare name).
fn directory_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Both names lead to one existing file (after links and `..`).
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// Creates and removes a hidden file in `dir`: permissions, read-only mounts and full
/// quotas show up now rather than after the computation.
fn probe_writable(dir: &Path, path: &Path) -> Result<()> {
    let probe = dir.join(format!(".tecpiv-probe.{}", std::process::id()));
    match OpenOptions::new().write(true).create_new(true).open(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(()),
        Err(e) => Err(Error::Output {
            path: path.to_path_buf(),
            reason: format!("directory {} does not take new files: {e}", dir.display()),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_missing_directories_directories_and_inputs() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("a.tif");
        std::fs::write(&input, b"x").unwrap();
        let e = check_target(&dir.path().join("nodir/x.nc"), &[]).unwrap_err();
        assert!(e.to_string().contains("does not exist"), "{e}");
        let e = check_target(dir.path(), &[]).unwrap_err();
        assert!(e.to_string().contains("is a directory"), "{e}");
        let e = check_target(&dir.path().join("./a.tif"), &[&input]).unwrap_err();
        assert!(e.to_string().contains("is the input"), "{e}");
        check_target(&dir.path().join("b.csv"), &[&input]).unwrap();
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
