//! Seeded randomness. One generator type for the whole crate (ChaCha8, stable across
//! platforms and rand releases), so that the same `--seed` gives the same bytes.

use rand::{RngExt, SeedableRng};

pub struct Rng {
    gen: rand::rngs::ChaCha8Rng,
    /// The second normal of the last polar Box-Muller pair.
    spare: Option<f64>,
}

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng {
            gen: rand::rngs::ChaCha8Rng::seed_from_u64(seed),
            spare: None,
        }
    }

    /// An independent stream derived from this seed and a label (e.g. one per sensor), so
    /// that switching one noise source on or off does not shift the draws of the others.
    pub fn stream(seed: u64, label: u64) -> Self {
        Self::new(seed ^ label.wrapping_mul(0x9E37_79B9_7F4A_7C15))
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.gen.random::<f64>()
    }

    /// A uniform 64-bit word (e.g. to seed something else).
    pub fn next_u64(&mut self) -> u64 {
        self.gen.random::<u64>()
    }

    /// Uniform integer in [0, n).
    pub fn below(&mut self, n: usize) -> usize {
        self.gen.random_range(0..n)
    }

    /// Standard normal by Marsaglia's polar method: pairs of normals without trigonometry,
    /// the second kept for the next call.
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        loop {
            let u = 2.0 * self.uniform() - 1.0;
            let v = 2.0 * self.uniform() - 1.0;
            let s = u * u + v * v;
            if s > 0.0 && s < 1.0 {
                let f = (-2.0 * s.ln() / s).sqrt();
                self.spare = Some(v * f);
                return u * f;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_draws_and_normal_moments() {
        let a: Vec<f64> = {
            let mut r = Rng::new(7);
            (0..5).map(|_| r.uniform()).collect()
        };
        let b: Vec<f64> = {
            let mut r = Rng::new(7);
            (0..5).map(|_| r.uniform()).collect()
        };
        assert_eq!(a, b);
        let mut r = Rng::new(1);
        let x: Vec<f64> = (0..100_000).map(|_| r.normal()).collect();
        let m = x.iter().sum::<f64>() / x.len() as f64;
        let v = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len() as f64;
        assert!(m.abs() < 0.02 && (v - 1.0).abs() < 0.02, "mean {m} var {v}");
    }
}
