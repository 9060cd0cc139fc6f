//! A small deterministic random source (xorshift64), for sampling workspaces and for
//! reproducible tests and benchmarks: the same seed gives the same numbers everywhere.

use crate::JVec;

/// xorshift64 (Marsaglia): `x ^= x << 13; x ^= x >> 7; x ^= x << 17`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct XorShift(u64);

impl XorShift {
    /// A generator from any seed (mixed, so that nearby seeds give unrelated sequences;
    /// never the all-zero state).
    pub fn new(seed: u64) -> Self {
        XorShift(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    /// A generator whose state is `state` as given (must not be 0).
    pub fn from_state(state: u64) -> Self {
        XorShift(state.max(1))
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }

    /// Uniform in `[lo, hi)`.
    #[inline]
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }

    /// A joint vector, each entry uniform in `[-scale, scale)`.
    pub fn vec<const N: usize>(&mut self, scale: f64) -> JVec<N> {
        JVec::<N>::from_fn(|_, _| self.uniform(-scale, scale))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_numbers_stay_in_their_range_and_cover_it() {
        let mut r = XorShift::new(7);
        let xs: Vec<f64> = (0..10_000).map(|_| r.uniform(-2.0, 3.0)).collect();
        assert!(xs.iter().all(|x| (-2.0..3.0).contains(x)));
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        assert!((mean - 0.5).abs() < 0.05, "mean {mean}");
        assert!(xs.iter().any(|&x| x < -1.9) && xs.iter().any(|&x| x > 2.9));
    }

    #[test]
    fn the_same_seed_gives_the_same_numbers() {
        let (mut a, mut b) = (XorShift::new(42), XorShift::new(42));
        assert!((0..100).all(|_| a.next_u64() == b.next_u64()));
        assert_ne!(XorShift::new(1).next_u64(), XorShift::new(2).next_u64());
    }
}
