//! Shared helpers for the robot crate's tests: the shipped models and a seeded
//! random source (xorshift), so every test is reproducible.
#![allow(dead_code)]

use robot::spec::RobotSpec;
use robot::{JVec, Model};

pub fn load(name: &str) -> RobotSpec {
    let path = format!("{}/../config/robots/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    RobotSpec::parse(&text, &path).unwrap()
}

pub fn arm() -> Model<3> {
    load("arm.toml").chain.into_model::<3>().unwrap()
}

pub fn snake() -> Model<10> {
    load("snake.toml").chain.into_model::<10>().unwrap()
}

pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    pub fn vec<const N: usize>(&mut self, scale: f64) -> JVec<N> {
        JVec::<N>::from_fn(|_, _| self.uniform(-scale, scale))
    }
}

pub fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol * (1.0 + b.abs()), "{what}: {a} vs {b} (tol {tol})");
}
