//! Raw import: the two DNGs of tests/data decode to the CFA values documented for them
//! (tests/data/SOURCES.md), their grey images equal the values computed from the 8-bit source
//! image they were made from, and a batch with bad files reports those and completes the rest.

use crate::fixtures;
use std::path::{Path, PathBuf};
use std::process::Command;
use tecpiv::image_io::raw::decode::{Layout, Samples};
use tecpiv::image_io::raw::import::{
    import_batch, import_file, read_sidecar, ImportOptions, Outcome,
};
use tecpiv::image_io::raw::meta::series_delta_t;
use tecpiv::image_io::raw::{decode_dng, decode_raw, GreyMode};
use tecpiv::image_io::read_image;

const UNCOMPRESSED: &str = "karman_rggb12_uncompressed.dng";
const LJ92: &str = "karman_rggb12_lj92.dng";
/// SHA-256 of the two files, from `sha256sum`.
const SHA_UNCOMPRESSED: &str = "bae247ba1aa711a8dd3b93a1308fb21ea311ffd208bf8d1b71146d45a69cbd13";
const SHA_LJ92: &str = "4e47e807d8008b4ea6cd4291484501aaed9fd85e1b800b9ca61efc83c60abb41";
const W: usize = 1024;
const H: usize = 764;
/// The files' WhiteLevel (12 bit) and BlackLevel tags.
const WHITE: f64 = 4095.0;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// The 8-bit grey of karman_source.bmp, parsed by hand (8-bit palette, rows stored bottom-up),
/// as `grey[row][col]` with row 0 at the top.
fn source_grey() -> Vec<Vec<u8>> {
    let b = std::fs::read(data("karman_source.bmp")).unwrap();
    let le32 = |o: usize| u32::from_le_bytes(b[o..o + 4].try_into().unwrap()) as usize;
    let (offset, width, height) = (le32(10), le32(18), le32(22));
    let bits = u16::from_le_bytes([b[28], b[29]]);
    assert_eq!((width, height, bits), (1024, 765, 8));
    let palette = &b[54..54 + 256 * 4];
    let stride = width.div_ceil(4) * 4;
    (0..height)
        .map(|row| {
            let stored = height - 1 - row;
            (0..width)
                .map(|col| {
                    let idx = b[offset + stored * stride + col] as usize;
                    let (bl, g, r) = (palette[4 * idx], palette[4 * idx + 1], palette[4 * idx + 2]);
                    assert!(bl == g && g == r, "palette entry {idx} is not grey");
                    g
                })
                .collect()
        })
        .collect()
}

/// SOURCES.md: CFA value = 16·g + 8 at R, (16·g + 8) div 2 at G, (16·g + 8) div 4 at B.
fn documented_cfa(g: u8, row: usize, col: usize) -> u16 {
    let base = 16 * g as u16 + 8;
    match (row % 2, col % 2) {
        (0, 0) => base,
        (1, 1) => base / 4,
        _ => base / 2,
    }
}

/// The documented CFA value at a pixel of the source image.
fn cfa_at(grey: &[Vec<u8>], r: usize, c: usize) -> u16 {
    documented_cfa(grey[r][c], r, c)
}

/// Super-pixel truth: the mean of the four CFA samples of a cell, black 0 and white 4095
/// mapped to 0 and 65535.
fn superpixel_truth(grey: &[Vec<u8>], i: usize, j: usize) -> f64 {
    let mut sum = 0.0;
    for r in 2 * i..2 * i + 2 {
        for c in 2 * j..2 * j + 2 {
            sum += cfa_at(grey, r, c) as f64;
        }
    }
    sum / 4.0 / WHITE * 65535.0
}

#[test]
fn both_dngs_decode_to_the_documented_cfa_values() {
    let grey = source_grey();
    for name in [UNCOMPRESSED, LJ92] {
        let path = data(name);
        let bytes = std::fs::read(&path).unwrap();
        let raw = decode_raw(&path, &bytes).unwrap();
        assert_eq!((raw.width, raw.height, raw.cpp), (W, H, 1), "{name}");
        let Layout::Cfa(p) = &raw.layout else {
            panic!("{name}: not a CFA image")
        };
        assert_eq!(p.name(), "RGGB");
        assert_eq!(raw.white, vec![WHITE as f32]);
        assert_eq!(raw.black, vec![0.0]);
        let Samples::U16(s) = &raw.samples else {
            panic!("{name}: float samples")
        };
        let mut wrong = 0;
        for r in 0..H {
            for c in 0..W {
                if s[r * W + c] != cfa_at(&grey, r, c) {
                    wrong += 1;
                }
            }
        }
        assert_eq!(
            wrong, 0,
            "{name}: {wrong} CFA values differ from SOURCES.md"
        );
    }
}

#[test]
fn superpixel_grey_equals_the_value_from_the_source_image() {
    let grey = source_grey();
    for name in [UNCOMPRESSED, LJ92] {
        // read_image recognises the DNG by its content and gives the super-pixel grey.
        let img = read_image(&data(name)).unwrap();
        assert_eq!((img.width, img.height), (W / 2, H / 2), "{name}");
        let mut worst = 0.0f64;
        for i in 0..H / 2 {
            for j in 0..W / 2 {
                worst = worst.max((img.get(j, i) as f64 - superpixel_truth(&grey, i, j)).abs());
            }
        }
        assert!(worst < 0.01, "{name}: largest difference {worst}");
    }
}

/// Naive bilinear demosaic of the documented CFA values (each missing colour is the mean of
/// the same-coloured samples among the 3×3 neighbours inside the image) and Rec. 709 luminance.
#[test]
fn demosaic_grey_equals_naive_bilinear_of_the_documented_values() {
    let grey = source_grey();
    let colour = |r: usize, c: usize| match (r % 2, c % 2) {
        (0, 0) => 0,
        (1, 1) => 2,
        _ => 1,
    };
    let path = data(LJ92);
    let img = decode_dng(&path, &std::fs::read(&path).unwrap(), GreyMode::Demosaic).unwrap();
    assert_eq!((img.width, img.height), (W, H));
    let mut worst = 0.0f64;
    for r in 0..H {
        for c in 0..W {
            let mut rgb = [0.0f64; 3];
            for (k, value) in rgb.iter_mut().enumerate() {
                if colour(r, c) == k {
                    *value = cfa_at(&grey, r, c) as f64;
                    continue;
                }
                let (mut sum, mut n) = (0.0, 0.0);
                for rr in r.saturating_sub(1)..(r + 2).min(H) {
                    for cc in c.saturating_sub(1)..(c + 2).min(W) {
                        if colour(rr, cc) == k {
                            sum += cfa_at(&grey, rr, cc) as f64;
                            n += 1.0;
                        }
                    }
                }
                *value = sum / n;
            }
            let y = (0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]) / WHITE * 65535.0;
            worst = worst.max((img.get(c, r) as f64 - y).abs());
        }
    }
    assert!(worst < 0.02, "largest difference {worst}");
}

#[test]
fn import_writes_16_bit_tiff_and_sidecar() {
    let grey = source_grey();
    let dir = tempfile::tempdir().unwrap();
    let opts = ImportOptions::default();
    for (name, sha) in [(UNCOMPRESSED, SHA_UNCOMPRESSED), (LJ92, SHA_LJ92)] {
        let Outcome::Written {
            image,
            sidecar,
            meta,
        } = import_file(&data(name), dir.path(), &opts).unwrap()
        else {
            panic!("{name} not written")
        };
        assert_eq!(image.extension().unwrap(), "tif");
        // The TIFF holds the super-pixel grey rounded to 16 bits.
        let back = read_image(&image).unwrap();
        assert_eq!((back.width, back.height), (W / 2, H / 2));
        for i in 0..H / 2 {
            for j in 0..W / 2 {
                let d = (back.get(j, i) as f64 - superpixel_truth(&grey, i, j)).abs();
                assert!(d <= 0.5 + 1e-3, "{name} ({j}, {i}): off by {d}");
            }
        }
        let tiff_bytes = std::fs::read(&image).unwrap();
        let mut dec = tiff::decoder::Decoder::new(std::io::Cursor::new(&tiff_bytes[..])).unwrap();
        assert_eq!(dec.colortype().unwrap(), tiff::ColorType::Gray(16));
        let description = dec
            .get_tag_ascii_string(tiff::tags::Tag::ImageDescription)
            .unwrap();
        assert!(description.contains(sha), "TIFF description lacks the hash");

        let side = read_sidecar(&sidecar).unwrap();
        assert_eq!(side, *meta);
        assert_eq!(side.source_file, name);
        assert_eq!(side.source_sha256, sha);
        assert_eq!(
            side.source_bytes,
            std::fs::metadata(data(name)).unwrap().len()
        );
        assert_eq!(side.camera_make, "pidng-test");
        assert_eq!(side.camera_model, "karman-mosaic");
        assert_eq!(side.raw.pattern, "RGGB");
        assert_eq!(side.raw.white_level, vec![4095.0]);
        let out = side.output.as_ref().unwrap();
        assert_eq!((out.width, out.height, out.bit_depth), (W / 2, H / 2, 16));
        assert_eq!(out.mode, GreyMode::Superpixel);
    }
    // Only the LJ92 file carries a time (its DateTime tag); Δt needs two.
    let u = read_sidecar(&dir.path().join("karman_rggb12_uncompressed.json")).unwrap();
    let l = read_sidecar(&dir.path().join("karman_rggb12_lj92.json")).unwrap();
    assert_eq!(u.capture_time, None);
    assert_eq!(l.capture_time.as_deref(), Some("2026:12:13 23:18:06"));
    assert_eq!(l.capture_time_tag.as_deref(), Some("ModifyDate"));
    assert_eq!(series_delta_t(&[u, l.clone()]), vec![None]);
    let mut later = l.clone();
    later.capture_time_s = l.capture_time_s.map(|t| t + 30.0);
    assert_eq!(series_delta_t(&[l, later]), vec![Some(30.0)]);
}

/// Truncated DNGs (cut at half: one with its IFD first, one with it last), a BMP, a plain TIFF
/// and a missing file: each is reported with its name and reason, the two good files complete,
/// and no output or temporary file is left for the bad ones.
#[test]
fn batch_reports_bad_files_and_completes_the_rest() {
    let tmp = tempfile::tempdir().unwrap();
    let inputs_dir = tmp.path().join("in");
    let out = tmp.path().join("out");
    std::fs::create_dir_all(&inputs_dir).unwrap();
    std::fs::create_dir_all(&out).unwrap();
    let cut = |name: &str, to: &str| {
        let b = std::fs::read(data(name)).unwrap();
        let p = inputs_dir.join(to);
        std::fs::write(&p, &b[..b.len() / 2]).unwrap();
        p
    };
    let inputs = vec![
        data(UNCOMPRESSED),
        cut(UNCOMPRESSED, "cut_uncompressed.dng"),
        data("karman_source.bmp"),
        cut(LJ92, "cut_lj92.dng"),
        data("B001_1.tif"),
        inputs_dir.join("missing.dng"),
        data(LJ92),
    ];
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results = import_batch(&inputs, &out, &ImportOptions::default(), |_, _| {
        done.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    });
    assert_eq!(done.into_inner(), inputs.len());
    let expect_err = |k: usize, words: &[&str]| {
        let e = results[k].as_ref().expect_err("bad file imported");
        let msg = e.to_string();
        let name = inputs[k].file_name().unwrap().to_string_lossy();
        assert!(msg.contains(&*name), "{msg}");
        for w in words {
            assert!(msg.contains(w), "'{w}' missing in: {msg}");
        }
    };
    expect_err(1, &["truncated"]);
    expect_err(2, &["not a DNG", "BMP"]);
    expect_err(3, &["truncated"]);
    expect_err(4, &["not a DNG"]);
    expect_err(5, &[]);
    assert!(matches!(results[0], Ok(Outcome::Written { .. })));
    assert!(matches!(results[6], Ok(Outcome::Written { .. })));
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "karman_rggb12_lj92.json",
            "karman_rggb12_lj92.tif",
            "karman_rggb12_uncompressed.json",
            "karman_rggb12_uncompressed.tif"
        ]
    );
}

#[test]
fn existing_outputs_are_kept_unless_overwrite() {
    let dir = tempfile::tempdir().unwrap();
    let input = data(LJ92);
    let tif = dir.path().join("karman_rggb12_lj92.tif");
    std::fs::write(&tif, b"keep me").unwrap();
    let r = import_file(&input, dir.path(), &ImportOptions::default()).unwrap();
    assert_eq!(r, Outcome::Skipped { image: tif.clone() });
    assert_eq!(std::fs::read(&tif).unwrap(), b"keep me");
    let opts = ImportOptions {
        overwrite: true,
        ..Default::default()
    };
    assert!(matches!(
        import_file(&input, dir.path(), &opts).unwrap(),
        Outcome::Written { .. }
    ));
    assert_eq!(read_image(&tif).unwrap().width, W / 2);
}

/// Two inputs with the same stem would write the same output: the second is refused.
#[test]
fn clashing_output_names_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let other = tmp.path().join("elsewhere");
    std::fs::create_dir_all(&other).unwrap();
    let twin = other.join(LJ92);
    std::fs::copy(data(LJ92), &twin).unwrap();
    let out = tmp.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    let results = import_batch(
        &[data(LJ92), twin],
        &out,
        &ImportOptions::default(),
        |_, _| {},
    );
    assert!(results[0].is_ok());
    let msg = results[1].as_ref().unwrap_err().to_string();
    assert!(msg.contains("same output"), "{msg}");
}

/// The command line: exit 1 when some files fail (the good one is still written), 0 when all
/// succeed or are skipped, 2 without inputs.
#[test]
fn import_command_exit_codes() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("frames");
    let bin = env!("CARGO_BIN_EXE_tecpiv");
    let run =
        |args: &[&std::ffi::OsStr]| Command::new(bin).arg("import").args(args).output().unwrap();
    let good = data(UNCOMPRESSED);
    let bad = data("karman_source.bmp");
    let o = run(&[
        good.as_os_str(),
        bad.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("karman_source.bmp") && stderr.contains("not a DNG"),
        "{stderr}"
    );
    assert!(out.join("karman_rggb12_uncompressed.tif").exists());
    let o = run(&[good.as_os_str(), "-o".as_ref(), out.as_os_str()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains("skipped"), "{stderr}");
    let o = run(&[
        data(LJ92).as_os_str(),
        "--mode".as_ref(),
        "demosaic".as_ref(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(
        read_image(&out.join("karman_rggb12_lj92.tif"))
            .unwrap()
            .width,
        W
    );
    let o = run(&["-o".as_ref(), out.as_os_str()]);
    assert_eq!(o.status.code(), Some(2));
}

/// Cuts and bit flips of both DNGs: every outcome is an image or an error naming the file.
#[test]
fn damaged_dngs_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("damaged.dng");
    let mut state = 0x9E3779B97F4A7C15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for name in [UNCOMPRESSED, LJ92] {
        let src = std::fs::read(data(name)).unwrap();
        for k in 0..24 {
            let mut b = src.clone();
            if k % 2 == 0 {
                b.truncate(next() as usize % b.len());
            } else {
                // Flip bytes near either end, where the header and IFDs are.
                for _ in 0..6 {
                    let off = next() as usize % 2048;
                    let i = if next() % 2 == 0 {
                        off
                    } else {
                        b.len() - 1 - off
                    };
                    b[i] ^= (next() % 255 + 1) as u8;
                }
            }
            fixtures::read_damaged(&p, &b);
        }
    }
}

/// A non-ASCII file name survives in the sidecar, and the TIFF's (ASCII) ImageDescription
/// holds the same JSON with escapes.
#[test]
fn non_ascii_names_are_kept() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("Versuch_ü_01.dng");
    std::fs::copy(data(UNCOMPRESSED), &input).unwrap();
    let Outcome::Written { image, meta, .. } =
        import_file(&input, dir.path(), &ImportOptions::default()).unwrap()
    else {
        panic!("not written")
    };
    assert_eq!(meta.source_file, "Versuch_ü_01.dng");
    let bytes = std::fs::read(&image).unwrap();
    let mut dec = tiff::decoder::Decoder::new(std::io::Cursor::new(&bytes[..])).unwrap();
    let description = dec
        .get_tag_ascii_string(tiff::tags::Tag::ImageDescription)
        .unwrap();
    let parsed: tecpiv::image_io::raw::meta::RawMeta = serde_json::from_str(&description).unwrap();
    assert_eq!(parsed, *meta);
}
