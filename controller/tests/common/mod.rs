//! Shared helpers of the controller's integration tests.
#![allow(dead_code)]

use nalgebra::DVector;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rns_controller::Model;

pub fn model(name: &str) -> Model {
    let path = format!("{}/../models/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Model::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

pub fn rng(seed: u64) -> ChaCha8Rng {
    <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed)
}

/// Uniform in [-a, a] per entry.
pub fn random_vec(rng: &mut ChaCha8Rng, n: usize, a: f64) -> DVector<f64> {
    DVector::from_fn(n, |_, _| rng.random_range(-a..=a))
}

/// Max |x| relative to max(|scale|, floor).
pub fn rel(err: f64, scale: f64) -> f64 {
    err / scale.abs().max(1e-300)
}
