//! What an imported frame keeps of its raw file: camera, exposure, capture time, the file's
//! name and SHA-256, the raw layout and levels, and how the grey image was made. Written as a
//! JSON sidecar (and into the TIFF's ImageDescription); capture times give Δt for a series.

use super::decode::{Layout, RawData};
use super::grey::GreyMode;
use crate::error::{Error, Result};
use rawler::decoders::RawDecodeParams;
use rawler::exif::Exif;
use rawler::rawsource::RawSource;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::Path;

/// Meta-data of one raw frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RawMeta {
    /// File name of the raw original (no directory).
    pub source_file: String,
    pub source_bytes: u64,
    /// SHA-256 of the raw file, lower-case hex.
    pub source_sha256: String,
    pub camera_make: String,
    pub camera_model: String,
    pub camera_serial: Option<String>,
    pub lens: Option<String>,
    /// Exposure time in seconds.
    pub exposure_time_s: Option<f64>,
    pub iso: Option<u32>,
    pub f_number: Option<f64>,
    pub focal_length_mm: Option<f64>,
    /// EXIF capture time as written by the camera, with sub-seconds and offset when known.
    pub capture_time: Option<String>,
    /// The tag it came from: DateTimeOriginal, CreateDate or ModifyDate (the last is the file's
    /// modification and only a fallback).
    pub capture_time_tag: Option<String>,
    /// Capture time in seconds since 1970-01-01 (UTC when the offset is known, otherwise the
    /// camera's clock); differences give Δt.
    pub capture_time_s: Option<f64>,
    pub raw: RawLayout,
    pub output: Option<OutputInfo>,
    pub tool: String,
}

/// The raw image as stored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RawLayout {
    pub width: usize,
    pub height: usize,
    /// "RGGB" and the like, "mono", or "linear-rgb".
    pub pattern: String,
    pub bits_per_sample: usize,
    pub black_level: Vec<f32>,
    pub black_level_repeat: [usize; 2],
    pub white_level: Vec<f32>,
    /// Left, top, width, height of the active area that was kept.
    pub active_area: [usize; 4],
    /// DNG orientation (1 = as stored); recorded, not applied.
    pub orientation: u16,
}

/// The grey image written from it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutputInfo {
    pub file: String,
    pub width: usize,
    pub height: usize,
    pub mode: GreyMode,
    pub bit_depth: u32,
    pub scale: String,
}

/// SHA-256 of bytes, lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn rational(n: u32, d: u32) -> Option<f64> {
    (d != 0).then(|| f64::from(n) / f64::from(d))
}

/// Collects the meta-data of a decoded DNG held in memory.
pub fn collect(path: &Path, bytes: &[u8], raw: &RawData) -> Result<RawMeta> {
    let source = RawSource::new_from_slice(bytes);
    let exif = rawler::get_decoder(&source)
        .and_then(|d| d.raw_metadata(&source, &RawDecodeParams::default()))
        .map(|m| m.exif)
        .map_err(|e| Error::bad_image(path, format!("DNG meta-data unreadable: {e}")))?;
    let (capture_time, capture_time_tag, capture_time_s) = capture_time(&exif);
    let lens = exif
        .lens_model
        .clone()
        .or_else(|| exif.lens_make.clone())
        .filter(|s| !s.trim().is_empty());
    Ok(RawMeta {
        source_file: path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        source_bytes: bytes.len() as u64,
        source_sha256: sha256_hex(bytes),
        camera_make: raw.make.trim().to_string(),
        camera_model: raw.model.trim().to_string(),
        camera_serial: exif.serial_number.clone(),
        lens,
        exposure_time_s: exif.exposure_time.and_then(|r| rational(r.n, r.d)),
        iso: exif
            .iso_speed
            .or(exif.recommended_exposure_index)
            .or(exif.iso_speed_ratings.map(u32::from)),
        f_number: exif.fnumber.and_then(|r| rational(r.n, r.d)),
        focal_length_mm: exif.focal_length.and_then(|r| rational(r.n, r.d)),
        capture_time,
        capture_time_tag,
        capture_time_s,
        raw: RawLayout {
            width: raw.width,
            height: raw.height,
            pattern: match &raw.layout {
                Layout::Cfa(p) => p.name(),
                Layout::Mono => "mono".into(),
                Layout::LinearRgb => "linear-rgb".into(),
            },
            bits_per_sample: raw.bits_per_sample,
            black_level: raw.black.clone(),
            black_level_repeat: [raw.black_height, raw.black_width],
            white_level: raw.white.clone(),
            active_area: raw.active_area,
            orientation: raw.orientation,
        },
        output: None,
        tool: format!("tecpiv {}", crate::VERSION),
    })
}

/// The best capture time in the EXIF data: text, tag name, seconds.
fn capture_time(exif: &Exif) -> (Option<String>, Option<String>, Option<f64>) {
    let candidates = [
        (
            &exif.date_time_original,
            &exif.sub_sec_time_original,
            &exif.offset_time_original,
            "DateTimeOriginal",
        ),
        (
            &exif.create_date,
            &exif.sub_sec_time_digitized,
            &exif.offset_time_digitized,
            "CreateDate",
        ),
        (
            &exif.modify_date,
            &exif.sub_sec_time,
            &exif.offset_time,
            "ModifyDate",
        ),
    ];
    for (time, sub, offset, tag) in candidates {
        let Some(time) = time.as_deref().map(str::trim).filter(|t| !t.is_empty()) else {
            continue;
        };
        let mut text = time.to_string();
        if let Some(s) = sub.as_deref().map(str::trim).filter(|s| !s.is_empty()) {
            text.push('.');
            text.push_str(s);
        }
        if let Some(o) = offset.as_deref().map(str::trim).filter(|o| !o.is_empty()) {
            text.push_str(o);
        }
        let seconds = exif_seconds(time, sub.as_deref(), offset.as_deref());
        return (Some(text), Some(tag.to_string()), seconds);
    }
    (None, None, None)
}

/// Days from 1970-01-01 to a proleptic Gregorian date (Howard Hinnant's algorithm).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146097 + doe - 719468
}

/// Seconds since 1970 of an EXIF time "YYYY:MM:DD HH:MM:SS", with optional sub-second digits
/// ("042" = 0.042 s) and offset ("+02:00", subtracted to give UTC).
pub fn exif_seconds(time: &str, subsec: Option<&str>, offset: Option<&str>) -> Option<f64> {
    let t = time.trim();
    let field = |a: usize, b: usize| t.get(a..b)?.parse::<i64>().ok();
    let (y, mo, d) = (field(0, 4)?, field(5, 7)?, field(8, 10)?);
    let (h, mi, s) = (field(11, 13)?, field(14, 16)?, field(17, 19)?);
    if !(1..=12).contains(&mo) || !(1..=31).contains(&d) || h > 23 || mi > 59 || s > 60 {
        return None;
    }
    let mut secs = (days_from_civil(y, mo, d) * 86400 + h * 3600 + mi * 60 + s) as f64;
    if let Some(sub) = subsec.map(str::trim).filter(|s| !s.is_empty()) {
        let digits: String = sub.chars().take_while(|c| c.is_ascii_digit()).collect();
        if !digits.is_empty() {
            secs += format!("0.{digits}").parse::<f64>().ok()?;
        }
    }
    if let Some(o) = offset.map(str::trim).filter(|o| o.len() >= 6) {
        let sign = match &o[..1] {
            "+" => 1.0,
            "-" => -1.0,
            _ => return Some(secs),
        };
        let oh: f64 = o.get(1..3)?.parse().ok()?;
        let om: f64 = o.get(4..6)?.parse().ok()?;
        secs -= sign * (oh * 3600.0 + om * 60.0);
    }
    Some(secs)
}

/// Δt between consecutive frames of a series, from their capture times; `None` where either
/// time is unknown.
pub fn delta_t(times: &[Option<f64>]) -> Vec<Option<f64>> {
    times
        .windows(2)
        .map(|w| match (w[0], w[1]) {
            (Some(a), Some(b)) => Some(b - a),
            _ => None,
        })
        .collect()
}

/// Δt between consecutive frames of imported meta-data, in the order given.
pub fn series_delta_t(frames: &[RawMeta]) -> Vec<Option<f64>> {
    let times: Vec<_> = frames.iter().map(|m| m.capture_time_s).collect();
    delta_t(&times)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exif_times_to_seconds() {
        // 2000-03-01 is day 11017 after 1970-01-01 (leap-year February passed).
        assert_eq!(
            exif_seconds("2000:03:01 00:00:00", None, None),
            Some(11017.0 * 86400.0)
        );
        assert_eq!(exif_seconds("1970:01:01 00:00:01", None, None), Some(1.0));
        let a = exif_seconds("2024:02:28 23:59:58", Some("250"), Some("+01:00")).unwrap();
        let b = exif_seconds("2024:02:29 00:00:03", Some("75"), Some("+01:00")).unwrap();
        // 23:59:58.25 to 00:00:03.75 across the leap day: 5.5 s.
        assert!((b - a - 5.5).abs() < 1e-6);
        // The same instant written in two time zones.
        let utc = exif_seconds("2024:06:01 12:00:00", None, Some("+00:00")).unwrap();
        let cest = exif_seconds("2024:06:01 14:00:00", None, Some("+02:00")).unwrap();
        assert_eq!(utc, cest);
        assert_eq!(exif_seconds("    :  :     :  :  ", None, None), None);
        assert_eq!(exif_seconds("2024:13:01 00:00:00", None, None), None);
    }

    #[test]
    fn delta_t_of_a_series() {
        let dt = delta_t(&[Some(10.0), Some(40.0), None, Some(100.0), Some(130.5)]);
        assert_eq!(dt, vec![Some(30.0), None, None, Some(30.5)]);
        assert!(delta_t(&[Some(1.0)]).is_empty());
    }

    #[test]
    fn sha256_of_known_text() {
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
