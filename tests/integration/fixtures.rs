//! Set-ups that tests of several parts share: seeded generators independent of the crate's
//! own, directory listings, and frame series written to disk.

use std::path::{Path, PathBuf};
use tecpiv::image_io::{read_image, write_image, BitDepth};
use tecpiv::synth::{render_series, Flow, ParticleSettings};

/// A 64-bit linear congruential generator (Knuth's MMIX constants).
pub struct Lcg(pub u64);

impl Lcg {
    /// The next state.
    pub fn step(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0
    }

    /// The state's high 31 bits.
    pub fn next_u32(&mut self) -> u32 {
        (self.step() >> 33) as u32
    }

    /// Uniform in [0, 1), from the state's high 53 bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.step() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }

    /// A whole number from `lo` to `hi`, both included.
    pub fn size(&mut self, lo: usize, hi: usize) -> usize {
        lo + ((hi - lo + 1) as f64 * self.next_f64()) as usize
    }
}

/// A xorshift generator of uniform values in [0, 1) started from `state` (not zero).
pub fn xorshift_uniform(mut state: u64) -> impl FnMut() -> f64 {
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The names in `dir`, hidden ones included, sorted.
pub fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The files in `dir` whose extension is `ext`, sorted.
pub fn files_with_extension(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .collect();
    files.sort();
    files
}

/// Writes `bytes` to `path` and reads them as an image: an image or an error naming the file,
/// never a panic.
pub fn read_damaged(path: &Path, bytes: &[u8]) {
    std::fs::write(path, bytes).unwrap();
    if let Err(e) = read_image(path) {
        let name = path.file_name().unwrap().to_string_lossy();
        assert!(e.to_string().contains(&*name), "{e}");
    }
}

/// `n` frames of `flow`, `width × height`, default particles under `seed`, as 8-bit TIFFs
/// `dir/frames/<name(i)>`; their paths.
pub fn write_frames(
    dir: &Path,
    (width, height): (usize, usize),
    flow: &Flow,
    seed: u64,
    n: usize,
    name: impl Fn(usize) -> String,
) -> Vec<PathBuf> {
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    render_series(width, height, &ParticleSettings::default(), flow, seed, n)
        .unwrap()
        .enumerate()
        .map(|(i, img)| {
            let p = frames.join(name(i));
            write_image(&p, &img, BitDepth::U8).unwrap();
            p
        })
        .collect()
}
