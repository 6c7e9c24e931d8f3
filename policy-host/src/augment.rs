//! The symmetry of the belief's components, used to double the training data.
//!
//! Nothing about the task depends on the order in which the estimator lists its mixture
//! components: the features are per component, and controller a acts on component a / n
//! (n targets per component, see `rt_loop::controllers::grid`). An episode with the
//! components listed in another order is therefore an episode that could have happened, with
//! the same outcome: each observation's component blocks permuted, and each action moved to
//! the same target of the permuted component. Training on both orders teaches the network
//! that "go to the heavier mode" is one rule, wherever that mode sits in the vector, instead
//! of learning it once per slot from half the data.
//!
//! Only the belief layout has components; a point (the fully observable baseline) has none
//! to permute.

use crate::episode::{DecisionTrace, Episode};

/// The shape of an observation with components.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ComponentShape {
    /// Mixture components N_G.
    pub n_components: usize,
    /// Features per component.
    pub per_component: usize,
    /// Controllers per component (targets of the grid).
    pub targets_per_component: usize,
}

impl ComponentShape {
    /// The episode with its components listed in reverse order. For two components that is
    /// the one other order.
    pub fn reversed(&self, episode: &Episode) -> Episode {
        Episode {
            observations: episode
                .observations
                .iter()
                .map(|o| self.reverse_observation(o))
                .collect(),
            actions: episode
                .actions
                .iter()
                .map(|a| self.reverse_action(*a))
                .collect(),
            trace: episode
                .trace
                .iter()
                .map(|t| DecisionTrace {
                    modes: t.modes.iter().rev().copied().collect(),
                    q_values: reverse_blocks(&t.q_values, self.targets_per_component),
                    ..t.clone()
                })
                .collect(),
            ..episode.clone()
        }
    }

    fn reverse_observation(&self, observation: &[f32]) -> Vec<f32> {
        reverse_blocks(observation, self.per_component)
    }

    fn reverse_action(&self, action: u32) -> u32 {
        let n = self.targets_per_component as u32;
        let (component, target) = (action / n, action % n);
        (self.n_components as u32 - 1 - component) * n + target
    }
}

/// `values` with its blocks of `block` values in reverse order.
fn reverse_blocks(values: &[f32], block: usize) -> Vec<f32> {
    values
        .chunks_exact(block.max(1))
        .rev()
        .flatten()
        .copied()
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::Outcome;

    fn shape() -> ComponentShape {
        ComponentShape {
            n_components: 2,
            per_component: 3,
            targets_per_component: 4,
        }
    }

    fn episode() -> Episode {
        Episode {
            seed: 7,
            outcome: Outcome::Success,
            observations: vec![
                vec![0.9, 1.0, 2.0, 0.1, 3.0, 4.0],
                vec![0.2, 5.0, 6.0, 0.8, 7.0, 8.0],
            ],
            actions: vec![1],
            steps: 100,
            starved_steps: 0,
            fallback_cycles: 0,
            trace: Vec::new(),
            truth_distance_sigma: Vec::new(),
        }
    }

    #[test]
    fn components_swap_blocks_and_actions_follow_their_component() {
        let mirrored = shape().reversed(&episode());
        assert_eq!(mirrored.observations[0], vec![0.1, 3.0, 4.0, 0.9, 1.0, 2.0]);
        assert_eq!(mirrored.observations[1], vec![0.8, 7.0, 8.0, 0.2, 5.0, 6.0]);
        // Target 1 of component 0 is target 1 of component 1 once the two swap places.
        assert_eq!(mirrored.actions, vec![5]);
        assert_eq!(shape().reverse_action(6), 2);
        // Q-values in a trace follow their controllers, a block of targets per component.
        let q = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0];
        assert_eq!(
            reverse_blocks(&q, 4),
            [5.0, 6.0, 7.0, 8.0, 1.0, 2.0, 3.0, 4.0]
        );
        assert_eq!((mirrored.seed, mirrored.outcome), (7, Outcome::Success));
    }

    #[test]
    fn reversing_twice_gives_the_episode_back() {
        let e = episode();
        let twice = shape().reversed(&shape().reversed(&e));
        assert_eq!(twice.observations, e.observations);
        assert_eq!(twice.actions, e.actions);
    }
}
