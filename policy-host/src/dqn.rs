//! Double Q-learning (van Hasselt et al. 2016) of the dueling network on stored transitions:
//! the online network picks the next action, the target network values it,
//!
//! y = r + γ (1 − terminal) Q_target(s′, argmaxₐ Q_online(s′, a)),
//!
//! and the online network descends the loss of Q_online(s, a) − y: squared, or Huber's with a
//! finite δ. The target network copies the online one every `target_update_steps` steps.
//!
//! Optionally the target mixes in the step's own Monte-Carlo return G (mixed Monte-Carlo
//! targets, Ostrovski et al. 2017): y = (1 − β) y + β G. G is the value of the policy that
//! collected the data, which the bootstrapped target on a few hundred episodes cannot
//! override with values of actions the data never tried; β = 0 is plain double Q-learning.

use nalgebra::DMatrix;
use rand::{Rng, RngExt};

use crate::dataset::Transition;
use crate::episode::chooser::argmax;
use crate::network::{Adam, AdamSettings, Architecture, QNetwork, Tape};

/// Settings of the learner.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DqnSettings {
    /// Discount γ (the paper: 0.98). The transitions carry it, as `Costs::gamma` made them
    /// (`Transition::discount`); training passes this one there.
    pub gamma: f32,
    /// Transitions per gradient step.
    pub batch: usize,
    /// Gradient steps between copies into the target network.
    pub target_update_steps: u32,
    /// Beyond this TD error the loss grows linearly (Huber's δ); infinite by default, the
    /// squared error. With δ small against the values' spread (here 1 against values in
    /// [−100, 0]) the fit tends to the median of the targets, not their mean: where success
    /// follows an action in fewer than half of the samples, the median is the failure's value
    /// whatever the action, and the network learns nothing about which action helps.
    pub huber_delta: f32,
    /// Weight β of the Monte-Carlo return in the target (0: none).
    pub monte_carlo_mix: f32,
    /// Adam and the L2 regularisation.
    pub adam: AdamSettings,
}

impl Default for DqnSettings {
    fn default() -> Self {
        Self {
            gamma: 0.98,
            batch: 64,
            target_update_steps: 500,
            huber_delta: f32::INFINITY,
            monte_carlo_mix: 0.0,
            adam: AdamSettings::default(),
        }
    }
}

/// The online and the target network and the optimiser.
pub struct Trainer {
    /// The network being trained.
    pub online: QNetwork,
    target: QNetwork,
    adam: Adam,
    settings: DqnSettings,
}

impl Trainer {
    /// A fresh network of `architecture`, initialised from `rng`.
    pub fn new(architecture: Architecture, settings: DqnSettings, rng: &mut impl Rng) -> Self {
        let online = QNetwork::new(architecture, rng);
        Self::from_network(online, settings)
    }

    /// Continues training `online`.
    pub fn from_network(online: QNetwork, settings: DqnSettings) -> Self {
        Self {
            target: online.clone(),
            adam: Adam::new(&online, settings.adam),
            online,
            settings,
        }
    }

    /// Transitions per gradient step.
    pub fn batch(&self) -> usize {
        self.settings.batch
    }

    /// Gradient steps taken.
    pub fn steps(&self) -> i32 {
        self.adam.steps()
    }

    /// One gradient step on `batch`; returns its mean TD loss before the step.
    pub fn step(&mut self, batch: &[Transition]) -> f32 {
        let (x, targets) = self.targets(batch);
        let tape = Tape::record(&self.online, &x);
        let mut d_q = DMatrix::zeros(tape.q.nrows(), tape.q.ncols());
        let mut loss = 0.0;
        let n = batch.len() as f32;
        for (i, (t, y)) in batch.iter().zip(&targets).enumerate() {
            let error = tape.q[(t.action as usize, i)] - y;
            loss += huber(error, self.settings.huber_delta);
            d_q[(t.action as usize, i)] =
                error.clamp(-self.settings.huber_delta, self.settings.huber_delta) / n;
        }
        let mut grads = self.online.zeros_like();
        tape.backward(&self.online, &d_q, &mut grads);
        self.adam.step(&mut self.online, &grads);
        if (self.adam.steps() as u32).is_multiple_of(self.settings.target_update_steps) {
            self.target.clone_from(&self.online);
        }
        loss / n
    }

    /// The mean TD loss on `transitions` against the current target network, without learning.
    pub fn td_loss(&self, transitions: &[Transition]) -> f32 {
        let (x, targets) = self.targets(transitions);
        let q = self.online.q_values(&x);
        let total: f32 = transitions
            .iter()
            .zip(&targets)
            .enumerate()
            .map(|(i, (t, y))| huber(q[(t.action as usize, i)] - y, self.settings.huber_delta))
            .sum();
        total / transitions.len().max(1) as f32
    }

    /// The observations as columns, and the double-DQN targets y.
    fn targets(&self, batch: &[Transition]) -> (DMatrix<f32>, Vec<f32>) {
        let inputs = self.online.architecture.inputs;
        let x = DMatrix::from_fn(inputs, batch.len(), |r, c| batch[c].observation[r]);
        let next = DMatrix::from_fn(inputs, batch.len(), |r, c| batch[c].next[r]);
        let q_online = self.online.q_values(&next);
        let q_target = self.target.q_values(&next);
        let targets = batch
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let bootstrapped = if t.terminal {
                    t.reward
                } else {
                    let column: Vec<f32> = q_online.column(i).iter().copied().collect();
                    t.reward + t.discount * q_target[(argmax(&column), i)]
                };
                let beta = self.settings.monte_carlo_mix;
                (1.0 - beta) * bootstrapped + beta * t.return_to_go
            })
            .collect();
        (x, targets)
    }
}

/// The Huber loss of `error` with threshold `delta`.
pub fn huber(error: f32, delta: f32) -> f32 {
    let a = error.abs();
    if a <= delta {
        0.5 * a * a
    } else {
        delta * (a - 0.5 * delta)
    }
}

/// A batch of `size` transitions drawn uniformly with replacement.
pub fn sample<'a>(all: &[Transition<'a>], size: usize, rng: &mut impl Rng) -> Vec<Transition<'a>> {
    (0..size)
        .map(|_| all[rng.random_range(0..all.len())])
        .collect()
}
