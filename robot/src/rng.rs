//! A small deterministic random source (xorshift64), for sampling workspaces, for the
//! simulator's measurement noise and for reproducible tests and benchmarks: the same seed
//! gives the same numbers everywhere. [`splitmix64`] mixes one seed into well-spread bits
//! (sender ids, the chaos schedule).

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

    /// Uniform in the open interval `(0, 1)`: never 0, so its logarithm is finite.
    #[inline]
    pub fn open01(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// A standard normal number (mean 0, standard deviation 1), by Box-Muller from two
    /// [`open01`](Self::open01) draws (the cosine branch only).
    #[inline]
    pub fn gauss(&mut self) -> f64 {
        let (a, b) = (self.open01(), self.open01());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }

    /// A joint vector, each entry uniform in `[-scale, scale)`.
    pub fn vec<const N: usize>(&mut self, scale: f64) -> JVec<N> {
        JVec::<N>::from_fn(|_, _| self.uniform(-scale, scale))
    }
}

/// splitmix64 (Steele, Lea, Flood 2014): advances `state` by the golden-ratio step and
/// returns its mix. A generator (`splitmix64(&mut s)` again and again) or a one-shot
/// mixer of a seed into well-spread bits.
#[inline]
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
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

    #[test]
    fn gauss_numbers_have_mean_0_and_variance_1() {
        let mut r = XorShift::from_state(0x853c_49e6_748f_ea9b);
        let xs: Vec<f64> = (0..20_000).map(|_| r.gauss()).collect();
        assert!(xs.iter().all(|x| x.is_finite()));
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "variance {var}");
        assert!(xs.iter().any(|&x| x < -3.0) && xs.iter().any(|&x| x > 3.0), "tails missing");
    }

    #[test]
    fn open01_is_uniform01_moved_by_half_a_step_so_never_0() {
        // uniform(0, 1) is k / 2^53 with k the top 53 bits, 0 when they are all 0
        // (ln 0 = -inf in gauss); open01 is (k + 0.5) / 2^53, inside (0, 1).
        let (mut a, mut b) = (XorShift::new(7), XorShift::new(7));
        let half_step = 0.5 / (1u64 << 53) as f64;
        for _ in 0..10_000 {
            let (x, u) = (a.open01(), b.uniform(0.0, 1.0));
            assert!(x > 0.0 && x < 1.0, "{x}");
            assert!((x - u - half_step).abs() < 1e-15, "{x} vs {u}");
        }
    }

    #[test]
    fn splitmix64_gives_the_reference_sequence() {
        // The first outputs of the reference splitmix64.c from state 0.
        let mut s = 0u64;
        assert_eq!(splitmix64(&mut s), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(&mut s), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(splitmix64(&mut s), 0x06C4_5D18_8009_454F);
        assert_eq!(s, 3u64.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    }
}
