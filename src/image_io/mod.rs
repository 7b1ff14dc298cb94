//! Reading images into grey [`Image`] planes and writing them back.
//!
//! - Formats are recognised from the file's first bytes, not its extension: TIFF (8/16/32-bit
//!   integer, 16/32/64-bit float; grey, grey + alpha, RGB, RGBA; strips or tiles; none, LZW,
//!   Deflate, PackBits, JPEG compression), PNG, JPEG, BMP and PGM/PPM/PBM/PAM; a DNG gives its
//!   linear 2×2 super-pixel grey (0–65535 from black to white level, see [`raw`]).
//! - Values keep the file's native scale (0–255, 0–65535, floats as stored). Colour becomes grey
//!   with the Rec. 709 weights of [`luma`] unless a [`Grey`] mode says otherwise (mean, one
//!   channel); a colour JPEG gives its own luma plane by default; a DNG keeps its own raw grey.
//!   Alpha is ignored.
//! - A missing, empty, corrupt, truncated or unsupported file gives an [`Error`] naming the file
//!   and the reason; a decoder that panics on garbage is caught and reported the same way.
//! - [`write_image`] writes 8- or 16-bit grey TIFF or PNG atomically (see [`atomic`]).

pub mod atomic;
pub mod format;
pub mod luma;
mod pnm;
mod raster;
pub mod raw;
mod tiff_read;
mod write;

pub use luma::Grey;
pub use write::{write_image, write_image_described, write_tiff_f32, BitDepth};

use crate::error::{Error, Result};
use crate::image::Image;
use format::{detect, Detected, Format};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

/// Reads an image file into a grey plane in its native scale, colour by [`Grey::Luma`].
pub fn read_image(path: &Path) -> Result<Image> {
    read_image_as(path, Grey::Luma)
}

/// Reads an image file into a grey plane in its native scale, colour by `grey`.
pub fn read_image_as(path: &Path, grey: Grey) -> Result<Image> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    decode_bytes_as(path, &bytes, grey)
}

/// Decodes an image held in memory; `path` names it in errors.
pub fn decode_bytes(path: &Path, bytes: &[u8]) -> Result<Image> {
    decode_bytes_as(path, bytes, Grey::Luma)
}

/// Decodes an image held in memory, colour by `grey`; `path` names it in errors.
pub fn decode_bytes_as(path: &Path, bytes: &[u8], grey: Grey) -> Result<Image> {
    if bytes.is_empty() {
        return Err(Error::bad_image(path, "empty file"));
    }
    let format = match detect(bytes) {
        Detected::Known(f) => f,
        Detected::Unsupported(name) => {
            return Err(Error::Unsupported {
                path: path.into(),
                reason: format!("{name} images are not read by tecpiv"),
            })
        }
        Detected::Unknown => {
            return Err(Error::Unsupported {
                path: path.into(),
                reason: "not a recognised image (expected TIFF, PNG, JPEG, BMP or PGM)".into(),
            })
        }
    };
    let img = guarded(path, || match format {
        Format::Tiff if raw::is_dng(bytes) => {
            raw::decode_dng(path, bytes, raw::GreyMode::Superpixel)
        }
        Format::Tiff => tiff_read::decode(path, bytes, grey),
        other => raster::decode(path, bytes, other, grey),
    })?;
    if img.width == 0 || img.height == 0 {
        return Err(Error::bad_image(path, "image has no pixels"));
    }
    Ok(img)
}

thread_local! {
    /// How many guarded decoders run on this thread (their panics are reported as errors).
    static GUARDED: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// How many guarded decoders run in the process: a decoder that splits its work over rayon
/// panics on a worker thread, and that panic reaches the guard as well.
static GUARDED_ANYWHERE: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Installs, once, a panic hook that stays silent for panics inside [`guarded`] (they become
/// errors naming the file), on its thread or on a rayon worker while it runs, and defers to
/// the previous hook for every other panic.
fn install_quiet_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let here = GUARDED.with(|g| g.get()) > 0;
            let worker = rayon::current_thread_index().is_some()
                && GUARDED_ANYWHERE.load(std::sync::atomic::Ordering::Relaxed) > 0;
            if !(here || worker) {
                previous(info);
            }
        }));
    });
}

/// Runs a decoder, turning a panic inside it (third-party decoders on hostile input) into an
/// error naming the file.
pub(crate) fn guarded<T>(path: &Path, f: impl FnOnce() -> Result<T>) -> Result<T> {
    use std::sync::atomic::Ordering;
    install_quiet_hook();
    GUARDED.with(|g| g.set(g.get() + 1));
    GUARDED_ANYWHERE.fetch_add(1, Ordering::Relaxed);
    let outcome = catch_unwind(AssertUnwindSafe(f));
    GUARDED_ANYWHERE.fetch_sub(1, Ordering::Relaxed);
    GUARDED.with(|g| g.set(g.get() - 1));
    outcome.unwrap_or_else(|panic| {
        let why = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown cause".into());
        Err(Error::bad_image(
            path,
            format!("corrupt image: the decoder failed ({why})"),
        ))
    })
}

/// Reads the two frames of a PIV pair (in parallel) and checks that their sizes agree.
pub fn read_pair(a: &Path, b: &Path) -> Result<(Image, Image)> {
    read_pair_as(a, b, Grey::Luma)
}

/// [`read_pair`] with colour made grey by `grey`.
pub fn read_pair_as(a: &Path, b: &Path, grey: Grey) -> Result<(Image, Image)> {
    let (ia, ib) = rayon::join(|| read_image_as(a, grey), || read_image_as(b, grey));
    let (ia, ib) = (ia?, ib?);
    if (ia.width, ia.height) != (ib.width, ib.height) {
        return Err(Error::Mismatch(format!(
            "frame sizes differ: {} px, {} px",
            ia.named_size(a),
            ib.named_size(b)
        )));
    }
    Ok((ia, ib))
}
