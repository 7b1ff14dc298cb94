//! The frames of a series: an explicit list or a glob, relative to the project file, in
//! natural order (`img_9` before `img_10`) so that unpadded frame numbers still sort in time.

use crate::error::{Error, Result};
use std::cmp::Ordering;
use std::path::{Path, PathBuf};

/// `name` resolved against the project's directory (absolute paths are kept).
pub fn resolve(base: &Path, name: &Path) -> PathBuf {
    if name.is_absolute() {
        name.to_path_buf()
    } else {
        base.join(name)
    }
}

/// Files matching `pattern` (relative to `base`), in natural order of their paths.
pub fn expand_glob(project: &Path, base: &Path, pattern: &str) -> Result<Vec<PathBuf>> {
    // The directory is literal even if it holds glob characters; only the pattern matches.
    let full = if Path::new(pattern).is_absolute() || base.as_os_str().is_empty() {
        pattern.to_string()
    } else {
        let dir = glob::Pattern::escape(&base.to_string_lossy());
        format!("{dir}/{pattern}")
    };
    let bad = |reason: String| {
        Error::Settings(format!(
            "{}: key `images.glob`: {reason}",
            project.display()
        ))
    };
    let paths = glob::glob(&full).map_err(|e| bad(format!("pattern '{pattern}': {e}")))?;
    let mut frames = Vec::new();
    for entry in paths {
        let path = entry.map_err(|e| bad(e.to_string()))?;
        if path.is_file() {
            frames.push(path);
        }
    }
    if frames.is_empty() {
        return Err(bad(format!(
            "pattern '{pattern}' matches no file in {}",
            if base.as_os_str().is_empty() {
                Path::new(".")
            } else {
                base
            }
            .display()
        )));
    }
    frames.sort_by(|a, b| natural_cmp(&a.to_string_lossy(), &b.to_string_lossy()));
    Ok(frames)
}

/// Compares runs of digits by value and everything else character by character.
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (mut a, mut b) = (a, b);
    loop {
        match (a.chars().next(), b.chars().next()) {
            (None, None) => return Ordering::Equal,
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some(x), Some(y)) if x.is_ascii_digit() && y.is_ascii_digit() => {
                let da = a.find(|c: char| !c.is_ascii_digit()).unwrap_or(a.len());
                let db = b.find(|c: char| !c.is_ascii_digit()).unwrap_or(b.len());
                let (na, nb) = (
                    a[..da].trim_start_matches('0'),
                    b[..db].trim_start_matches('0'),
                );
                let ord = na
                    .len()
                    .cmp(&nb.len())
                    .then_with(|| na.cmp(nb))
                    .then_with(|| da.cmp(&db));
                if ord != Ordering::Equal {
                    return ord;
                }
                a = &a[da..];
                b = &b[db..];
            }
            (Some(x), Some(y)) => {
                if x != y {
                    return x.cmp(&y);
                }
                a = &a[x.len_utf8()..];
                b = &b[y.len_utf8()..];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::natural_cmp;
    use std::cmp::Ordering::*;

    #[test]
    fn digits_compare_by_value() {
        assert_eq!(natural_cmp("img_9.tif", "img_10.tif"), Less);
        assert_eq!(natural_cmp("img_010.tif", "img_9.tif"), Greater);
        assert_eq!(natural_cmp("a2b", "a2b"), Equal);
        assert_eq!(natural_cmp("a02", "a2"), Greater);
        assert_eq!(natural_cmp("b1", "a9"), Greater);
        let mut v = vec!["f10", "f2", "f1", "f100", "e5"];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(v, ["e5", "f1", "f2", "f10", "f100"]);
    }
}
