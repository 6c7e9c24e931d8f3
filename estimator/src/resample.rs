//! Weights in log space, the effective sample size, and systematic resampling.

use rand::{Rng, RngExt};

use crate::gmm::log_sum_exp;
use crate::particle::Particle;

/// Normalises the log-weights so that the weights sum to one; returns the effective sample
/// size 1 / Σ wᵢ².
pub fn normalise(particles: &mut [Particle]) -> f64 {
    let norm = log_sum_exp(particles.iter().map(|p| p.log_weight));
    let mut sum_of_squares = 0.0;
    for p in particles.iter_mut() {
        p.log_weight -= norm;
        let w = p.log_weight.exp();
        sum_of_squares += w * w;
    }
    if sum_of_squares > 0.0 {
        1.0 / sum_of_squares
    } else {
        0.0
    }
}

/// Systematic resampling: one uniform offset, N evenly spaced pointers into the cumulative
/// weights. `particles` must be normalised; the result goes to `out` with uniform weights, and
/// `duplicate[i]` tells whether `out[i]` repeats a particle already taken.
pub fn systematic(
    particles: &[Particle],
    out: &mut Vec<Particle>,
    duplicate: &mut Vec<bool>,
    rng: &mut impl Rng,
) {
    let n = particles.len();
    out.clear();
    duplicate.clear();
    let step = 1.0 / n as f64;
    let mut pointer = rng.random::<f64>() * step;
    let mut cumulative = 0.0;
    let mut source = 0;
    let mut last_taken = usize::MAX;
    let log_uniform = -(n as f64).ln();
    for _ in 0..n {
        while source + 1 < n && cumulative + particles[source].log_weight.exp() < pointer {
            cumulative += particles[source].log_weight.exp();
            source += 1;
        }
        let mut chosen = particles[source];
        chosen.log_weight = log_uniform;
        out.push(chosen);
        duplicate.push(source == last_taken);
        last_taken = source;
        pointer += step;
    }
}
