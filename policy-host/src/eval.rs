//! The evaluation harness: a task, fixed seeds, and the methods of the paper's Tables I and II
//! side by side, written as a Markdown table.
//!
//! Evaluation seeds are `EVAL_SEED_BASE + i`; training draws its seeds through
//! [`crate::train::training_seeds`], a hash that does not produce these small numbers, so no
//! evaluation episode was seen in training.

use std::path::{Path, PathBuf};
use std::time::Instant;

use model::task::Task;

use crate::episode::script::{ResolvedScript, Script};
use crate::episode::{
    Episode, EpisodeError, EpisodeRunner, Observability, Outcome, RunnerSettings, TruthModel,
};
use crate::onnx::PolicyMetadata;
use crate::rollout::{ChooserSpec, run_episodes_with};
use crate::train::metadata;

/// The first evaluation seed.
pub const EVAL_SEED_BASE: u64 = 10_000_000;

/// The evaluation seeds: `count` of them from [`EVAL_SEED_BASE`] + `first`.
pub fn eval_seeds(first: usize, count: usize) -> Vec<u64> {
    let start = EVAL_SEED_BASE + first as u64;
    (0..count as u64).map(|i| start + i).collect()
}

/// One method of the comparison.
#[derive(Clone, Debug)]
pub enum Method {
    /// The proposed policy on the compressed belief.
    Proposed {
        /// Its ONNX file.
        policy: PathBuf,
    },
    /// A policy trained with full observability, fed the particles' Gaussian MLE.
    DqnMle {
        /// Its ONNX file.
        policy: PathBuf,
    },
    /// Uniformly random controller switching on the compressed belief.
    Random,
    /// A hand-written controller sequence at the heaviest mode: a diagnostic baseline, not one
    /// of the paper's (`crate::episode::script`).
    Scripted {
        /// The sequence.
        script: Script,
    },
    /// The proposed policy for the first decisions, then a hand-written sequence to the end
    /// (`crate::episode::script::Handover`): not one of the paper's methods.
    ProposedThenScript {
        /// The policy's ONNX file.
        policy: PathBuf,
        /// The sequence it hands over to.
        script: Script,
        /// Decisions the policy makes before the handover.
        after_decisions: u32,
    },
}

impl Method {
    /// The row label, as in the paper.
    pub fn label(&self) -> &'static str {
        match self {
            Self::Proposed { .. } => "proposed",
            Self::DqnMle { .. } => "DQN+MLE",
            Self::Random => "random controllers",
            Self::Scripted { .. } => "scripted sequence",
            Self::ProposedThenScript { .. } => "proposed then script",
        }
    }

    fn observability(&self) -> Observability {
        match self {
            Self::Proposed { .. }
            | Self::Random
            | Self::Scripted { .. }
            | Self::ProposedThenScript { .. } => Observability::Partial,
            Self::DqnMle { .. } => Observability::Mle,
        }
    }
}

/// What one method scored.
#[derive(Clone, Debug)]
pub struct MethodResult {
    /// Row label.
    pub label: &'static str,
    /// The policy file, if any.
    pub policy: Option<PathBuf>,
    /// The script, for the scripted sequence and the handover.
    pub script: Option<String>,
    /// The decisions the policy made before handing over to the script, for the handover.
    pub handover_after: Option<u32>,
    /// Episodes run.
    pub episodes: usize,
    /// Episodes that reached the goal.
    pub successes: usize,
    /// Mean time to goal of the successes (s).
    pub mean_cost_s: Option<f64>,
    /// Failures by kind: timeout, load limit, object lost.
    pub failures: [usize; 3],
    /// Wall time of the method's episodes (s).
    pub wall_s: f64,
}

impl MethodResult {
    /// Success rate in percent.
    pub fn success_percent(&self) -> f64 {
        100.0 * self.successes as f64 / self.episodes.max(1) as f64
    }
}

/// Settings of an evaluation.
#[derive(Clone, Debug)]
pub struct EvalPlan {
    /// Episodes per method.
    pub episodes: usize,
    /// Evaluation seeds skipped before the first episode (0: from [`EVAL_SEED_BASE`]), so that
    /// one evaluation can be split across runs or machines.
    pub first_episode: usize,
    /// The estimator's particles (the paper: 300).
    pub particles: usize,
    /// Worker threads.
    pub threads: usize,
    /// Seed of the random method's choices and the policies' exploration.
    pub seed: u64,
    /// Exploration ε of the policies (0: greedy).
    pub epsilon: f64,
    /// Each exploring choice is kept for up to this many decisions (1: a new choice at each).
    pub exploration_hold: u32,
    /// The greedy choice keeps the last controller unless another's Q-value is higher by this
    /// much (0: the plain argmax).
    pub switch_margin: f32,
    /// The simulated encoders' noise (deg), if not the task's encoder sigma.
    pub measurement_sigma_deg: Option<f64>,
    /// How the simulated world departs from the task file (the filter keeps the file's).
    pub truth: TruthModel,
    /// What the estimator changes of its defaults.
    pub filter: FilterOverrides,
    /// Record every particle at every decision in the episodes' traces.
    pub trace_particles: bool,
}

impl EvalPlan {
    /// The solver substeps the filter's worlds with the arm take on `task`.
    pub fn filter_substeps_for(&self, task: &Task) -> u32 {
        self.estimator_config()
            .solver_iterations
            .unwrap_or(task.physics.solver_iterations)
    }

    /// The estimator's configuration of the evaluation.
    pub fn estimator_config(&self) -> estimator::EstimatorConfig {
        self.filter.config(self.particles)
    }
}

/// What an evaluation or a training run changes of the estimator's defaults.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FilterOverrides {
    /// Solver substeps in the worlds with the arm.
    pub substeps: Option<u32>,
    /// Roughening bandwidth (`EstimatorConfig::roughening`).
    pub roughening: Option<f64>,
    /// Liu–West shrinkage before the jitter (`EstimatorConfig::roughening_shrinks`).
    pub roughening_shrinks: Option<bool>,
    /// How long a contact lasts before its copies are roughened
    /// (`EstimatorConfig::roughening_contact_wait_s`).
    pub roughening_contact_wait_s: Option<f64>,
    /// The lasting-inconsistency check (`EstimatorConfig::inconsistency_rise_chi2`).
    pub inconsistency_rise_chi2: Option<f64>,
}

impl FilterOverrides {
    /// The estimator's defaults with `particles` and these overrides.
    pub fn config(&self, particles: usize) -> estimator::EstimatorConfig {
        let defaults = estimator::EstimatorConfig::default();
        estimator::EstimatorConfig {
            particles,
            solver_iterations: self.substeps.or(defaults.solver_iterations),
            roughening: self.roughening.unwrap_or(defaults.roughening),
            roughening_shrinks: self
                .roughening_shrinks
                .unwrap_or(defaults.roughening_shrinks),
            roughening_contact_wait_s: self
                .roughening_contact_wait_s
                .unwrap_or(defaults.roughening_contact_wait_s),
            inconsistency_rise_chi2: self
                .inconsistency_rise_chi2
                .unwrap_or(defaults.inconsistency_rise_chi2),
            ..defaults
        }
    }
}

/// Runs `method` on the evaluation seeds; returns its scores and its episodes.
pub fn evaluate(
    task: &Task,
    method: &Method,
    plan: &EvalPlan,
) -> Result<(MethodResult, Vec<Episode>), EpisodeError> {
    evaluate_with(task, method, plan, &mut |_| Ok(()))
}

/// [`evaluate`], handing each episode to `on_episode` as it ends (see
/// [`crate::rollout::run_episodes_with`]).
pub fn evaluate_with(
    task: &Task,
    method: &Method,
    plan: &EvalPlan,
    on_episode: &mut dyn FnMut(&Episode) -> Result<(), String>,
) -> Result<(MethodResult, Vec<Episode>), EpisodeError> {
    let settings = RunnerSettings {
        observability: method.observability(),
        estimator: plan.estimator_config(),
        rt: rt_loop::config::RtConfig::default(),
        measurement_sigma_rad: plan.measurement_sigma_deg.map(f64::to_radians),
        truth: plan.truth,
        trace_particles: plan.trace_particles,
    };
    let runner = EpisodeRunner::new(task, settings.clone())?;
    let dt_s = task.physics.dt_s;
    let expected = metadata(task, &runner, method.observability());
    let seeds = eval_seeds(plan.first_episode, plan.episodes);
    let started = Instant::now();
    let resolved;
    let (spec, policy) = match method {
        Method::Proposed { policy } | Method::DqnMle { policy } => (
            policy_spec(policy, &expected, plan, None),
            Some(policy.clone()),
        ),
        Method::ProposedThenScript {
            policy,
            script,
            after_decisions,
        } => {
            resolved = ResolvedScript::new(script, task)?;
            let handover = Some((&resolved, *after_decisions));
            (
                policy_spec(policy, &expected, plan, handover),
                Some(policy.clone()),
            )
        }
        Method::Random => (
            ChooserSpec::Random {
                seed: plan.seed,
                hold_max: 1,
            },
            None,
        ),
        Method::Scripted { script } => {
            resolved = ResolvedScript::new(script, task)?;
            (ChooserSpec::Scripted { script: &resolved }, None)
        }
    };
    let episodes = run_episodes_with(
        task,
        &settings,
        &seeds,
        spec,
        plan.threads,
        method.label(),
        on_episode,
    )?;
    let mut result = summarise(
        method.label(),
        policy,
        &episodes,
        dt_s,
        started.elapsed().as_secs_f64(),
    );
    match method {
        Method::Scripted { script } => result.script = Some(script.to_string()),
        Method::ProposedThenScript {
            script,
            after_decisions,
            ..
        } => {
            result.script = Some(script.to_string());
            result.handover_after = Some(*after_decisions);
        }
        _ => {}
    }
    Ok((result, episodes))
}

/// A policy file's chooser with the plan's exploration, and a handover if any.
fn policy_spec<'a>(
    path: &'a Path,
    metadata: &'a PolicyMetadata,
    plan: &EvalPlan,
    handover: Option<(&'a ResolvedScript, u32)>,
) -> ChooserSpec<'a> {
    ChooserSpec::Policy {
        path,
        metadata,
        epsilon: plan.epsilon,
        hold_max: plan.exploration_hold,
        switch_margin: plan.switch_margin,
        seed: plan.seed,
        handover,
    }
}

fn summarise(
    label: &'static str,
    policy: Option<PathBuf>,
    episodes: &[Episode],
    dt_s: f64,
    wall_s: f64,
) -> MethodResult {
    let successes: Vec<&Episode> = episodes
        .iter()
        .filter(|e| e.outcome == Outcome::Success)
        .collect();
    let count = |o: Outcome| episodes.iter().filter(|e| e.outcome == o).count();
    let mean_cost_s = (!successes.is_empty()).then(|| {
        successes.iter().map(|e| e.duration_s(dt_s)).sum::<f64>() / successes.len() as f64
    });
    MethodResult {
        label,
        policy,
        script: None,
        handover_after: None,
        episodes: episodes.len(),
        successes: successes.len(),
        mean_cost_s,
        failures: [
            count(Outcome::Timeout),
            count(Outcome::LoadLimit),
            count(Outcome::ObjectLost),
        ],
        wall_s,
    }
}

/// The facts a table is printed with.
pub struct TableContext<'a> {
    /// The task file.
    pub task_file: &'a Path,
    /// The task.
    pub task: &'a Task,
    /// The plan.
    pub plan: &'a EvalPlan,
    /// A heading for the condition (for example "σ_nom = 1.0 deg").
    pub condition: String,
}

/// How the table names the exploration's hold: nothing for the plain ε-greedy choice.
fn hold_phrase(hold_max: u32) -> String {
    if hold_max > 1 {
        format!(", each random controller kept for 1..={hold_max} decisions")
    } else {
        String::new()
    }
}

fn margin_phrase(switch_margin: f32) -> String {
    if switch_margin > 0.0 {
        format!(", keeping the controller before unless another is better by {switch_margin} in Q")
    } else {
        String::new()
    }
}

/// What the filter's roughening does besides its bandwidth (decisions 0007 and 0019).
fn roughening_phrase(config: &estimator::EstimatorConfig) -> String {
    let shrinks = if config.roughening_shrinks {
        " with Liu–West shrinkage"
    } else {
        ""
    };
    let wait_s = config.roughening_contact_wait_s;
    let when = if wait_s.is_finite() {
        format!(", in contact after {wait_s} s")
    } else {
        ", once the arm is free".to_string()
    };
    format!("{shrinks}{when}")
}

/// How the filter's lasting-inconsistency check was set (decision 0018).
fn inconsistency_phrase(rise_chi2: f64) -> String {
    if rise_chi2.is_finite() {
        format!("re-seeding when the best χ² rises {rise_chi2} above its mean")
    } else {
        "no lasting-inconsistency check".to_string()
    }
}

/// The table's policy cell: the ONNX file, the script, or both with the decision of the handover.
fn policy_cell(r: &MethodResult) -> String {
    let file = r
        .policy
        .as_ref()
        .and_then(|p| p.file_name())
        .map(|p| format!("`{}`", p.to_string_lossy()));
    let script = r.script.as_ref().map(|s| format!("script `{s}`"));
    match (file, script, r.handover_after) {
        (Some(file), Some(script), Some(after)) => {
            format!("{file} for {after} decisions, then {script}")
        }
        (Some(file), _, _) => file,
        (None, Some(script), _) => script,
        (None, None, _) => "–".to_string(),
    }
}

/// The results as Markdown, in the layout of the paper's Tables I and II.
pub fn markdown(context: &TableContext, results: &[MethodResult]) -> String {
    let plan = context.plan;
    let mut out = format!(
        "## {} — {}\n\n{} episodes per method on seeds {}..={}, {} particles ({} solver substeps in \
         the filter's worlds with the arm, {} in the simulated truth; roughening {}{}; {}), {} \
         worker threads.\n\
         Policies choose ε-greedily with ε = {}{}{}; cost: mean time to goal of the successful \
         episodes.\n\n\
         | method | success | cost (s) | timeout | load limit | object lost | wall time (s) | policy |\n\
         |---|---|---|---|---|---|---|---|\n",
        context.task.name,
        context.condition,
        plan.episodes,
        EVAL_SEED_BASE + plan.first_episode as u64,
        EVAL_SEED_BASE + (plan.first_episode + plan.episodes).saturating_sub(1) as u64,
        plan.particles,
        plan.filter_substeps_for(context.task),
        context.task.physics.solver_iterations,
        plan.estimator_config().roughening,
        roughening_phrase(&plan.estimator_config()),
        inconsistency_phrase(plan.estimator_config().inconsistency_rise_chi2),
        plan.threads,
        plan.epsilon,
        hold_phrase(plan.exploration_hold),
        margin_phrase(plan.switch_margin),
    );
    for r in results {
        let cost = r.mean_cost_s.map_or("–".to_string(), |c| format!("{c:.1}"));
        let policy = policy_cell(r);
        out += &format!(
            "| {} | {:.1}% ({}/{}) | {cost} | {} | {} | {} | {:.0} | {policy} |\n",
            r.label,
            r.success_percent(),
            r.successes,
            r.episodes,
            r.failures[0],
            r.failures[1],
            r.failures[2],
            r.wall_s,
        );
    }
    out += &format!("\nTask file: `{}`.\n", context.task_file.display());
    out
}
