//! `proprio-train`: the two-step training scheme for one task.

use std::path::PathBuf;

use super::{Flags, checked_estimator};
use crate::dqn::DqnSettings;
use crate::episode::script::Script;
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
  --greedy-episodes N        episodes greedy in the network under training, all rounds [200]
  --greedy-rounds N          rounds of greedy episodes, each followed by training on all
                             data so far; 1 is the paper's scheme [1]
  --validation-episodes N    measure the final network on N episodes of training seeds and
                             export the best of it and the rounds' networks; 0 exports the
                             final network [0]
  --mirror-components BOOL   also train on each belief episode with its two components
                             swapped (the task does not depend on their order) [false]
  --script STEPS             a hand-written sequence whose episodes join the random ones in
                             the first data set (as for proprio-eval --script; decision 0020)
  --script-episodes N        how many, with --script [0]
  --epsilon X                exploration in the greedy episodes [0.1]
  --exploration-hold N       keep each random controller (random episodes, exploration) for
                             1..=N decisions, drawn uniformly; for controllers that need more
                             than one decision period to arrive [1: switch at each decision]
  --switch-margin Q          in the greedy and validation episodes, keep the controller chosen
                             before unless another's Q-value is higher by Q (hysteresis,
                             decision 0014) [0: the argmax]
  --initial-steps N          gradient steps on the random episodes [20000]
  --final-steps N            further gradient steps on both sets [20000]
  --particles N              the estimator's particles during training [30]
  --filter-substeps N        solver substeps of the estimator's worlds with the arm; the
                             simulated truth uses the task's [the estimator's default, 1]
  --roughening X             the filter's roughening bandwidth: resampled copies are jittered
                             by X times their mixture component's spread [the estimator's]
  --roughening-shrinks BOOL  pull each copy towards its component's mean first (Liu-West),
                             so the jitter keeps the component's spread [the estimator's]
  --roughening-contact-wait S
                             jitter copies whose arm has been in contact for S seconds too,
                             where that does not push the object into the arm; inf waits
                             for the arm to be free [the estimator's]
  --inconsistency-rise X     re-seed part of the filter's particles when the best particle's
                             chi^2, averaged over 2 s, rises X above its 60 s average; inf
                             turns the check off [the estimator's]
  --threads N                rollout worker threads [2]
  --seed N                   seed of everything [1]
  --encoder-sigma-scale X    multiply the task's encoder sigma, the filter's and the simulated
                             encoders' (2 for the paper's 2 sigma_nom), as proprio-eval's [1]
  --measurement-sigma-deg X  noise of the simulated encoders (deg); the filter still assumes
                             the task's encoder sigma [the task's encoder sigma]
  --learning-rate X          Adam's learning rate [1e-4]
  --l2 X                     L2 kernel regularisation, coupled into the gradient [0.01]
  --target-update N          gradient steps between copies into the target network [500]
  --huber-delta X            TD errors beyond this count linearly in the loss; inf is the
                             squared error [inf]
  --monte-carlo-mix X        weight β of each step's own discounted return in the target,
                             y = (1 − β) y_double-Q + β G; 0 is plain double Q-learning [0]
  --failure-penalty X        extra cost of a failure, in actions [50]
  --timeout-is-failure BOOL  a timeout ends the episode as a failure (terminal, penalised) [false]
  --bootstrap-at-switch BOOL bootstrap each step's value at the decision where the episode's
                             choice next changes, so that a run of one controller counts as
                             one action carried through; false is one-step Q-learning [false]
  --lost-penalty X           extra cost, in actions, of each decision after which the true
                             object lies more than --lost-sigma standard deviations from every
                             mode of the belief (the filter has lost it; the paper's proposed
                             penalty for starvation); needs episodes that kept the distance,
                             saved by this version [0]
  --lost-sigma X             the distance for --lost-penalty, in standard deviations [3]
  --reuse DIR                start from the rollouts a run saved in DIR: its random episodes
                             replace the random stage, its greedy episodes join the greedy
                             data, the rounds add --greedy-episodes more (0: only retrain);
                             repeat it to join several runs' rollouts, in the order given
                             (an episode seed in two of them is refused)
  --start-from FILE          train onward from this policy's network (NAME.onnx with its
                             golden file, for the same task and observability) instead of a
                             fresh one; with --random-episodes 0 --initial-steps 0 the first
                             round runs greedy in it as it is";

/// What the command line says.
pub struct TrainCli {
    /// The task file.
    pub task: PathBuf,
    /// The output folder.
    pub out: PathBuf,
    /// The policy name, if not the task's.
    pub name: Option<String>,
    /// Scale of the task's encoder sigma.
    pub encoder_sigma_scale: f64,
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
                "--greedy-rounds",
                "--mirror-components",
                "--validation-episodes",
                "--target-update",
                "--monte-carlo-mix",
                "--huber-delta",
                "--epsilon",
                "--exploration-hold",
                "--switch-margin",
                "--initial-steps",
                "--final-steps",
                "--particles",
                "--threads",
                "--seed",
                "--learning-rate",
                "--l2",
                "--reuse",
                "--encoder-sigma-scale",
                "--measurement-sigma-deg",
                "--failure-penalty",
                "--timeout-is-failure",
                "--filter-substeps",
                "--roughening",
                "--roughening-shrinks",
                "--roughening-contact-wait",
                "--inconsistency-rise",
                "--script",
                "--script-episodes",
                "--start-from",
                "--bootstrap-at-switch",
                "--lost-penalty",
                "--lost-sigma",
            ],
            USAGE,
        )?;
        let observability = observability(flags.text("--observability").unwrap_or("partial"))?;
        let mut dqn = DqnSettings::default();
        dqn.adam.learning_rate = flags.get("--learning-rate", dqn.adam.learning_rate)?;
        dqn.adam.l2 = flags.get("--l2", dqn.adam.l2)?;
        dqn.target_update_steps = flags.get("--target-update", dqn.target_update_steps)?;
        dqn.monte_carlo_mix = flags.fraction("--monte-carlo-mix", dqn.monte_carlo_mix)?;
        dqn.huber_delta = flags.get("--huber-delta", dqn.huber_delta)?;
        if dqn.huber_delta.is_nan() || dqn.huber_delta <= 0.0 {
            return Err(format!("--huber-delta: {} is not > 0", dqn.huber_delta));
        }
        let plan = TrainingPlan {
            name: String::new(),
            random_episodes: flags.get("--random-episodes", 400)?,
            greedy_episodes: flags.get("--greedy-episodes", 200)?,
            greedy_rounds: flags.get("--greedy-rounds", 1)?,
            mirror_components: flags.get("--mirror-components", false)?,
            validation_episodes: flags.get("--validation-episodes", 0)?,
            greedy_epsilon: flags.fraction("--epsilon", 0.1)?,
            exploration_hold: flags.get("--exploration-hold", 1)?,
            switch_margin: flags.switch_margin()?,
            initial_steps: flags.get("--initial-steps", 20_000)?,
            final_steps: flags.get("--final-steps", 20_000)?,
            observability,
            runner: RunnerSettings {
                observability,
                estimator: checked_estimator(
                    flags
                        .filter_overrides()?
                        .config(flags.get("--particles", 30)?),
                )?,
                rt: rt_loop::config::RtConfig::default(),
                measurement_sigma_rad: flags
                    .optional_sigma_deg("--measurement-sigma-deg")?
                    .map(f64::to_radians),
                truth: crate::episode::TruthModel::NOMINAL,
                trace_particles: false,
            },
            threads: flags.get("--threads", 2)?,
            seed: flags.get("--seed", 1)?,
            dqn,
            costs: crate::dataset::Costs {
                failure_penalty: flags.get("--failure-penalty", crate::train::FAILURE_PENALTY)?,
                timeout_is_failure: flags.get("--timeout-is-failure", false)?,
                gamma: dqn.gamma,
                bootstrap_at_switch: flags.get("--bootstrap-at-switch", false)?,
                lost_penalty: flags.get("--lost-penalty", 0.0)?,
                lost_sigma: flags.get("--lost-sigma", crate::dataset::LOST_SIGMA)?,
            },
            reuse: flags
                .all("--reuse")
                .into_iter()
                .map(PathBuf::from)
                .collect(),
            script: script(&flags)?,
            start_from: flags.optional("--start-from")?,
        };
        if plan.runner.estimator.particles < 2 || plan.threads == 0 {
            return Err("--particles must be at least 2 and --threads at least 1".into());
        }
        let costs = plan.costs;
        let valid = |x: f32, min_ok: fn(f32) -> bool| x.is_finite() && min_ok(x);
        if !valid(costs.lost_penalty, |p| p >= 0.0) || !valid(costs.lost_sigma, |s| s > 0.0) {
            return Err(
                "--lost-penalty must be finite and ≥ 0, --lost-sigma finite and > 0".into(),
            );
        }
        if plan.greedy_rounds == 0
            || plan.dqn.target_update_steps == 0
            || plan.exploration_hold == 0
        {
            return Err(
                "--greedy-rounds, --target-update and --exploration-hold must be at least 1".into(),
            );
        }
        Ok(Self {
            task: flags.required_path("--task")?,
            out: flags.required_path("--out")?,
            name: flags.text("--name").map(str::to_string),
            encoder_sigma_scale: flags.encoder_sigma_scale()?,
            plan,
        })
    }
}

/// `--script` with `--script-episodes`: both or neither.
fn script(flags: &Flags) -> Result<Option<(Script, usize)>, String> {
    let episodes: usize = flags.get("--script-episodes", 0)?;
    match (flags.text("--script"), episodes) {
        (None, 0) => Ok(None),
        (Some(text), n) if n > 0 => {
            let script = text.parse().map_err(|e| format!("--script: {e}"))?;
            Ok(Some((script, n)))
        }
        _ => Err("--script and --script-episodes N (N >= 1) go together".into()),
    }
}
