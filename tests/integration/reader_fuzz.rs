//! Every reader against thousands of seeded mutations of real files: truncations, bit flips
//! and huge values written over header fields, in TIFF, PNG, JPEG, DNG (lossless JPEG and
//! uncompressed), NetCDF, project and calibration TOML. No mutation may panic or abort, any
//! failure must be an error naming the file, and no single allocation may exceed
//! [`ALLOCATION_BOUND`], the decoders' own limit on a decoded buffer (2 GiB) plus slack.
//!
//! The allocation is watched by a global allocator that records the largest request made on
//! each thread while a case runs (and on any thread over the whole run).

use crate::board_common;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use tecpiv::calibration::homography::Homography;

/// Largest single allocation a reader may make on mutated input.
const ALLOCATION_BOUND: usize = (2 << 30) + (64 << 20);

struct Watching;

static LARGEST_ANYWHERE: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static LARGEST_HERE: Cell<usize> = const { Cell::new(0) };
}

fn note(size: usize) {
    LARGEST_ANYWHERE.fetch_max(size, Ordering::Relaxed);
    let _ = LARGEST_HERE.try_with(|c| {
        if size > c.get() {
            c.set(size)
        }
    });
}

// SAFETY: every call forwards to the system allocator unchanged; only sizes are recorded.
unsafe impl GlobalAlloc for Watching {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static WATCHING: Watching = Watching;

/// xorshift64*, independent of the crate's generators.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Values written over header fields: the extremes a corrupt or hostile file carries.
const HUGE: [u32; 6] = [
    0xffff_ffff,
    0x7fff_ffff,
    0x8000_0000,
    0x0001_0000,
    0xffff,
    0,
];

/// A mutated copy of a file and what was done to it.
type Mutant = (Vec<u8>, String);

/// One mutation of `bytes`; `header` is the length of the region that holds sizes and offsets.
fn mutate(bytes: &[u8], header: usize, rng: &mut Rng) -> Mutant {
    let mut out = bytes.to_vec();
    let n = out.len();
    let at = |rng: &mut Rng| {
        if rng.below(2) == 0 {
            rng.below(header.min(n))
        } else {
            rng.below(n)
        }
    };
    match rng.below(4) {
        0 => {
            let len = rng.below(n);
            out.truncate(len);
            (out, format!("truncated to {len} bytes"))
        }
        1 => {
            let flips = 1 + rng.below(8);
            for _ in 0..flips {
                let i = at(rng);
                out[i] ^= 1 << rng.below(8);
            }
            (out, format!("{flips} bit flips"))
        }
        2 => {
            let (i, v) = (
                at(rng).min(n.saturating_sub(4)),
                HUGE[rng.below(HUGE.len())],
            );
            let big_endian = rng.below(2) == 0;
            let b = if big_endian {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            };
            out[i..i + 4.min(n - i)].copy_from_slice(&b[..4.min(n - i)]);
            (out, format!("{v:#x} written at byte {i}"))
        }
        _ => {
            // A run of bytes duplicated or removed: offsets past it point elsewhere.
            let i = at(rng);
            let len = 1 + rng.below(64).min(n - i - 1);
            if rng.below(2) == 0 {
                out.drain(i..i + len);
                (out, format!("{len} bytes removed at {i}"))
            } else {
                let copy = out[i..i + len].to_vec();
                out.splice(i..i, copy);
                (out, format!("{len} bytes repeated at {i}"))
            }
        }
    }
}

/// Text mutations for TOML: numbers made extreme, lines lost or repeated, plus byte damage.
fn mutate_text(text: &str, rng: &mut Rng) -> Mutant {
    let lines: Vec<&str> = text.lines().collect();
    let k = rng.below(lines.len());
    let mut edited: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    match rng.below(4) {
        0 => {
            const EXTREME: [&str; 7] = [
                "1e308",
                "-1",
                "0",
                "18446744073709551616",
                "nan",
                "inf",
                "4294967296",
            ];
            let Some(pos) = edited[k].find(|c: char| c.is_ascii_digit()) else {
                return mutate(text.as_bytes(), text.len(), rng);
            };
            let end = edited[k][pos..]
                .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
                .map_or(edited[k].len(), |e| pos + e);
            let v = EXTREME[rng.below(EXTREME.len())];
            edited[k].replace_range(pos..end, v);
            (
                edited.join("\n").into_bytes(),
                format!("line {}: a number made {v}", k + 1),
            )
        }
        1 => {
            edited.remove(k);
            (
                edited.join("\n").into_bytes(),
                format!("line {} removed", k + 1),
            )
        }
        2 => {
            let line = edited[k].clone();
            edited.insert(k, line);
            (
                edited.join("\n").into_bytes(),
                format!("line {} repeated", k + 1),
            )
        }
        _ => mutate(text.as_bytes(), text.len(), rng),
    }
}

/// Runs `read` on each mutation of `original`: no panic, no allocation beyond the bound, and
/// every error names the file. Returns how many mutations were read without error.
fn fuzz(
    name: &str,
    original: &[u8],
    cases: usize,
    seed: u64,
    dir: &Path,
    mutation: &dyn Fn(&[u8], &mut Rng) -> Mutant,
    read: &(dyn Fn(&Path) -> tecpiv::Result<()> + Sync),
) -> usize {
    let mut rng = Rng(seed | 1);
    let path = dir.join(name);
    let mut accepted = 0;
    for case in 0..cases {
        let (bytes, what) = mutation(original, &mut rng);
        std::fs::write(&path, &bytes).unwrap();
        LARGEST_HERE.with(|c| c.set(0));
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| read(&path)));
        let largest = LARGEST_HERE.with(|c| c.get());
        let label = format!("{name} case {case} ({what})");
        assert!(
            largest <= ALLOCATION_BOUND,
            "{label}: an allocation of {largest} bytes"
        );
        match outcome {
            Err(_) => panic!("{label}: the reader panicked"),
            Ok(Ok(())) => accepted += 1,
            Ok(Err(e)) => {
                let message = e.to_string();
                assert!(
                    message.contains(name),
                    "{label}: the error does not name the file: {message}"
                );
            }
        }
    }
    accepted
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn read_image(path: &Path) -> tecpiv::Result<()> {
    tecpiv::image_io::read_image(path).map(drop)
}

fn binary(header: usize) -> impl Fn(&[u8], &mut Rng) -> Mutant {
    move |bytes, rng| mutate(bytes, header, rng)
}

fn textual(bytes: &[u8], rng: &mut Rng) -> Mutant {
    mutate_text(std::str::from_utf8(bytes).unwrap(), rng)
}

/// The image readers on mutated TIFF, PNG, JPEG and DNG files.
#[test]
fn image_readers_survive_mutated_files() {
    let dir = tempfile::tempdir().unwrap();
    let started = std::time::Instant::now();
    let tiff = std::fs::read(data("B001_1.tif")).unwrap();
    // A PNG of the real frame, as tecpiv writes it (the test data holds no PNG).
    let png_path = dir.path().join("source.png");
    let frame = tecpiv::image_io::read_image(&data("B001_1.tif")).unwrap();
    tecpiv::image_io::write_image(&png_path, &frame, tecpiv::image_io::BitDepth::U8).unwrap();
    let png = std::fs::read(&png_path).unwrap();
    let jpeg = std::fs::read(data("Fuerteventura_000000.jpeg")).unwrap();
    let lj92 = std::fs::read(data("karman_rggb12_lj92.dng")).unwrap();
    let plain = std::fs::read(data("karman_rggb12_uncompressed.dng")).unwrap();
    let mut counts = Vec::new();
    for (name, bytes, header, cases) in [
        ("m.tif", &tiff, 512, 1500),
        ("m.png", &png, 128, 1500),
        ("m.jpeg", &jpeg, 1024, 600),
        ("m_lj92.dng", &lj92, 4096, 250),
        ("m_plain.dng", &plain, 4096, 250),
    ] {
        let ok = fuzz(
            name,
            bytes,
            cases,
            cases as u64 * 7919,
            dir.path(),
            &binary(header),
            &read_image,
        );
        counts.push(format!("{name}: {ok} of {cases} read"));
    }
    println!(
        "{} in {:.1} s",
        counts.join(", "),
        started.elapsed().as_secs_f64()
    );
    println!(
        "largest allocation in the whole process: {} MiB",
        LARGEST_ANYWHERE.load(Ordering::Relaxed) >> 20
    );
}

/// The NetCDF reader on mutated fields written from the real pair.
#[test]
fn netcdf_reader_survives_mutated_files() {
    use tecpiv::correlate::{cpu::CpuEngine, CorrelationSettings, Engine};
    use tecpiv::grid::{Grid, GridSpec};
    let dir = tempfile::tempdir().unwrap();
    let a = tecpiv::image_io::read_image(&data("B001_1.tif")).unwrap();
    let b = tecpiv::image_io::read_image(&data("B001_2.tif")).unwrap();
    let grid = Grid::new(&GridSpec::square(64, 32), a.width, a.height).unwrap();
    let field = CpuEngine::with_threads(1)
        .correlate(&a, &b, &grid, &CorrelationSettings::default())
        .unwrap();
    let source = dir.path().join("source.nc");
    tecpiv::output::write_field(&source, &field).unwrap();
    let bytes = std::fs::read(&source).unwrap();
    let read = |p: &Path| tecpiv::output::read_series(p).map(drop);
    let ok = fuzz("m.nc", &bytes, 2000, 31, dir.path(), &binary(2048), &read);
    println!("m.nc: {ok} of 2000 read");
}

/// The project and calibration readers on mutated TOML.
#[test]
fn toml_readers_survive_mutated_files() {
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    for k in 0..3 {
        std::fs::copy(data("B001_1.tif"), frames.join(format!("f{k}.tif"))).unwrap();
    }
    let template = include_str!("../../src/project/template.toml");
    let read = |p: &Path| tecpiv::project::Project::load(p).map(drop);
    let ok = fuzz(
        "m_project.toml",
        template.as_bytes(),
        1500,
        17,
        dir.path(),
        &textual,
        &read,
    );
    println!("project: {ok} of 1500 read");

    let view = Homography([1.2, 0.1, 60.0, 0.05, -1.2, 250.0, 2e-4, -1e-4, 1.0]);
    let cal_path = dir.path().join("source_cal.toml");
    board_common::board_calibration(&cal_path, &view, 420, 310);
    let text = std::fs::read(&cal_path).unwrap();
    let read = |p: &Path| tecpiv::calibration::load(p).map(drop);
    let ok = fuzz("m_cal.toml", &text, 1500, 23, dir.path(), &textual, &read);
    println!("calibration: {ok} of 1500 read");
}
