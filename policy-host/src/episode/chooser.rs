//! Who picks the active controller at each decision: uniformly at random (the paper's random
//! switching baseline and its first data set), greedily by a network under training (with an
//! ε of exploration), or by a deployed policy under tract.

use rand::{Rng, RngExt};

use crate::network::QNetwork;
use crate::policy::{Policy, PolicyError};

/// What a chooser sees at a decision.
pub struct Decision<'a> {
    /// The observation's features, in the runner's layout.
    pub features: &'a [f32],
    /// Controllers to choose from.
    pub n_controllers: usize,
}

/// A high-level controller.
pub trait Chooser {
    /// The controller index for `decision`, and its Q-values if the chooser has them.
    fn choose(&mut self, decision: &Decision) -> Result<usize, PolicyError>;
}

/// Uniformly random switching.
pub struct RandomChooser<R: Rng> {
    rng: R,
}

impl<R: Rng> RandomChooser<R> {
    /// A chooser drawing from `rng`.
    pub fn new(rng: R) -> Self {
        Self { rng }
    }
}

impl<R: Rng> Chooser for RandomChooser<R> {
    fn choose(&mut self, decision: &Decision) -> Result<usize, PolicyError> {
        Ok(self.rng.random_range(0..decision.n_controllers))
    }
}

/// The argmax of a network's Q-values, or with probability ε a random controller.
pub struct GreedyChooser<'a, R: Rng> {
    network: &'a QNetwork,
    epsilon: f64,
    rng: R,
}

impl<'a, R: Rng> GreedyChooser<'a, R> {
    /// Greedy in `network` with exploration `epsilon`.
    pub fn new(network: &'a QNetwork, epsilon: f64, rng: R) -> Self {
        Self {
            network,
            epsilon,
            rng,
        }
    }
}

impl<R: Rng> Chooser for GreedyChooser<'_, R> {
    fn choose(&mut self, decision: &Decision) -> Result<usize, PolicyError> {
        if self.epsilon > 0.0 && self.rng.random::<f64>() < self.epsilon {
            return Ok(self.rng.random_range(0..decision.n_controllers));
        }
        Ok(argmax(&self.network.q_values_one(decision.features)))
    }
}

/// A deployed policy: tract on the exported model.
pub struct PolicyChooser {
    policy: Policy,
    q: Vec<f32>,
}

impl PolicyChooser {
    /// Chooses with `policy`.
    pub fn new(policy: Policy) -> Self {
        let n = policy.metadata().n_controllers;
        Self {
            policy,
            q: vec![0.0; n],
        }
    }

    /// The Q-values of the last choice.
    pub fn last_q_values(&self) -> &[f32] {
        &self.q
    }
}

impl Chooser for PolicyChooser {
    fn choose(&mut self, decision: &Decision) -> Result<usize, PolicyError> {
        self.policy.q_values(decision.features, &mut self.q)?;
        Ok(argmax(&self.q))
    }
}

/// The index of the largest value (the first of equals).
pub fn argmax(values: &[f32]) -> usize {
    let mut best = 0;
    for (i, v) in values.iter().enumerate() {
        if *v > values[best] {
            best = i;
        }
    }
    best
}
