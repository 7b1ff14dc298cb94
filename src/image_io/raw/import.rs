//! Import of raw frames: DNG → linear 16-bit grey TIFF plus a JSON sidecar, one file at a time
//! so that a batch can run them in parallel and carry on past a bad one.

use super::grey::{to_grey, GreyMode};
use super::meta::{self, OutputInfo, RawMeta};
use super::{decode_raw_checked, require_dng};
use crate::error::{Error, Result};
use crate::image_io::atomic::write_atomically;
use crate::image_io::{write_image_described, BitDepth};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Settings of an import.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ImportOptions {
    pub mode: GreyMode,
    /// Replace outputs that already exist (otherwise they are left alone and reported).
    pub overwrite: bool,
}

/// The result of importing one file.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// The TIFF and its sidecar were written.
    Written {
        image: PathBuf,
        sidecar: PathBuf,
        meta: Box<RawMeta>,
    },
    /// The TIFF already existed and `overwrite` was off.
    Skipped { image: PathBuf },
}

/// The output TIFF and sidecar for an input: `DIR/<stem>.tif` and `DIR/<stem>.json`.
pub fn output_paths(input: &Path, out_dir: &Path) -> (PathBuf, PathBuf) {
    let stem = input
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "frame".into());
    (
        out_dir.join(format!("{stem}.tif")),
        out_dir.join(format!("{stem}.json")),
    )
}

/// Imports one DNG into `out_dir`.
pub fn import_file(input: &Path, out_dir: &Path, opts: &ImportOptions) -> Result<Outcome> {
    let (image_path, sidecar) = output_paths(input, out_dir);
    if !opts.overwrite && image_path.exists() {
        return Ok(Outcome::Skipped { image: image_path });
    }
    let bytes = std::fs::read(input).map_err(|e| Error::io(input, e))?;
    require_dng(input, &bytes)?;
    let raw = decode_raw_checked(input, &bytes)?;
    let grey = crate::image_io::guarded(input, || to_grey(input, &raw, opts.mode))?;
    let mut meta = crate::image_io::guarded(input, || meta::collect(input, &bytes, &raw))?;
    drop(raw);
    meta.output = Some(OutputInfo {
        file: image_path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        width: grey.width,
        height: grey.height,
        mode: opts.mode,
        bit_depth: 16,
        scale: "linear: 0 = black level, 65535 = white level; no gamma, no stretch".into(),
    });
    let json = serde_json::to_string_pretty(&meta).map_err(|e| Error::Output {
        path: sidecar.clone(),
        reason: e.to_string(),
    })?;
    write_image_described(&image_path, &grey, BitDepth::U16, Some(&ascii_json(&json)))?;
    write_atomically(&sidecar, |w| {
        w.write_all(json.as_bytes())
            .and_then(|_| w.write_all(b"\n"))
            .map_err(|e| Error::io(&sidecar, e))
    })?;
    Ok(Outcome::Written {
        image: image_path,
        sidecar,
        meta: Box::new(meta),
    })
}

/// Imports many files in parallel (in the current rayon pool). Every file gets its own result,
/// in input order: a bad file is an error in its slot and the others complete. Inputs that
/// would write the same output name (same stem in different folders) are refused after the
/// first. `on_done` is called as each file finishes (for progress reports).
pub fn import_batch<F>(
    inputs: &[PathBuf],
    out_dir: &Path,
    opts: &ImportOptions,
    on_done: F,
) -> Vec<Result<Outcome>>
where
    F: Fn(&Path, &Result<Outcome>) + Sync,
{
    use rayon::prelude::*;
    let mut first_user: std::collections::HashMap<PathBuf, &Path> = Default::default();
    let clash: Vec<Option<PathBuf>> = inputs
        .iter()
        .map(|input| {
            let (image, _) = output_paths(input, out_dir);
            match first_user.get(&image) {
                Some(first) => Some(first.to_path_buf()),
                None => {
                    first_user.insert(image, input);
                    None
                }
            }
        })
        .collect();
    inputs
        .par_iter()
        .zip(clash.par_iter())
        .map(|(input, clash)| {
            let result = match clash {
                Some(first) => Err(Error::Mismatch(format!(
                    "{} would write the same output as {}; import them into different folders",
                    input.display(),
                    first.display()
                ))),
                None => import_file(input, out_dir, opts),
            };
            on_done(input, &result);
            result
        })
        .collect()
}

/// The same JSON with every non-ASCII character escaped (`\uXXXX`), for the ASCII-only TIFF
/// ImageDescription; non-ASCII characters only occur inside JSON strings, where escapes are valid.
fn ascii_json(json: &str) -> String {
    let mut out = String::with_capacity(json.len());
    for c in json.chars() {
        if c.is_ascii() {
            out.push(c);
        } else {
            let mut units = [0u16; 2];
            for u in c.encode_utf16(&mut units) {
                out.push_str(&format!("\\u{u:04x}"));
            }
        }
    }
    out
}

/// Reads a sidecar back (for Δt of a series imported earlier).
pub fn read_sidecar(path: &Path) -> Result<RawMeta> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| Error::BadImage {
        path: path.into(),
        reason: format!("not an import sidecar: {e}"),
    })
}
