//! Who picks the active controller at each decision: uniformly at random (the paper's random
//! switching baseline and its first data set), greedily by a network under training (with an
//! ε of exploration), or by a deployed policy under tract.

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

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
        let q = self.network.q_values_one(decision.features);
        Ok(explore(&q, self.epsilon, &mut self.rng))
    }
}

/// A deployed policy: tract on the exported model, greedy in its Q-values or, with an
/// exploration ε, ε-greedy (see [`explore`]).
pub struct PolicyChooser {
    policy: Policy,
    q: Vec<f32>,
    epsilon: f64,
    rng: ChaCha8Rng,
}

impl PolicyChooser {
    /// Chooses greedily with `policy`.
    pub fn new(policy: Policy) -> Self {
        Self::with_exploration(policy, 0.0, ChaCha8Rng::seed_from_u64(0))
    }

    /// Chooses with `policy`, a random controller with probability `epsilon` drawn from `rng`.
    pub fn with_exploration(policy: Policy, epsilon: f64, rng: ChaCha8Rng) -> Self {
        let n = policy.metadata().n_controllers;
        Self {
            policy,
            q: vec![0.0; n],
            epsilon,
            rng,
        }
    }

    /// Draws the exploration from `rng` from now on (a new episode's stream).
    pub fn reseed(&mut self, rng: ChaCha8Rng) {
        self.rng = rng;
    }

    /// The Q-values of the last choice.
    pub fn last_q_values(&self) -> &[f32] {
        &self.q
    }
}

impl Chooser for PolicyChooser {
    fn choose(&mut self, decision: &Decision) -> Result<usize, PolicyError> {
        self.policy.q_values(decision.features, &mut self.q)?;
        Ok(explore(&self.q, self.epsilon, &mut self.rng))
    }
}

/// The exploration ε the shipped models were evaluated with (`policy-host/models/*.eval.md`),
/// and the main job's default.
pub const SHIPPED_EPSILON: f64 = 0.1;

/// The ε-greedy choice on `q`: with probability `epsilon` a uniformly random controller, else
/// the argmax. ε = 0 is the greedy policy. A small ε is how DQN policies are commonly run
/// (Mnih et al. 2015 evaluate with ε = 0.05), and here it is more than a convention: the
/// compressed belief does not tell apart every state the filter's particles do, and a
/// deterministic choice on such features can repeat one controller whose target is already
/// reached until the episode times out, where a random action now and then moves on.
pub fn explore(q: &[f32], epsilon: f64, rng: &mut impl Rng) -> usize {
    if epsilon > 0.0 && rng.random::<f64>() < epsilon {
        return rng.random_range(0..q.len());
    }
    argmax(q)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exploration_picks_the_argmax_except_for_a_fraction_epsilon_of_decisions() {
        let q = [0.0, -1.0, 3.0, -2.0];
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        assert!((0..1000).all(|_| explore(&q, 0.0, &mut rng) == 2));
        let others = (0..10_000)
            .filter(|_| explore(&q, 0.1, &mut rng) != 2)
            .count();
        // A random pick is another controller 3 times in 4: 7.5% expected.
        assert!((600..900).contains(&others), "{others} of 10,000");
        let mut seen = [0usize; 4];
        for _ in 0..4000 {
            seen[explore(&q, 1.0, &mut rng)] += 1;
        }
        assert!(seen.iter().all(|n| (800..1200).contains(n)), "{seen:?}");
    }
}
