//! Random numbers shared by the labs and the Monte Carlo studies (foundation layer).
//!
//! Every study draws from a seeded generator it owns; this module only turns uniform
//! draws into the distributions they need, the same way on every platform. It is the
//! project's one normal sampler (labs, Monte Carlo launches, turbulence): written out
//! here rather than taken from `rand_distr`, whose ziggurat tables and draw counts are
//! free to change between its versions, because a seed must give the same flights and the
//! same bundled data after a dependency update.

use rand::Rng;

/// Standard normal sample by Box-Muller (two uniform draws per sample, the second
/// output discarded, so a sequence of draws is reproducible from the seed alone).
pub fn gaussian<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}
