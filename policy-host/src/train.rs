//! The paper's two-step training scheme (V-A), all in lockstep simulation:
//!
//! 1. episodes with uniformly random controller choices; a first network trained on them;
//! 2. episodes greedy in that network; the final network trained on both sets, continuing
//!    from the first.
//!
//! Each episode draws its ground truth from the task's prior. The estimator runs with
//! `particles` (fewer than the deployed 300, to fit this machine); the evaluation uses 300.
//! The output folder receives the rollouts, the ONNX model with its golden file, the training
//! curve as a PNG and a Markdown report of the settings, times and losses.

use std::path::{Path, PathBuf};
use std::time::Instant;

use model::task::Task;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::dataset::{Costs, Rollouts, Transition, transitions};
use crate::dqn::{DqnSettings, Trainer, sample};
use crate::episode::{
    Episode, EpisodeError, EpisodeRunner, Observability, Outcome, RunnerSettings,
};
use crate::features::{BELIEF_LAYOUT, POINT_LAYOUT};
use crate::network::{Architecture, QNetwork};
use crate::onnx::{self, PolicyMetadata};
use crate::plot::{Chart, Scale, Series};
use crate::policy::{Golden, golden_path};
use crate::progress::Progress;
use crate::rollout::{ChooserSpec, run_episodes};

/// Settings of a training run.
#[derive(Clone, Debug)]
pub struct TrainingPlan {
    /// Name of the policy files (`NAME.onnx`).
    pub name: String,
    /// Episodes with random choices (the paper: 20,000).
    pub random_episodes: usize,
    /// Episodes greedy in the first network (the paper: 7,500).
    pub greedy_episodes: usize,
    /// Exploration in the greedy episodes.
    pub greedy_epsilon: f64,
    /// Gradient steps on the random episodes.
    pub initial_steps: u32,
    /// Further gradient steps on both sets.
    pub final_steps: u32,
    /// What the network sees: `Partial` for the proposed method, `Full` for DQN+MLE.
    pub observability: Observability,
    /// The runner's settings (the estimator's particle count among them).
    pub runner: RunnerSettings,
    /// Worker threads for the rollouts.
    pub threads: usize,
    /// Seed of everything: episodes, initialisation, batches.
    pub seed: u64,
    /// The learner.
    pub dqn: DqnSettings,
    /// What failures cost (a failure must not look like a cheap end).
    pub costs: Costs,
    /// Train on the rollouts an earlier run saved in this folder (`random.episodes`,
    /// `greedy.episodes`) instead of generating them.
    pub reuse: Option<PathBuf>,
}

/// What a training run did.
#[derive(Clone, Debug)]
pub struct TrainingReport {
    /// Success rate of the random episodes.
    pub random_success: f64,
    /// Success rate of the greedy episodes.
    pub greedy_success: f64,
    /// Transitions in the random and in both sets.
    pub transitions: (usize, usize),
    /// Random and greedy episodes trained on (run or reused).
    pub episodes: (usize, usize),
    /// Wall time of each part (s): random rollouts, first training, greedy rollouts, final
    /// training.
    pub wall_s: [f64; 4],
    /// Mean TD loss per window of gradient steps: (step, loss).
    pub curve: Vec<(f64, f64)>,
    /// Where the model was written.
    pub model: PathBuf,
}

/// Extra cost of a failure's last transition: 50 actions, half the longest episode.
pub const FAILURE_PENALTY: f32 = 50.0;

/// Gradient steps per point of the training curve.
const CURVE_WINDOW: u32 = 250;

/// Why training failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainingError {
    /// An episode could not run.
    #[error(transparent)]
    Episode(#[from] Box<EpisodeError>),
    /// A file could not be read or written.
    #[error("{path}: {reason}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
    /// Training diverged.
    #[error("training diverged: a parameter is no longer finite after {steps} steps")]
    Diverged {
        /// Gradient steps taken.
        steps: i32,
    },
}

fn write_error(path: &Path, e: impl std::fmt::Display) -> TrainingError {
    TrainingError::Write {
        path: path.into(),
        reason: e.to_string(),
    }
}

/// The seeds of a training stage: distinct from the evaluation's (see [`crate::eval`]).
pub fn training_seeds(seed: u64, stage: u64, count: usize) -> Vec<u64> {
    (0..count as u64)
        .map(|i| estimator::motion::mix(estimator::motion::mix(seed, stage), i))
        .collect()
}

impl From<EpisodeError> for TrainingError {
    fn from(e: EpisodeError) -> Self {
        Self::Episode(Box::new(e))
    }
}

/// Runs the whole scheme for `task`, writing into `out`.
pub fn train(
    task: &Task,
    plan: &TrainingPlan,
    out: &Path,
) -> Result<(QNetwork, TrainingReport), TrainingError> {
    std::fs::create_dir_all(out).map_err(|e| write_error(out, e))?;
    let runner = EpisodeRunner::new(task, plan.runner.clone())?;
    let (inputs, actions) = (runner.feature_len(), runner.n_controllers());
    let metadata = metadata(task, &runner, plan.observability);
    let mut rng = ChaCha8Rng::seed_from_u64(plan.seed);
    let mut wall_s = [0.0; 4];

    let clock = Instant::now();
    let spec = ChooserSpec::Random { seed: plan.seed };
    let random = stage_rollouts(task, plan, out, Stage::RANDOM, spec, (inputs, actions))?;
    wall_s[0] = clock.elapsed().as_secs_f64();

    let clock = Instant::now();
    let architecture = Architecture::paper(inputs, actions);
    let mut trainer = Trainer::new(architecture, plan.dqn, &mut rng);
    let mut curve = Vec::new();
    let random_set: Vec<Transition> = random
        .iter()
        .flat_map(|e| transitions(e, plan.costs))
        .collect();
    fit(
        &mut trainer,
        &random_set,
        plan.initial_steps,
        &mut rng,
        &mut curve,
        "training on random episodes",
    )?;
    wall_s[1] = clock.elapsed().as_secs_f64();

    let clock = Instant::now();
    let spec = ChooserSpec::Greedy {
        network: &trainer.online,
        epsilon: plan.greedy_epsilon,
        seed: plan.seed,
    };
    let greedy = stage_rollouts(task, plan, out, Stage::GREEDY, spec, (inputs, actions))?;
    wall_s[2] = clock.elapsed().as_secs_f64();

    let clock = Instant::now();
    let both: Vec<Transition> = random
        .iter()
        .chain(&greedy)
        .flat_map(|e| transitions(e, plan.costs))
        .collect();
    fit(
        &mut trainer,
        &both,
        plan.final_steps,
        &mut rng,
        &mut curve,
        "training on both sets",
    )?;
    wall_s[3] = clock.elapsed().as_secs_f64();

    let model = export(out, &plan.name, &trainer.online, &metadata, &both)?;
    plot_curve(out, &plan.name, &curve, plan.initial_steps)?;
    let report = TrainingReport {
        random_success: success_rate(&random),
        greedy_success: success_rate(&greedy),
        transitions: (random_set.len(), both.len()),
        episodes: (random.len(), greedy.len()),
        wall_s,
        curve,
        model,
    };
    Ok((trainer.online, report))
}

/// The metadata of a policy for `task` as `runner` observes it.
pub fn metadata(
    task: &Task,
    runner: &EpisodeRunner,
    observability: Observability,
) -> PolicyMetadata {
    let layout = runner.layout();
    PolicyMetadata {
        task: task.name.clone(),
        layout: match observability {
            Observability::Partial => BELIEF_LAYOUT,
            Observability::Full | Observability::Mle => POINT_LAYOUT,
        }
        .into(),
        n_joints: layout.n_joints,
        n_components: layout.n_components,
        n_controllers: runner.n_controllers(),
    }
}

fn success_rate(episodes: &[Episode]) -> f64 {
    let n = episodes
        .iter()
        .filter(|e| e.outcome == Outcome::Success)
        .count();
    n as f64 / episodes.len().max(1) as f64
}

fn save(
    out: &Path,
    stage: &str,
    feature_len: usize,
    n_controllers: usize,
    episodes: &[Episode],
) -> Result<(), TrainingError> {
    let rollouts = Rollouts {
        feature_len,
        n_controllers,
        episodes: episodes.to_vec(),
    };
    let path = out.join(format!("{stage}.episodes"));
    rollouts.save(&path).map_err(|e| write_error(&path, e))
}

/// A rollout stage of the scheme: its file name, its seed stream and its progress label.
#[derive(Clone, Copy)]
struct Stage {
    name: &'static str,
    seed_stream: u64,
    label: &'static str,
    count: fn(&TrainingPlan) -> usize,
}

impl Stage {
    const RANDOM: Self = Self {
        name: "random",
        seed_stream: 1,
        label: "random episodes",
        count: |plan| plan.random_episodes,
    };
    const GREEDY: Self = Self {
        name: "greedy",
        seed_stream: 2,
        label: "greedy episodes",
        count: |plan| plan.greedy_episodes,
    };
}

/// The episodes of `stage`: loaded from the plan's `reuse` folder, or run with `spec`; saved
/// into `out` either way. `shape` is (features, controllers).
fn stage_rollouts(
    task: &Task,
    plan: &TrainingPlan,
    out: &Path,
    stage: Stage,
    spec: ChooserSpec,
    shape: (usize, usize),
) -> Result<Vec<Episode>, TrainingError> {
    let episodes = match &plan.reuse {
        Some(dir) => load(dir, stage.name, shape.0, shape.1)?,
        None => {
            let seeds = training_seeds(plan.seed, stage.seed_stream, (stage.count)(plan));
            run_episodes(task, &plan.runner, &seeds, spec, plan.threads, stage.label)?
        }
    };
    save(out, stage.name, shape.0, shape.1, &episodes)?;
    Ok(episodes)
}

/// The rollouts of `stage` saved in `dir`, which must have the shapes of this task.
fn load(
    dir: &Path,
    stage: &str,
    feature_len: usize,
    n_controllers: usize,
) -> Result<Vec<Episode>, TrainingError> {
    let path = dir.join(format!("{stage}.episodes"));
    let rollouts = Rollouts::load(&path).map_err(|e| write_error(&path, e))?;
    if (rollouts.feature_len, rollouts.n_controllers) != (feature_len, n_controllers) {
        let found = (rollouts.feature_len, rollouts.n_controllers);
        let reason = format!(
            "{found:?} features and controllers, this task needs ({feature_len}, {n_controllers})"
        );
        return Err(write_error(&path, reason));
    }
    Ok(rollouts.episodes)
}

/// `steps` gradient steps on batches drawn from `set`, recording the curve.
fn fit(
    trainer: &mut Trainer,
    set: &[Transition],
    steps: u32,
    rng: &mut ChaCha8Rng,
    curve: &mut Vec<(f64, f64)>,
    label: &str,
) -> Result<(), TrainingError> {
    if set.is_empty() {
        return Ok(());
    }
    let mut progress = Progress::new(label, steps as usize);
    let mut window = 0.0f64;
    for k in 1..=steps {
        let batch = sample(set, trainer.batch(), rng);
        window += trainer.step(&batch) as f64;
        if k % CURVE_WINDOW == 0 {
            if !trainer.online.is_finite() {
                return Err(TrainingError::Diverged {
                    steps: trainer.steps(),
                });
            }
            let mean = window / CURVE_WINDOW as f64;
            curve.push((trainer.steps() as f64, mean));
            progress.show(k as usize, &format!("TD loss {mean:.4}"));
            window = 0.0;
        }
    }
    let last = curve.last().map_or(f64::NAN, |p| p.1);
    progress.finish(steps as usize, &format!("TD loss {last:.4}"));
    Ok(())
}

/// Writes `NAME.onnx` and its golden file (the first observation of `set` and the network's
/// Q-values for it).
pub fn export(
    out: &Path,
    name: &str,
    network: &QNetwork,
    metadata: &PolicyMetadata,
    set: &[Transition],
) -> Result<PathBuf, TrainingError> {
    let path = out.join(format!("{name}.onnx"));
    std::fs::write(&path, onnx::to_bytes(network, metadata)).map_err(|e| write_error(&path, e))?;
    let input = set.first().map_or_else(
        || vec![0.0; network.architecture.inputs],
        |t| t.observation.to_vec(),
    );
    let golden = Golden {
        output: network.q_values_one(&input),
        input,
        tolerance: 1e-3,
    };
    let golden_file = golden_path(&path);
    let text = toml::to_string(&golden).map_err(|e| write_error(&golden_file, e))?;
    std::fs::write(&golden_file, text).map_err(|e| write_error(&golden_file, e))?;
    Ok(path)
}

fn plot_curve(
    out: &Path,
    name: &str,
    curve: &[(f64, f64)],
    initial_steps: u32,
) -> Result<(), TrainingError> {
    let split = initial_steps as f64;
    let chart = Chart {
        title: format!("{name}: TD loss"),
        x_label: "gradient step".into(),
        y_label: format!("Huber TD loss, mean of {CURVE_WINDOW} steps"),
        x_scale: Scale::Linear,
        y_scale: Scale::Log,
        series: vec![
            Series {
                name: "on random episodes".into(),
                points: curve.iter().copied().filter(|p| p.0 <= split).collect(),
            },
            Series {
                name: "on random and greedy episodes".into(),
                points: curve.iter().copied().filter(|p| p.0 > split).collect(),
            },
        ],
    };
    let path = out.join(format!("{name}.training.png"));
    chart.save(&path).map_err(|e| write_error(&path, e))
}

/// The run as Markdown: settings, outcome, wall times and the loss at the end of each stage.
pub fn report_markdown(task_file: &Path, plan: &TrainingPlan, report: &TrainingReport) -> String {
    let loss_at = |step: f64| {
        report
            .curve
            .iter()
            .rev()
            .find(|p| p.0 <= step)
            .map_or("–".to_string(), |p| format!("{:.4}", p.1))
    };
    let first_loss = report
        .curve
        .first()
        .map_or("–".to_string(), |p| format!("{:.4}", p.1));
    let [random_s, first_s, greedy_s, final_s] = report.wall_s;
    let total_s: f64 = report.wall_s.iter().sum();
    let timeouts = if plan.costs.timeout_is_failure {
        " (timeouts count as failures)"
    } else {
        ""
    };
    let penalty = format!("{}{timeouts}", plan.costs.failure_penalty);
    format!(
        "# Training `{name}`\n\n\
         Task file `{task}`, observability {obs:?}, seed {seed}.\n\n\
         | setting | value |\n|---|---|\n\
         | random episodes | {re} |\n| greedy episodes (ε = {eps}) | {ge} |\n\
         | gradient steps (first, final) | {is}, {fs} |\n| batch | {batch} |\n\
         | γ | {gamma} |\n| Adam learning rate | {lr:e} |\n| L2 (coupled) | {l2} |\n\
         | target network copy every | {target} steps |\n| failure penalty | {penalty} |\n\
         | particles in training | {particles} |\n| rollout threads | {threads} |\n\n\
         | stage | wall time (s) | result |\n|---|---|---|\n\
         | random episodes | {random_s:.0} | success {rs:.1}% |\n\
         | first training | {first_s:.0} | TD loss {l0} → {l1} |\n\
         | greedy episodes | {greedy_s:.0} | success {gs:.1}% |\n\
         | final training | {final_s:.0} | TD loss → {l2_loss} |\n\
         | **total** | **{total_s:.0}** | {tr} + {tg} transitions |\n\n\
         ![training curve]({name}.training.png)\n",
        name = plan.name,
        task = task_file.display(),
        obs = plan.observability,
        seed = plan.seed,
        re = report.episodes.0,
        ge = report.episodes.1,
        eps = plan.greedy_epsilon,
        is = plan.initial_steps,
        fs = plan.final_steps,
        batch = plan.dqn.batch,
        gamma = plan.dqn.gamma,
        lr = plan.dqn.adam.learning_rate,
        l2 = plan.dqn.adam.l2,
        target = plan.dqn.target_update_steps,
        penalty = penalty,
        particles = plan.runner.estimator.particles,
        threads = plan.threads,
        rs = 100.0 * report.random_success,
        gs = 100.0 * report.greedy_success,
        l0 = first_loss,
        l1 = loss_at(plan.initial_steps as f64),
        l2_loss = loss_at(f64::INFINITY),
        tr = report.transitions.0,
        tg = report.transitions.1 - report.transitions.0,
    )
}
