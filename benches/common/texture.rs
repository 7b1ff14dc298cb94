//! A deterministic 16-bit texture for the benchmarks (hash noise over a gradient): real-looking
//! contrast at every scale without shipping a 50-Mpixel photo.

use tecpiv::image::Image;

/// A `w` × `h` frame of integer 16-bit levels.
pub fn synthetic(w: usize, h: usize) -> Image {
    let data = (0..w * h)
        .map(|k| {
            let (x, y) = ((k % w) as u32, (k / w) as u32);
            let mut s = x.wrapping_mul(0x9E37_79B9) ^ y.wrapping_mul(0x85EB_CA6B);
            s ^= s >> 15;
            s = s.wrapping_mul(0x2C1B_3C6D);
            s ^= s >> 12;
            ((s & 0x3FFF) + (x + y) % 49152) as f32
        })
        .collect();
    Image::from_vec(w, h, data).expect("sized buffer")
}
