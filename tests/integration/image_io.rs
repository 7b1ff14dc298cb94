//! Image reading and writing: exact pixel values for every TIFF layout the readers claim, round
//! trips, real files checked against independent decoders, and bad files that must give errors
//! naming the file (never a panic).

use crate::fixtures::{self, Lcg};
use std::io::Cursor;
use std::path::{Path, PathBuf};
use tecpiv::error::Error;
use tecpiv::image::Image;
use tecpiv::image_io::{read_image, read_image_as, read_pair, write_image, BitDepth, Grey};
use tiff::encoder::{colortype, Compression, DeflateLevel, TiffEncoder};
use tiff::tags::Tag;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn random_u8(n: usize, seed: u64) -> Vec<u8> {
    let mut g = Lcg(seed);
    (0..n).map(|_| (g.next_u32() & 0xFF) as u8).collect()
}

fn random_u16(n: usize, seed: u64) -> Vec<u16> {
    let mut g = Lcg(seed);
    (0..n).map(|_| (g.next_u32() & 0xFFFF) as u16).collect()
}

fn as_f32<T: Copy + Into<f32>>(v: &[T]) -> Vec<f32> {
    v.iter().map(|&x| x.into()).collect()
}

fn tiff_bytes<C: colortype::ColorType>(
    w: u32,
    h: u32,
    data: &[C::Inner],
    compression: Compression,
) -> Vec<u8>
where
    [C::Inner]: tiff::encoder::TiffValue,
{
    let mut buf = Cursor::new(Vec::new());
    let mut enc = TiffEncoder::new(&mut buf)
        .unwrap()
        .with_compression(compression);
    let mut im = enc.new_image::<C>(w, h).unwrap();
    // Several strips, so that strip boundaries are exercised.
    im.rows_per_strip(3).unwrap();
    im.write_data(data).unwrap();
    buf.into_inner()
}

fn write_tmp(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

const COMPRESSIONS: [(&str, Compression); 4] = [
    ("none", Compression::Uncompressed),
    ("lzw", Compression::Lzw),
    ("deflate", Compression::Deflate(DeflateLevel::Balanced)),
    ("packbits", Compression::Packbits),
];

#[test]
fn tiff_grey_8_and_16_bit_every_compression_exact() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (37u32, 23u32);
    let n = (w * h) as usize;
    let v8 = random_u8(n, 1);
    let v16 = random_u16(n, 2);
    for (name, c) in COMPRESSIONS {
        let p = write_tmp(
            dir.path(),
            &format!("g8_{name}.tif"),
            &tiff_bytes::<colortype::Gray8>(w, h, &v8, c),
        );
        let img = read_image(&p).unwrap();
        assert_eq!((img.width, img.height), (w as usize, h as usize));
        assert_eq!(img.data, as_f32(&v8), "8-bit {name}");

        let p = write_tmp(
            dir.path(),
            &format!("g16_{name}.tif"),
            &tiff_bytes::<colortype::Gray16>(w, h, &v16, c),
        );
        let img = read_image(&p).unwrap();
        assert_eq!(img.data, as_f32(&v16), "16-bit {name}");
    }
}

#[test]
fn tiff_float32_values_as_stored() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (9u32, 7u32);
    let v: Vec<f32> = (0..w * h)
        .map(|i| (i as f32 * 0.37).sin() * 1234.5 - 17.25)
        .collect();
    for (name, c) in [
        ("none", Compression::Uncompressed),
        ("deflate", Compression::Deflate(DeflateLevel::Fast)),
    ] {
        let p = write_tmp(
            dir.path(),
            &format!("f32_{name}.tif"),
            &tiff_bytes::<colortype::Gray32Float>(w, h, &v, c),
        );
        assert_eq!(read_image(&p).unwrap().data, v, "float {name}");
    }
}

/// Rec. 709 luminance, written out independently of the library.
fn rec709(r: f32, g: f32, b: f32) -> f32 {
    0.2126 * r + 0.7152 * g + 0.0722 * b
}

#[test]
fn tiff_rgb_and_rgba_become_rec709_luminance() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (11u32, 6u32);
    let n = (w * h) as usize;
    let rgb8 = random_u8(3 * n, 3);
    let p = write_tmp(
        dir.path(),
        "rgb8.tif",
        &tiff_bytes::<colortype::RGB8>(w, h, &rgb8, Compression::Lzw),
    );
    let img = read_image(&p).unwrap();
    for i in 0..n {
        let want = rec709(
            rgb8[3 * i] as f32,
            rgb8[3 * i + 1] as f32,
            rgb8[3 * i + 2] as f32,
        );
        assert!((img.data[i] - want).abs() < 1e-3, "pixel {i}");
    }
    // Pure white stays at full scale, pure green gets the green weight.
    let rgba16: Vec<u16> = (0..n)
        .flat_map(|i| {
            if i % 2 == 0 {
                [65535, 65535, 65535, 1000]
            } else {
                [0, 10000, 0, 65535]
            }
        })
        .collect();
    let p = write_tmp(
        dir.path(),
        "rgba16.tif",
        &tiff_bytes::<colortype::RGBA16>(w, h, &rgba16, Compression::Packbits),
    );
    let img = read_image(&p).unwrap();
    for i in 0..n {
        let want = if i % 2 == 0 { 65535.0 } else { 7152.0 };
        assert!(
            (img.data[i] - want).abs() < 0.05,
            "pixel {i}: {}",
            img.data[i]
        );
    }
}

/// A tiled 16-bit TIFF whose size is not a multiple of the tile size (padded edge tiles),
/// assembled tag by tag because the encoder writes strips only.
#[test]
fn tiff_tiled_with_partial_edge_tiles_exact() {
    let (w, h, tw, th) = (37usize, 21usize, 16usize, 16usize);
    let v = random_u16(w * h, 4);
    let mut buf = Cursor::new(Vec::new());
    {
        let mut enc = TiffEncoder::new(&mut buf).unwrap();
        let mut dir = enc.image_directory().unwrap();
        let (tx, ty) = (w.div_ceil(tw), h.div_ceil(th));
        let mut offsets = Vec::new();
        let mut counts = Vec::new();
        for j in 0..ty {
            for i in 0..tx {
                let mut tile = vec![0xBEEFu16; tw * th];
                for r in 0..th {
                    for c in 0..tw {
                        let (y, x) = (j * th + r, i * tw + c);
                        if y < h && x < w {
                            tile[r * tw + c] = v[y * w + x];
                        }
                    }
                }
                offsets.push(dir.write_data(&tile[..]).unwrap() as u32);
                counts.push((tw * th * 2) as u32);
            }
        }
        dir.write_tag(Tag::ImageWidth, w as u32).unwrap();
        dir.write_tag(Tag::ImageLength, h as u32).unwrap();
        dir.write_tag(Tag::BitsPerSample, 16u16).unwrap();
        dir.write_tag(Tag::Compression, 1u16).unwrap();
        dir.write_tag(Tag::PhotometricInterpretation, 1u16).unwrap();
        dir.write_tag(Tag::SamplesPerPixel, 1u16).unwrap();
        dir.write_tag(Tag::TileWidth, tw as u32).unwrap();
        dir.write_tag(Tag::TileLength, th as u32).unwrap();
        dir.write_tag(Tag::TileOffsets, &offsets[..]).unwrap();
        dir.write_tag(Tag::TileByteCounts, &counts[..]).unwrap();
        dir.finish().unwrap();
    }
    let tmp = tempfile::tempdir().unwrap();
    let p = write_tmp(tmp.path(), "tiled.tif", &buf.into_inner());
    let img = read_image(&p).unwrap();
    assert_eq!((img.width, img.height), (w, h));
    assert_eq!(img.data, as_f32(&v));
}

/// Planar RGB (one plane after the other), also assembled tag by tag.
#[test]
fn tiff_planar_rgb_luminance() {
    let (w, h) = (5usize, 4usize);
    let n = w * h;
    let planes = random_u8(3 * n, 5);
    let mut buf = Cursor::new(Vec::new());
    {
        let mut enc = TiffEncoder::new(&mut buf).unwrap();
        let mut dir = enc.image_directory().unwrap();
        let offsets: Vec<u32> = (0..3)
            .map(|k| dir.write_data(&planes[k * n..(k + 1) * n]).unwrap() as u32)
            .collect();
        dir.write_tag(Tag::ImageWidth, w as u32).unwrap();
        dir.write_tag(Tag::ImageLength, h as u32).unwrap();
        dir.write_tag(Tag::BitsPerSample, &[8u16, 8, 8][..])
            .unwrap();
        dir.write_tag(Tag::Compression, 1u16).unwrap();
        dir.write_tag(Tag::PhotometricInterpretation, 2u16).unwrap();
        dir.write_tag(Tag::SamplesPerPixel, 3u16).unwrap();
        dir.write_tag(Tag::RowsPerStrip, h as u32).unwrap();
        dir.write_tag(Tag::PlanarConfiguration, 2u16).unwrap();
        dir.write_tag(Tag::StripOffsets, &offsets[..]).unwrap();
        dir.write_tag(Tag::StripByteCounts, &[n as u32; 3][..])
            .unwrap();
        dir.finish().unwrap();
    }
    let tmp = tempfile::tempdir().unwrap();
    let p = write_tmp(tmp.path(), "planar.tif", &buf.into_inner());
    let img = read_image(&p).unwrap();
    for i in 0..n {
        let want = rec709(
            planes[i] as f32,
            planes[n + i] as f32,
            planes[2 * n + i] as f32,
        );
        assert!((img.data[i] - want).abs() < 1e-3, "pixel {i}");
    }
}

#[test]
fn round_trips_tiff_and_png_8_and_16_bit() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (33usize, 17usize);
    let v8 = as_f32(&random_u8(w * h, 6));
    let v16 = as_f32(&random_u16(w * h, 7));
    for ext in ["tif", "tiff", "png", "PNG"] {
        for (depth, v) in [(BitDepth::U8, &v8), (BitDepth::U16, &v16)] {
            let img = Image::from_vec(w, h, v.clone()).unwrap();
            let p = dir.path().join(format!("rt_{depth:?}.{ext}"));
            write_image(&p, &img, depth).unwrap();
            let back = read_image(&p).unwrap();
            assert_eq!(back, img, "{ext} {depth:?}");
        }
    }
    // Nothing but the outputs is left in the directory (temporary files were renamed).
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| n.starts_with("rt_")), "{names:?}");
}

#[test]
fn writing_clamps_and_rounds() {
    let dir = tempfile::tempdir().unwrap();
    let img = Image::from_vec(6, 1, vec![-5.0, 12.49, 12.5, 254.6, 300.0, f32::NAN]).unwrap();
    let p = dir.path().join("clamp.png");
    write_image(&p, &img, BitDepth::U8).unwrap();
    assert_eq!(
        read_image(&p).unwrap().data,
        vec![0.0, 12.0, 13.0, 255.0, 255.0, 0.0]
    );
    let img = Image::from_vec(3, 1, vec![-1.0, 65534.5, 1e9]).unwrap();
    let p = dir.path().join("clamp.tif");
    write_image(&p, &img, BitDepth::U16).unwrap();
    assert_eq!(read_image(&p).unwrap().data, vec![0.0, 65535.0, 65535.0]);
}

#[test]
fn write_errors_leave_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let img = Image::zeros(4, 4);
    let p = dir.path().join("out.jpg");
    let e = write_image(&p, &img, BitDepth::U8).unwrap_err();
    assert!(matches!(e, Error::Unsupported { .. }), "{e}");
    assert!(e.to_string().contains("out.jpg"), "{e}");
    let p = dir.path().join("no_such_dir").join("out.tif");
    let e = write_image(&p, &img, BitDepth::U8).unwrap_err();
    assert!(e.to_string().contains("out.tif"), "{e}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

/// Reads the PIV Challenge file's strips by hand (big-endian, uncompressed, 8-bit) as the
/// reference.
#[test]
fn real_piv_challenge_tiff_matches_its_raw_strips() {
    let path = data("B001_1.tif");
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[..4], b"MM\0*");
    let be16 = |o: usize| u16::from_be_bytes([bytes[o], bytes[o + 1]]) as usize;
    let be32 = |o: usize| u32::from_be_bytes(bytes[o..o + 4].try_into().unwrap()) as usize;
    let ifd = be32(4);
    let mut tags = std::collections::HashMap::new();
    for k in 0..be16(ifd) {
        let e = ifd + 2 + 12 * k;
        let (tag, ty, count) = (be16(e), be16(e + 2), be32(e + 4));
        let value = if ty == 3 && count == 1 {
            be16(e + 8)
        } else {
            be32(e + 8)
        };
        tags.insert(tag, (count, value));
    }
    let (w, h) = (tags[&256].1, tags[&257].1);
    assert_eq!((w, h), (512, 512));
    assert_eq!(tags[&259].1, 1, "uncompressed");
    let rows_per_strip = tags[&278].1;
    let (strips, offsets_at) = tags[&273];
    let mut want = Vec::with_capacity(w * h);
    for s in 0..strips {
        let off = be32(offsets_at + 4 * s);
        let rows = rows_per_strip.min(h - s * rows_per_strip);
        want.extend(bytes[off..off + rows * w].iter().map(|&b| b as f32));
    }
    let img = read_image(&path).unwrap();
    assert_eq!((img.width, img.height), (w, h));
    assert_eq!(img.data, want);
    assert!(img.min_max().1 > 100.0);
}

/// The largest difference between the 40×40 block means of `img`, whose top left corner lies
/// at block (`bx0`, `by0`) of the photo, and those of `truth` (a JSON file of the photo's
/// block means).
fn worst_block_mean(img: &Image, truth: &str, bx0: usize, by0: usize) -> f64 {
    let truth: Vec<Vec<f64>> =
        serde_json::from_str(&std::fs::read_to_string(data(truth)).unwrap()).unwrap();
    let mut worst = 0.0f64;
    for by in 0..img.height / 40 {
        for bx in 0..img.width / 40 {
            let mut s = 0.0f64;
            for y in by * 40..(by + 1) * 40 {
                for x in bx * 40..(bx + 1) * 40 {
                    s += img.get(x, y) as f64;
                }
            }
            worst = worst.max((s / 1600.0 - truth[by0 + by][bx0 + bx]).abs());
        }
    }
    worst
}

/// Block means (40×40 px) of the Rec. 709 luminance decoded by libjpeg-turbo 2.1.5 (djpeg);
/// IDCT implementations differ by a grey level here and there, the block means by far less.
#[test]
fn real_jpeg_matches_libjpeg_turbo() {
    let img = read_image_as(&data("Fuerteventura_000000.jpeg"), Grey::Rec709).unwrap();
    assert_eq!((img.width, img.height), (640, 360));
    let worst = worst_block_mean(&img, "Fuerteventura_000000.luma709_blockmeans40.json", 0, 0);
    assert!(worst < 0.5, "largest block-mean difference {worst}");
}

/// The default grey of a colour JPEG is its own luma plane, decoded without the colour planes:
/// the same block means as libjpeg-turbo's greyscale output (Pillow 13), and pixel by pixel the
/// Rec. 601 luma of the RGB the same decoder gives. zune-jpeg makes each of R, G, B from Y, Cb,
/// Cr with 14-bit coefficients and rounds it to an integer, so 0.299 R + 0.587 G + 0.114 B is Y
/// within half a level plus the coefficients' error (|0.299·1.40198 − 0.587·0.71411| +
/// |0.114·1.77197 − 0.587·0.34412| < 2e-5 per level of chroma, 128 levels at most): 0.5 + 0.003,
/// wherever no channel was clipped to 0 or 255.
#[test]
fn colour_jpeg_grey_is_its_luma_plane() {
    let path = data("Fuerteventura_000000.jpeg");
    let img = read_image(&path).unwrap();
    assert_eq!((img.width, img.height), (640, 360));
    let worst = worst_block_mean(&img, "Fuerteventura_000000.luma601_blockmeans40.json", 0, 0);
    assert!(worst < 0.5, "largest block-mean difference {worst}");
    let rgb = image::open(&path).unwrap().to_rgb8();
    let (mut worst, mut compared) = (0.0f64, 0usize);
    let (mut worst709, mut sum709) = (0.0f64, 0.0f64);
    for (p, &y) in rgb.pixels().zip(&img.data) {
        let [r, g, b] = p.0.map(f64::from);
        let y = f64::from(y);
        let d709 = y - f64::from(rec709(r as f32, g as f32, b as f32));
        worst709 = worst709.max(d709.abs());
        sum709 += d709.abs();
        if p.0.iter().all(|&c| c > 0 && c < 255) {
            worst = worst.max((y - (0.299 * r + 0.587 * g + 0.114 * b)).abs());
            compared += 1;
        }
    }
    assert!(
        compared > img.data.len() * 9 / 10,
        "{compared} unclipped pixels"
    );
    assert!(worst <= 0.503, "luma plane against the RGB path: {worst}");
    // The change from the Rec. 709 grey (docs/import.md): 0.0864 R − 0.1282 G + 0.0418 B of
    // this photo's colours, at most 0.1282 · 255 for any colour.
    let mean709 = sum709 / img.data.len() as f64;
    eprintln!("luma plane against Rec. 709: max {worst709:.2}, mean {mean709:.3}");
    assert!(worst709 <= 0.1282 * 255.0 + 0.5 && mean709 > 0.0);
}

/// A progressive, a grey and a CMYK JPEG (320×200 crops of the photo at (160, 80), written by
/// Pillow 13 at quality 90) still read: the first two through the luma plane, the CMYK one
/// through its RGB. Re-encoding at quality 90 moves 40×40 block means by well under a level.
#[test]
fn progressive_grey_and_cmyk_jpegs_read() {
    for (name, truth) in [
        ("progressive", "luma601"),
        ("grey", "luma601"),
        ("cmyk", "luma709"),
    ] {
        let img = read_image(&data(&format!("Fuerteventura_000000_{name}.jpeg"))).unwrap();
        assert_eq!((img.width, img.height), (320, 200), "{name}");
        let truth = format!("Fuerteventura_000000.{truth}_blockmeans40.json");
        let worst = worst_block_mean(&img, &truth, 4, 2);
        eprintln!("{name}: {worst}");
        assert!(worst < 1.0, "{name}: largest block-mean difference {worst}");
    }
}

#[test]
fn pgm_bmp_and_content_over_extension() {
    let dir = tempfile::tempdir().unwrap();
    // Binary 16-bit PGM with maxval 4095: values as stored, not rescaled.
    let mut pgm = b"P5\n3 2\n4095\n".to_vec();
    for v in [0u16, 1, 4095, 2048, 7, 100] {
        pgm.extend(v.to_be_bytes());
    }
    let p = write_tmp(dir.path(), "a.pgm", &pgm);
    assert_eq!(
        read_image(&p).unwrap().data,
        vec![0.0, 1.0, 4095.0, 2048.0, 7.0, 100.0]
    );
    // ASCII PGM.
    let p = write_tmp(
        dir.path(),
        "b.pgm",
        b"P2\n# comment\n2 2\n255\n0 10\n200 255\n",
    );
    assert_eq!(read_image(&p).unwrap().data, vec![0.0, 10.0, 200.0, 255.0]);
    // Binary PPM: Rec. 709 luminance of each RGB triple.
    let mut ppm = b"P6 2 1 255\n".to_vec();
    ppm.extend([10, 20, 30, 255, 0, 0]);
    let p = write_tmp(dir.path(), "d.ppm", &ppm);
    let img = read_image(&p).unwrap();
    assert!((img.data[0] - rec709(10.0, 20.0, 30.0)).abs() < 1e-3);
    assert!((img.data[1] - rec709(255.0, 0.0, 0.0)).abs() < 1e-3);
    // A PGM whose pixels stop early.
    let p = write_tmp(dir.path(), "short.pgm", &pgm[..pgm.len() - 3]);
    assert_bad(&p, "truncated");
    // 24-bit BMP, 2×2, bottom-up rows padded to 4 bytes, pixels stored B, G, R.
    let mut bmp = Vec::new();
    let pixel_bytes = 2 * 8;
    bmp.extend(b"BM");
    bmp.extend(((54 + pixel_bytes) as u32).to_le_bytes());
    bmp.extend([0u8; 4]);
    bmp.extend(54u32.to_le_bytes());
    bmp.extend(40u32.to_le_bytes());
    bmp.extend(2i32.to_le_bytes());
    bmp.extend(2i32.to_le_bytes());
    bmp.extend(1u16.to_le_bytes());
    bmp.extend(24u16.to_le_bytes());
    bmp.extend([0u8; 24]);
    // Bottom row: grey 50, pure red 200. Top row: pure blue 100, white.
    bmp.extend([50, 50, 50, 0, 0, 200, 0, 0]);
    bmp.extend([100, 0, 0, 255, 255, 255, 0, 0]);
    let p = write_tmp(dir.path(), "c.bmp", &bmp);
    let img = read_image(&p).unwrap();
    let want = [
        rec709(0.0, 0.0, 100.0),
        255.0,
        50.0,
        rec709(200.0, 0.0, 0.0),
    ];
    for (got, want) in img.data.iter().zip(want) {
        assert!((got - want).abs() < 1e-3, "{got} vs {want}");
    }
    // A PNG named .tif is read as the PNG it is.
    let img = Image::from_vec(2, 1, vec![3.0, 250.0]).unwrap();
    let png = dir.path().join("real.png");
    write_image(&png, &img, BitDepth::U8).unwrap();
    let liar = dir.path().join("liar.tif");
    std::fs::copy(&png, &liar).unwrap();
    assert_eq!(read_image(&liar).unwrap(), img);
}

fn assert_bad(path: &Path, expect_in_reason: &str) {
    let e = read_image(path).expect_err("bad file must not decode");
    let msg = e.to_string();
    let name = path.file_name().unwrap().to_string_lossy();
    assert!(msg.contains(&*name), "error does not name the file: {msg}");
    assert!(
        matches!(e, Error::BadImage { .. } | Error::Unsupported { .. }),
        "{msg}"
    );
    assert!(
        msg.to_lowercase().contains(expect_in_reason),
        "reason missing '{expect_in_reason}': {msg}"
    );
}

#[test]
fn corrupt_truncated_empty_unsupported_files_give_named_errors() {
    let dir = tempfile::tempdir().unwrap();
    let tif = std::fs::read(data("B001_1.tif")).unwrap();
    let p = write_tmp(dir.path(), "half.tif", &tif[..tif.len() / 2]);
    assert_bad(&p, "truncated");

    let (w, h) = (64u32, 48u32);
    let lzw =
        tiff_bytes::<colortype::Gray16>(w, h, &random_u16((w * h) as usize, 8), Compression::Lzw);
    let p = write_tmp(dir.path(), "half_lzw.tif", &lzw[..lzw.len() / 2]);
    assert_bad(&p, "tiff");

    let mut garbage = b"II*\0".to_vec();
    garbage.extend(random_u8(500, 9));
    let p = write_tmp(dir.path(), "garbage.tif", &garbage);
    assert_bad(&p, "tiff");

    let jpg = std::fs::read(data("Fuerteventura_000000.jpeg")).unwrap();
    let p = write_tmp(dir.path(), "half.jpg", &jpg[..jpg.len() / 2]);
    assert_bad(&p, "truncated");

    let img = Image::from_vec(40, 30, as_f32(&random_u8(1200, 10))).unwrap();
    let png = dir.path().join("ok.png");
    write_image(&png, &img, BitDepth::U8).unwrap();
    let png = std::fs::read(png).unwrap();
    let p = write_tmp(dir.path(), "half.png", &png[..png.len() / 2]);
    assert_bad(&p, "png");
    let mut flipped = png.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x55;
    let p = write_tmp(dir.path(), "crc.png", &flipped);
    assert_bad(&p, "png");

    let p = write_tmp(dir.path(), "empty.tif", b"");
    assert_bad(&p, "empty");
    let p = write_tmp(dir.path(), "anim.gif", b"GIF89a\x01\0\x01\0\0\0\0;");
    assert_bad(&p, "gif");
    let p = write_tmp(dir.path(), "notes.png", b"these are not pixels\n");
    assert_bad(&p, "not a recognised image");

    let missing = dir.path().join("missing.tif");
    let e = read_image(&missing).unwrap_err();
    assert!(matches!(e, Error::Io { .. }) && e.to_string().contains("missing.tif"));
}

/// Cuts and bit flips of valid files at many places: every outcome is a value or an error.
#[test]
fn damaged_files_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (24u32, 16u32);
    let n = (w * h) as usize;
    let mut sources = vec![
        tiff_bytes::<colortype::Gray16>(w, h, &random_u16(n, 11), Compression::Lzw),
        tiff_bytes::<colortype::RGB8>(w, h, &random_u8(3 * n, 12), Compression::Packbits),
        tiff_bytes::<colortype::Gray8>(
            w,
            h,
            &random_u8(n, 13),
            Compression::Deflate(DeflateLevel::Fast),
        ),
        std::fs::read(data("Fuerteventura_000000.jpeg")).unwrap()[..20000].to_vec(),
    ];
    let png = dir.path().join("src.png");
    write_image(
        &png,
        &Image::from_vec(24, 16, as_f32(&random_u16(n, 14))).unwrap(),
        BitDepth::U16,
    )
    .unwrap();
    sources.push(std::fs::read(&png).unwrap());
    let mut g = Lcg(99);
    let p = dir.path().join("damaged.bin");
    for src in &sources {
        for k in 0..40 {
            let mut b = src.clone();
            if k % 2 == 0 {
                b.truncate(g.next_u32() as usize % b.len());
            } else {
                for _ in 0..4 {
                    let i = g.next_u32() as usize % b.len();
                    b[i] ^= 1 << (g.next_u32() % 8);
                }
            }
            fixtures::read_damaged(&p, &b);
        }
    }
}

#[test]
fn read_pair_checks_sizes_and_names_both_files() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("frame_a.png");
    let b = dir.path().join("frame_b.png");
    let c = dir.path().join("frame_c.png");
    write_image(&a, &Image::zeros(8, 6), BitDepth::U8).unwrap();
    write_image(&b, &Image::zeros(8, 6), BitDepth::U8).unwrap();
    write_image(&c, &Image::zeros(6, 8), BitDepth::U8).unwrap();
    let (ia, ib) = read_pair(&a, &b).unwrap();
    assert_eq!((ia.width, ib.height), (8, 6));
    let e = read_pair(&a, &c).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, Error::Mismatch(_)));
    assert!(
        msg.contains("frame_a.png") && msg.contains("frame_c.png"),
        "{msg}"
    );
    let e = read_pair(&a, &dir.path().join("nope.png")).unwrap_err();
    assert!(e.to_string().contains("nope.png"));
}

/// A baseline JPEG with restart markers every 7 MCUs (Pillow 13, quality 90: 132 segments,
/// 40 MCUs a row) is decoded in bands cut at the markers that start a row of MCUs, in
/// parallel: the same bytes as zune-jpeg's own decode of the whole file in one piece.
#[test]
fn restart_marker_bands_decode_as_the_whole_file() {
    use zune_jpeg::zune_core::options::DecoderOptions;
    use zune_jpeg::zune_core::{bytestream::ZCursor, colorspace::ColorSpace};
    let path = data("Fuerteventura_000000_restart.jpeg");
    let bytes = std::fs::read(&path).unwrap();
    let options = DecoderOptions::default().jpeg_set_out_colorspace(ColorSpace::Luma);
    let whole = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(&bytes[..]), options)
        .decode()
        .unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    let img = pool.install(|| read_image(&path)).unwrap();
    assert_eq!((img.width, img.height), (640, 360));
    let want: Vec<f32> = whole.iter().map(|&v| f32::from(v)).collect();
    assert_eq!(img.data, want);
    let worst = worst_block_mean(&img, "Fuerteventura_000000.luma601_blockmeans40.json", 0, 0);
    assert!(worst < 1.0, "largest block-mean difference {worst}");
}
