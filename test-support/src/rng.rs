//! xorshift64* (S. Vigna, "An experimental exploration of Marsaglia's xorshift generators,
//! scrambled", ACM TOMS 42(2), 2016): tiny, deterministic and the same on every platform, so a
//! test repeats exactly and needs no random-number crate.

use nalgebra::{DMatrix, SMatrix, SVector};

/// The one deterministic generator of the workspace's tests.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator from any seed (0 included): the seed is spread by the golden-ratio constant
    /// and made odd, since xorshift's state must not be zero.
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in [0, 1), from the top 53 bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [-a, a).
    pub fn sym(&mut self, a: f64) -> f64 {
        a * (2.0 * self.uniform() - 1.0)
    }

    /// A vector with entries uniform in [-a, a).
    pub fn vector<const N: usize>(&mut self, a: f64) -> SVector<f64, N> {
        SVector::from_fn(|_, _| self.sym(a))
    }

    /// A fixed-size matrix with entries uniform in [-a, a), filled column by column.
    pub fn smatrix<const R: usize, const C: usize>(&mut self, a: f64) -> SMatrix<f64, R, C> {
        SMatrix::from_fn(|_, _| self.sym(a))
    }

    /// An `r` x `c` matrix with entries uniform in [-a, a), filled column by column.
    pub fn matrix(&mut self, r: usize, c: usize, a: f64) -> DMatrix<f64> {
        DMatrix::from_fn(r, c, |_, _| self.sym(a))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_sequence_and_seeds_differ() {
        let (mut a, mut b, mut c) = (Rng::new(7), Rng::new(7), Rng::new(8));
        let xa: Vec<u64> = (0..100).map(|_| a.next_u64()).collect();
        let xb: Vec<u64> = (0..100).map(|_| b.next_u64()).collect();
        let xc: Vec<u64> = (0..100).map(|_| c.next_u64()).collect();
        assert_eq!(xa, xb);
        assert_ne!(xa, xc);
    }

    #[test]
    fn zero_seed_is_not_stuck_and_samples_stay_in_range() {
        let mut r = Rng::new(0);
        let v: Vec<f64> = (0..10_000).map(|_| r.sym(2.5)).collect();
        assert!(v.iter().all(|x| (-2.5..2.5).contains(x)));
        // A uniform sample of 10^4 has mean 0 +- 2.5/sqrt(3 * 10^4) (one sigma = 0.0144).
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        assert!(mean.abs() < 0.06, "mean {mean}");
        let distinct: std::collections::BTreeSet<u64> = v.iter().map(|x| x.to_bits()).collect();
        assert_eq!(distinct.len(), v.len());
    }
}
