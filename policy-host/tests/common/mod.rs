//! What several of the policy-host tests share.

use policy_host::eval::{EvalPlan, FilterOverrides};

/// A small evaluation: `episodes` greedy episodes at 20 particles on `threads` workers, the
/// filter's defaults, exploration seed 1.
pub fn small_plan(episodes: usize, threads: usize) -> EvalPlan {
    EvalPlan {
        episodes,
        first_episode: 0,
        particles: 20,
        threads,
        seed: 1,
        epsilon: 0.0,
        exploration_hold: 1,
        switch_margin: 0.0,
        measurement_sigma_deg: None,
        filter: FilterOverrides::default(),
        trace_particles: false,
    }
}
