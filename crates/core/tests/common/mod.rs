//! What the MD integration tests share (`mod common;` in each test file).

use deltamix_core::mixture::Mixture;

/// A mixture of equal fractions with one α and one Δ for every pair and χ = 1.
pub fn mixture(dim: usize, phi: f64, masses: &[f64], diameters: &[f64], alpha: f64, delta: f64) -> Mixture {
    let s = masses.len();
    Mixture::new(
        dim,
        masses.to_vec(),
        diameters.to_vec(),
        vec![1.0 / s as f64; s],
        phi,
        vec![alpha; s * s],
        vec![delta; s * s],
        vec![1.0; s * s],
    )
    .unwrap()
}
