//! The unit tests' random numbers: a seeded 64-bit LCG (Knuth's MMIX
//! constants), uniform in [−0.5, 0.5). Deterministic and dependency-free;
//! the integration tests use ChaCha8 (tests/common).

/// Uniform draws in [−0.5, 0.5) from `seed`.
pub fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}
