//! Which decoder a file needs, from its first bytes (the extension may lie: a `.tif` exported
//! as PNG, a `.jpg` that is a TIFF). Known but unsupported formats are named in the error.

/// A format tecpiv can read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// TIFF or BigTIFF (DNG files are TIFF too; they are told apart by their tags).
    Tiff,
    Png,
    Jpeg,
    Bmp,
    /// PGM, PPM, PBM or PAM.
    Pnm,
}

impl Format {
    /// The usual name of the format.
    pub fn name(self) -> &'static str {
        match self {
            Format::Tiff => "TIFF",
            Format::Png => "PNG",
            Format::Jpeg => "JPEG",
            Format::Bmp => "BMP",
            Format::Pnm => "PNM",
        }
    }
}

/// What the first bytes say.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Detected {
    Known(Format),
    /// A recognised format that tecpiv does not read, with its name.
    Unsupported(&'static str),
    /// Nothing recognised.
    Unknown,
}

/// Identifies the format from the file's leading bytes.
pub fn detect(head: &[u8]) -> Detected {
    let starts = |m: &[u8]| head.starts_with(m);
    if starts(b"II*\0") || starts(b"MM\0*") || starts(b"II+\0") || starts(b"MM\0+") {
        Detected::Known(Format::Tiff)
    } else if starts(b"\x89PNG\r\n\x1a\n") {
        Detected::Known(Format::Png)
    } else if starts(&[0xFF, 0xD8, 0xFF]) {
        Detected::Known(Format::Jpeg)
    } else if starts(b"BM") && head.len() >= 14 {
        Detected::Known(Format::Bmp)
    } else if head.len() >= 3
        && head[0] == b'P'
        && (b'1'..=b'7').contains(&head[1])
        && head[2].is_ascii_whitespace()
    {
        Detected::Known(Format::Pnm)
    } else if starts(b"GIF87a") || starts(b"GIF89a") {
        Detected::Unsupported("GIF")
    } else if starts(b"RIFF") && head.len() >= 12 && &head[8..12] == b"WEBP" {
        Detected::Unsupported("WebP")
    } else if starts(&[0, 0, 0, 0x0C, b'j', b'P', b' ', b' ']) || starts(&[0xFF, 0x4F, 0xFF, 0x51])
    {
        Detected::Unsupported("JPEG 2000")
    } else if head.len() >= 12 && &head[4..8] == b"ftyp" {
        Detected::Unsupported("HEIF/AVIF or another ISO media file")
    } else if starts(b"8BPS") {
        Detected::Unsupported("Photoshop PSD")
    } else if starts(b"%PDF") {
        Detected::Unsupported("PDF")
    } else if starts(b"FUJIFILM") {
        Detected::Unsupported("Fujifilm RAF raw (convert it to DNG first)")
    } else if starts(&[0x76, 0x2F, 0x31, 0x01]) {
        Detected::Unsupported("OpenEXR")
    } else {
        Detected::Unknown
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn magic_bytes() {
        assert_eq!(detect(b"II*\0\x08\0\0\0"), Detected::Known(Format::Tiff));
        assert_eq!(detect(b"MM\0*\0\0\0\x08"), Detected::Known(Format::Tiff));
        assert_eq!(
            detect(b"\x89PNG\r\n\x1a\n\0\0"),
            Detected::Known(Format::Png)
        );
        assert_eq!(
            detect(&[0xFF, 0xD8, 0xFF, 0xE0]),
            Detected::Known(Format::Jpeg)
        );
        assert_eq!(detect(b"P5\n4 4\n255\n"), Detected::Known(Format::Pnm));
        assert_eq!(detect(b"GIF89a.."), Detected::Unsupported("GIF"));
        assert_eq!(detect(b"hello world"), Detected::Unknown);
        assert_eq!(detect(b""), Detected::Unknown);
    }
}
