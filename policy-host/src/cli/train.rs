//! `proprio-train`: the two-step training scheme for one task.

use std::path::PathBuf;

use super::Flags;
use crate::dqn::DqnSettings;
use crate::episode::{Observability, RunnerSettings};
use crate::train::TrainingPlan;

/// Command-line help.
pub const USAGE: &str = "usage: proprio-train --task FILE --out DIR [options]

Trains a policy for a task in lockstep simulation with the paper's two-step scheme: random
episodes, a first network, episodes greedy in it, the final network on both sets. Writes
DIR/NAME.onnx with its golden file, the rollouts, NAME.training.png and NAME.training.md.

options:
  --task FILE                task file (TOML), required
  --out DIR                  output folder, required
  --name NAME                policy name [the task's name]
  --observability MODE       partial (the proposed method) or full (for DQN+MLE) [partial]
  --random-episodes N        episodes with random choices [400]
  --greedy-episodes N        episodes greedy in the first network [200]
  --epsilon X                exploration in the greedy episodes [0.1]
  --initial-steps N          gradient steps on the random episodes [20000]
  --final-steps N            further gradient steps on both sets [20000]
  --particles N              the estimator's particles during training [30]
  --threads N                rollout worker threads [2]
  --seed N                   seed of everything [1]
  --learning-rate X          Adam's learning rate [1e-4]
  --l2 X                     L2 kernel regularisation, coupled into the gradient [0.01]
  --failure-penalty X        extra cost of a failure, in actions [50]
  --timeout-is-failure BOOL  a timeout ends the episode as a failure (terminal, penalised) [false]
  --reuse DIR                train on the rollouts a run saved in DIR instead of generating them";

/// What the command line says.
pub struct TrainCli {
    /// The task file.
    pub task: PathBuf,
    /// The output folder.
    pub out: PathBuf,
    /// The policy name, if not the task's.
    pub name: Option<String>,
    /// Everything else, with the name still to be filled in.
    pub plan: TrainingPlan,
}

fn observability(text: &str) -> Result<Observability, String> {
    match text {
        "partial" => Ok(Observability::Partial),
        "full" => Ok(Observability::Full),
        other => Err(format!(
            "--observability: `{other}` is neither partial nor full\n\n{USAGE}"
        )),
    }
}

impl TrainCli {
    /// Parses the arguments (without the program name).
    pub fn parse(args: &[String]) -> Result<Self, String> {
        let flags = Flags::parse(
            args,
            &[
                "--task",
                "--out",
                "--name",
                "--observability",
                "--random-episodes",
                "--greedy-episodes",
                "--epsilon",
                "--initial-steps",
                "--final-steps",
                "--particles",
                "--threads",
                "--seed",
                "--learning-rate",
                "--l2",
                "--reuse",
                "--failure-penalty",
                "--timeout-is-failure",
            ],
            USAGE,
        )?;
        let observability = observability(flags.text("--observability").unwrap_or("partial"))?;
        let mut dqn = DqnSettings::default();
        dqn.adam.learning_rate = flags.get("--learning-rate", dqn.adam.learning_rate)?;
        dqn.adam.l2 = flags.get("--l2", dqn.adam.l2)?;
        let plan = TrainingPlan {
            name: String::new(),
            random_episodes: flags.get("--random-episodes", 400)?,
            greedy_episodes: flags.get("--greedy-episodes", 200)?,
            greedy_epsilon: flags.get("--epsilon", 0.1)?,
            initial_steps: flags.get("--initial-steps", 20_000)?,
            final_steps: flags.get("--final-steps", 20_000)?,
            observability,
            runner: RunnerSettings {
                observability,
                estimator: estimator::EstimatorConfig {
                    particles: flags.get("--particles", 30)?,
                    ..Default::default()
                },
                rt: rt_loop::config::RtConfig::default(),
            },
            threads: flags.get("--threads", 2)?,
            seed: flags.get("--seed", 1)?,
            dqn,
            costs: crate::dataset::Costs {
                failure_penalty: flags.get("--failure-penalty", crate::train::FAILURE_PENALTY)?,
                timeout_is_failure: flags.get("--timeout-is-failure", false)?,
            },
            reuse: flags.optional("--reuse")?,
        };
        if !(0.0..=1.0).contains(&plan.greedy_epsilon) {
            return Err(format!(
                "--epsilon: {} is not in [0, 1]",
                plan.greedy_epsilon
            ));
        }
        if plan.runner.estimator.particles < 2 || plan.threads == 0 {
            return Err("--particles must be at least 2 and --threads at least 1".into());
        }
        Ok(Self {
            task: flags.required_path("--task")?,
            out: flags.required_path("--out")?,
            name: flags.text("--name").map(str::to_string),
            plan,
        })
    }
}
