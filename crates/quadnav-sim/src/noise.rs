//! Seeded Gaussian draws for the simulated world (people, sensors, wind): a ChaCha8 stream and
//! the Box–Muller transform, keeping the spare draw. Written here rather than taken from
//! `rand_distr` because the crowd's published numbers depend on this exact sequence of draws.

use std::f64::consts::TAU;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// First seed stream of the sensors, the wind and the mismatch: far above the crowd's per-person
/// streams 0, 1, 2, … of the episode seed.
pub const STREAM_BASE: u64 = 1 << 40;

/// Box–Muller normal sampler keeping its spare draw.
#[derive(Debug, Clone)]
pub struct Normal {
    rng: ChaCha8Rng,
    spare: Option<f64>,
}

impl Normal {
    /// Draws from `rng`.
    pub fn new(rng: ChaCha8Rng) -> Self {
        Self { rng, spare: None }
    }

    /// Draws from stream [`STREAM_BASE`] + `stream` of `seed` (the crowd's people own the low
    /// streams of the same seed, one each).
    pub fn from_seed(seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(STREAM_BASE + stream);
        Self::new(rng)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.rng.gen::<f64>()
    }

    /// Two independent standard normals.
    pub fn pair(&mut self) -> (f64, f64) {
        let u1 = 1.0 - self.rng.gen::<f64>(); // (0, 1]
        let u2 = self.rng.gen::<f64>();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (TAU * u2).sin_cos();
        (r * c, r * s)
    }

    /// One standard normal.
    pub fn standard(&mut self) -> f64 {
        match self.spare.take() {
            Some(z) => z,
            None => {
                let (a, b) = self.pair();
                self.spare = Some(b);
                a
            }
        }
    }

    /// A vector of independent normals with standard deviation `std` on each axis.
    pub fn vector(&mut self, std: f64) -> Vector3<f64> {
        Vector3::new(self.standard(), self.standard(), self.standard()) * std
    }
}
