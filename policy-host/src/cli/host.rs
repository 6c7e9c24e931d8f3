//! `proprio-policy-host`: the process.

use std::path::PathBuf;

use super::Flags;
use crate::episode::script::Script;

/// Command-line help.
pub const USAGE: &str = "usage: proprio-policy-host --task FILE --policy FILE [options]

The high-level controller: at a fixed rate, the newest Belief goes through the policy network
(ONNX, under tract) and the controller with the highest Q-value is published as a
ControllerChoice. The model is checked against the task and its golden file at start.

options:
  --task FILE            task file (TOML), required
  --policy FILE          policy model (ONNX, with FILE's .golden.toml beside it), required
  --prefix NAME          service name prefix [proprio]
  --period-s X           time between decisions [0.5]
  --choices N            stop after N choices [run until SIGINT/SIGTERM]
  --output-dir DIR       folder for the inference-latency histogram [.]
  --epsilon X            exploration: a random controller with probability X at a decision,
                         as the shipped models were evaluated (policy-host/models/README.md) [0]
  --exploration-hold N   keep each random controller for 1..=N decisions, drawn uniformly
                         [1: a new choice at each decision]
  --switch-margin Q      keep the controller chosen before unless another's Q-value is higher
                         by Q (decisions saved) [0: the argmax]
  --seed N               seed of the exploration [1]
  --handover-script STEPS
                         after --handover-after decisions of an episode, choose by this
                         script instead of the network to the episode's end: steps `target
                         name:decisions`, repeated, each at the heaviest mode (for example
                         \"probe +y edge:5,probe +x edge:5,probe -x edge:5,insert:16\"); not
                         the paper's method (docs/decisions/0022-scripted-handover.md)
  --handover-after N     the network's decisions in each episode before the handover [60]";

/// What the command line says.
#[derive(Clone, Debug, PartialEq)]
pub struct HostCli {
    /// The task file.
    pub task: PathBuf,
    /// The model.
    pub policy: PathBuf,
    /// Service prefix.
    pub prefix: String,
    /// Decision period (ns).
    pub period_ns: u64,
    /// Stop after this many choices.
    pub max_choices: Option<u64>,
    /// Folder for the histogram.
    pub output_dir: PathBuf,
    /// Exploration ε.
    pub epsilon: f64,
    /// Longest hold of a random controller (decisions).
    pub exploration_hold: u32,
    /// Hysteresis of the greedy choice (Q-value units).
    pub switch_margin: f32,
    /// Seed of the exploration.
    pub seed: u64,
    /// The script the network hands over to, and after how many decisions of an episode.
    pub handover: Option<(Script, u32)>,
}

impl HostCli {
    /// Parses the arguments (without the program name).
    pub fn parse(args: &[String]) -> Result<Self, String> {
        let flags = Flags::parse(
            args,
            &[
                "--task",
                "--policy",
                "--prefix",
                "--period-s",
                "--choices",
                "--output-dir",
                "--epsilon",
                "--exploration-hold",
                "--switch-margin",
                "--seed",
                "--handover-script",
                "--handover-after",
            ],
            USAGE,
        )?;
        let period_s: f64 = flags.get("--period-s", 0.5)?;
        if !(period_s.is_finite() && (0.005..=60.0).contains(&period_s)) {
            return Err(format!("--period-s: {period_s} is not in [0.005, 60] s"));
        }
        let prefix = flags
            .text("--prefix")
            .unwrap_or(shm_types::DEFAULT_PREFIX)
            .to_string();
        shm_types::validate_prefix(&prefix).map_err(|e| format!("--prefix: {e}"))?;
        let epsilon: f64 = flags.fraction("--epsilon", 0.0)?;
        let exploration_hold: u32 = flags.get("--exploration-hold", 1)?;
        if exploration_hold == 0 {
            return Err("--exploration-hold must be at least 1".into());
        }
        let switch_margin = flags.switch_margin()?;
        Ok(Self {
            task: flags.required_path("--task")?,
            policy: flags.required_path("--policy")?,
            prefix,
            period_ns: (period_s * 1e9).round() as u64,
            max_choices: flags.optional("--choices")?,
            output_dir: flags.get("--output-dir", PathBuf::from("."))?,
            epsilon,
            exploration_hold,
            switch_margin,
            seed: flags.get("--seed", 1)?,
            handover: flags.handover()?,
        })
    }
}
