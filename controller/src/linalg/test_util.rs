//! The unit tests' random matrices.

/// Deterministic uniform numbers in [-0.5, 0.5) (the workspace's one test generator,
/// `test_support::Rng`) for the unit tests' random matrices.
pub(crate) fn test_uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut rng = test_support::Rng::new(seed);
    move || rng.sym(0.5)
}
