//! A small seeded generator with independent, addressable streams.
//!
//! Every random number of a synthetic image comes from a stream named by (seed, purpose, index),
//! so that the work can be split over any number of threads and the result stays bit-identical.

/// SplitMix64 finaliser: a bijective 64-bit mix, used to derive stream states.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// What a stream is used for; keeps the streams of different purposes apart.
#[derive(Clone, Copy, Debug)]
#[repr(u64)]
pub enum Purpose {
    Particles = 1,
    Noise = 2,
    Jitter = 3,
}

/// xoshiro256++ (Blackman & Vigna), seeded through SplitMix64.
#[derive(Clone, Debug)]
pub struct Rng {
    s: [u64; 4],
    spare_normal: Option<f64>,
}

impl Rng {
    /// The stream `index` of `purpose` under `seed`.
    pub fn stream(seed: u64, purpose: Purpose, index: u64) -> Self {
        let mut key =
            mix64(seed ^ mix64(purpose as u64) ^ mix64(index.wrapping_mul(0xD1B5_4A32_D192_ED03)));
        let mut s = [0u64; 4];
        for word in &mut s {
            key = key.wrapping_add(0x9E37_79B9_7F4A_7C15);
            *word = mix64(key);
        }
        if s == [0; 4] {
            s[0] = 1;
        }
        Rng {
            s,
            spare_normal: None,
        }
    }

    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let result = (self.s[0].wrapping_add(self.s[3]))
            .rotate_left(23)
            .wrapping_add(self.s[0]);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1) with 53 random bits.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (Marsaglia's polar method; the second value is kept for the next call).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare_normal.take() {
            return z;
        }
        loop {
            let a = 2.0 * self.uniform() - 1.0;
            let b = 2.0 * self.uniform() - 1.0;
            let q = a * a + b * b;
            if q > 0.0 && q < 1.0 {
                let f = (-2.0 * q.ln() / q).sqrt();
                self.spare_normal = Some(b * f);
                return a * f;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u64> = {
            let mut r = Rng::stream(7, Purpose::Noise, 3);
            (0..4).map(|_| r.next_u64()).collect()
        };
        let mut r = Rng::stream(7, Purpose::Noise, 3);
        assert_eq!(a, (0..4).map(|_| r.next_u64()).collect::<Vec<_>>());
        let mut other = Rng::stream(7, Purpose::Noise, 4);
        assert_ne!(a[0], other.next_u64());
        let mut other = Rng::stream(7, Purpose::Particles, 3);
        assert_ne!(a[0], other.next_u64());
    }

    #[test]
    fn uniform_and_normal_moments() {
        let mut r = Rng::stream(1, Purpose::Particles, 0);
        let n = 200_000;
        let (mut su, mut sn, mut sn2) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let u = r.uniform();
            assert!((0.0..1.0).contains(&u));
            su += u;
            let z = r.normal();
            sn += z;
            sn2 += z * z;
        }
        let n = n as f64;
        assert!((su / n - 0.5).abs() < 0.005);
        assert!((sn / n).abs() < 0.01);
        assert!((sn2 / n - 1.0).abs() < 0.02);
    }
}
