//! The project folder as the page's only reach: names the page sends are resolved against it,
//! links and `..` included, and refused when they end up outside.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// An existing file `name` (relative to `root`, or absolute) that lies inside `root`.
pub fn existing_inside(root: &Path, name: &str) -> Result<PathBuf> {
    let path = root.join(name);
    let real = std::fs::canonicalize(&path).map_err(|e| Error::io(&path, e))?;
    if !real.starts_with(root) {
        return Err(outside(root, name));
    }
    Ok(real)
}

/// `path` (perhaps not yet written) when it lies inside `root`: its nearest existing ancestor,
/// links resolved, is inside and nothing after it climbs out.
pub fn writable_inside(root: &Path, path: &Path) -> Result<PathBuf> {
    let mut existing = path;
    let mut rest = Vec::new();
    while !existing.exists() {
        rest.push(existing.file_name().map(PathBuf::from));
        existing = existing
            .parent()
            .ok_or_else(|| outside(root, &path.display().to_string()))?;
    }
    let real = std::fs::canonicalize(existing).map_err(|e| Error::io(existing, e))?;
    // A name without a last component (`..`) climbs out of what was checked.
    let climbs = rest.iter().any(Option::is_none);
    if !real.starts_with(root) || climbs {
        return Err(outside(root, &path.display().to_string()));
    }
    Ok(rest
        .into_iter()
        .rev()
        .flatten()
        .fold(real, |p, n| p.join(n)))
}

fn outside(root: &Path, name: &str) -> Error {
    Error::Settings(format!(
        "{name}: outside the project folder {}; the page reads and writes only there",
        root.display()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_outside_the_folder_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let root = std::fs::canonicalize(dir.path()).unwrap().join("project");
        std::fs::create_dir_all(root.join("results")).unwrap();
        std::fs::write(root.join("results/a.png"), b"x").unwrap();
        std::fs::write(dir.path().join("secret.txt"), b"x").unwrap();
        assert_eq!(
            existing_inside(&root, "results/a.png").unwrap(),
            root.join("results/a.png")
        );
        assert!(existing_inside(&root, "results/../results/a.png").is_ok());
        for name in ["../secret.txt", "/etc/passwd", "results/../../secret.txt"] {
            let e = existing_inside(&root, name).unwrap_err().to_string();
            assert!(e.contains("outside the project folder"), "{name}: {e}");
        }
        std::os::unix::fs::symlink(dir.path().join("secret.txt"), root.join("link")).unwrap();
        assert!(existing_inside(&root, "link").is_err());
        assert_eq!(
            writable_inside(&root, &root.join("results/view/b.png")).unwrap(),
            root.join("results/view/b.png")
        );
        assert!(writable_inside(&root, &dir.path().join("elsewhere/b.png")).is_err());
        assert!(writable_inside(&root, &root.join("new/../../b.png")).is_err());
    }
}
