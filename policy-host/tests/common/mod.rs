//! What several of the policy-host tests share.

#![allow(dead_code)] // each test file uses its own part of this

use std::path::PathBuf;

use policy_host::cli::train::TrainCli;
use policy_host::episode::TruthModel;
use policy_host::eval::{EvalPlan, FilterOverrides};
use policy_host::train::TrainingPlan;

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
        truth: TruthModel::NOMINAL,
        filter: FilterOverrides::default(),
        trace_particles: false,
    }
}

/// The `proprio-train` command line `args` (without the program name), parsed, with the policy
/// named `name`: the task file and the plan.
pub fn training_plan(args: &[&str], name: &str) -> (PathBuf, TrainingPlan) {
    let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    let cli = TrainCli::parse(&args).unwrap();
    let mut plan = cli.plan;
    plan.name = name.into();
    (cli.task, plan)
}
