//! The campaign's random numbers: one stream per (run seed, parameter name), so that adding a
//! parameter changes no other parameter's draws and any run is reproduced from its seed alone,
//! whatever the shard layout.
//!
//! - SplitMix64 (Steele, Lea, Flood, "Fast splittable pseudorandom number generators", OOPSLA
//!   2014) mixes seeds and fills the state;
//! - xoshiro256++ (Blackman & Vigna, "Scrambled linear pseudorandom number generators", ACM TOMS
//!   47(4), 2021) draws;
//! - normals by Marsaglia's polar method (SIAM Review 6(3), 1964) with `libm`'s logarithm, so a
//!   draw is the same bits on every platform and C library.
//!
//! Written here rather than taken from a crate: a campaign's draws are part of its record, and
//! must not move when a dependency changes its algorithm.

/// SplitMix64's output function: a bijective 64-bit mix.
pub fn mix64(z: u64) -> u64 {
    let z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    let z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// FNV-1a, 64 bit, of `bytes` (parameter names, scenario text).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The seed of run `index` of a campaign with master seed `master`.
pub fn run_seed(master: u64, index: u64) -> u64 {
    mix64(master ^ mix64(index.wrapping_add(1).wrapping_mul(GOLDEN)))
}

/// xoshiro256++.
#[derive(Clone, Debug)]
pub struct Stream {
    s: [u64; 4],
}

impl Stream {
    /// The stream of parameter `name` in the run of seed `run_seed`.
    pub fn new(run_seed: u64, name: &str) -> Self {
        Self::from_seed(mix64(run_seed ^ mix64(fnv1a64(name.as_bytes()))))
    }

    /// A stream from one 64-bit seed (the state filled by SplitMix64, never all zero).
    pub fn from_seed(seed: u64) -> Self {
        let mut x = seed;
        let mut next = || {
            x = x.wrapping_add(GOLDEN);
            mix64(x)
        };
        Stream {
            s: [next(), next(), next(), next()],
        }
    }

    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let out = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        out
    }

    /// Uniform in [0, 1), 53 bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub fn uniform_in(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// A whole number uniform in lo..=hi (Lemire's unbiased bounded draw by rejection).
    pub fn integer_in(&mut self, lo: u64, hi: u64) -> u64 {
        let span = hi - lo;
        if span == u64::MAX {
            return self.next_u64();
        }
        let range = span + 1;
        let zone = u64::MAX - (u64::MAX - range + 1) % range;
        loop {
            let v = self.next_u64();
            if v <= zone {
                return lo + v % range;
            }
        }
    }

    /// A standard normal draw (Marsaglia's polar method; the pair's second value is dropped
    /// so that every draw consumes whole pairs of uniforms and the stream has no hidden state).
    pub fn normal(&mut self) -> f64 {
        loop {
            let u = 2.0 * self.uniform() - 1.0;
            let v = 2.0 * self.uniform() - 1.0;
            let s = u * u + v * v;
            if s > 0.0 && s < 1.0 {
                return u * (-2.0 * libm::log(s) / s).sqrt();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Published first outputs: SplitMix64 from seed 0 (Vigna's reference implementation).
    #[test]
    fn splitmix_reference_values() {
        let mut x = 0u64;
        let mut next = || {
            x = x.wrapping_add(GOLDEN);
            mix64(x)
        };
        assert_eq!(next(), 0xe220a8397b1dcdaf);
        assert_eq!(next(), 0x6e789e6aa1b965f4);
        assert_eq!(next(), 0x06c45d188009454f);
    }

    #[test]
    fn streams_differ_by_name_and_repeat_by_seed() {
        let a: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(Stream::new(7, "a"), |s, _| Some(s.next_u64()))
            .collect();
        let a2: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(Stream::new(7, "a"), |s, _| Some(s.next_u64()))
            .collect();
        let b: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(Stream::new(7, "b"), |s, _| Some(s.next_u64()))
            .collect();
        assert_eq!(a, a2);
        assert_ne!(a, b);
        assert_ne!(run_seed(1, 0), run_seed(1, 1));
        assert_ne!(run_seed(1, 0), run_seed(2, 0));
    }

    /// Mean and variance of 200,000 normals within 5 standard errors of 0 and 1; integers cover
    /// their range.
    #[test]
    fn normal_moments_and_integer_range() {
        let mut s = Stream::new(1, "normal");
        let n = 200_000;
        let x: Vec<f64> = (0..n).map(|_| s.normal()).collect();
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1) as f64;
        assert!(mean.abs() < 5.0 / (n as f64).sqrt(), "mean {mean}");
        assert!(
            (var - 1.0).abs() < 5.0 * (2.0 / n as f64).sqrt(),
            "var {var}"
        );
        let mut seen = [0usize; 3];
        for _ in 0..3000 {
            seen[(s.integer_in(5, 7) - 5) as usize] += 1;
        }
        assert!(seen.iter().all(|&c| c > 900), "{seen:?}");
    }
}
