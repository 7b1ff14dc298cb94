//! Frames handed over from Python: a path (read as the command line reads it) or interleaved
//! float32 samples in the array's own scale, turned grey as the image reader turns a colour
//! file grey.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::path::PathBuf;
use tecpiv::image::Image;
use tecpiv::image_io::{self, Grey};

pub enum Frame {
    Path(PathBuf),
    Samples {
        data: Vec<f32>,
        width: usize,
        height: usize,
        channels: usize,
    },
}

impl Frame {
    /// A `str`/path, or `(bytes of float32, width, height, channels)`.
    pub fn extract(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Frame> {
        if let Ok(path) = obj.extract::<PathBuf>() {
            return Ok(Frame::Path(path));
        }
        let (bytes, width, height, channels): (Bound<'_, PyBytes>, usize, usize, usize) =
            obj.extract().map_err(|_| {
                PyValueError::new_err(format!("{name}: expected a path or a 2-D/3-D array"))
            })?;
        if channels == 0 {
            return Err(PyValueError::new_err(format!("{name}: no channels")));
        }
        let data = crate::arrays::f32s(&bytes, width * height * channels, name)?;
        Ok(Frame::Samples {
            data,
            width,
            height,
            channels,
        })
    }

    /// The name the command line would give this frame (its path) or `name`.
    pub fn label(&self, name: &str) -> String {
        match self {
            Frame::Path(p) => p.display().to_string(),
            Frame::Samples { .. } => name.to_string(),
        }
    }

    /// The grey plane; three or more channels are R, G, B (further ones ignored).
    pub fn image(&self, grey: Grey) -> tecpiv::Result<Image> {
        match self {
            Frame::Path(p) => image_io::read_image_as(p, grey),
            Frame::Samples {
                data,
                width,
                height,
                channels,
            } => {
                let rgb = *channels >= 3;
                let plane = image_io::luma::interleaved_to_grey(data, *channels, rgb, grey);
                Image::from_vec(*width, *height, plane)
            }
        }
    }
}

/// Both frames of a pair; two paths are read together, as `tecpiv piv` reads them.
pub fn pair(a: &Frame, b: &Frame, grey: Grey) -> tecpiv::Result<(Image, Image)> {
    match (a, b) {
        (Frame::Path(pa), Frame::Path(pb)) => image_io::read_pair_as(pa, pb, grey),
        _ => Ok((a.image(grey)?, b.image(grey)?)),
    }
}
