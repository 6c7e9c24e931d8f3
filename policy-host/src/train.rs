//! The paper's two-step training scheme (V-A), all in lockstep simulation:
//!
//! 1. episodes with uniformly random controller choices; a first network trained on them;
//! 2. episodes greedy in that network; the final network trained on both sets, continuing
//!    from the first.
//!
//! The greedy episodes may come in rounds (`greedy_rounds`): each round runs greedy in the
//! network as it is, then trains on everything so far. With one round this is the paper's
//! scheme; more rounds bring the data closer to what the network does, so that an action it
//! overvalues on the random data is tried and corrected (offline Q-learning on few episodes
//! otherwise settles on such actions). The episodes may also be used in both component orders
//! ([`crate::augment`]).
//!
//! Each episode draws its ground truth from the task's prior. The estimator runs with
//! `particles` (fewer than the deployed 300, to fit this machine); the evaluation states its own.
//! The output folder receives the rollouts, the ONNX model with its golden file, the training
//! curve as a PNG and a Markdown report of the settings, times and losses.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use model::task::Task;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::augment::ComponentShape;
use crate::dataset::{Costs, Rollouts, Transition, transitions};
use crate::dqn::{DqnSettings, Trainer, sample};
use crate::episode::script::{ResolvedScript, Script};
use crate::episode::{
    Episode, EpisodeError, EpisodeRunner, Observability, Outcome, RunnerSettings,
};
use crate::features::{BELIEF_LAYOUT, POINT_LAYOUT};
use crate::network::{Architecture, QNetwork};
use crate::onnx::{self, PolicyMetadata};
use crate::plot::{Chart, Scale, Series};
use crate::policy::{Golden, PolicyError, golden_path, load_network};
use crate::progress::Progress;
use crate::rollout::{ChooserSpec, run_episodes};

/// Settings of a training run.
#[derive(Clone, Debug)]
pub struct TrainingPlan {
    /// Name of the policy files (`NAME.onnx`).
    pub name: String,
    /// Episodes with random choices (the paper: 20,000).
    pub random_episodes: usize,
    /// Episodes greedy in the network under training (the paper: 7,500), in all rounds.
    pub greedy_episodes: usize,
    /// Rounds the greedy episodes are split into, each followed by training on all data so
    /// far (the paper: 1).
    pub greedy_rounds: usize,
    /// Train on every belief episode in both component orders as well.
    pub mirror_components: bool,
    /// Episodes (training seeds) that measure the final network with the rounds' exploration;
    /// with any, the network exported is the best of those the rounds and this measured. 0
    /// exports the final network unmeasured (the paper's scheme).
    pub validation_episodes: usize,
    /// Exploration in the greedy episodes.
    pub greedy_epsilon: f64,
    /// Each random controller, in the random episodes and the greedy episodes' exploration, is
    /// kept for a uniformly drawn 1..=this many decisions (1: the paper's switching at every
    /// decision). See `episode::chooser::RandomChooser`.
    pub exploration_hold: u32,
    /// The greedy and validation episodes' hysteresis (decision 0014): the greedy choice keeps
    /// the controller chosen before unless another's Q-value is higher by this; 0 is the plain
    /// argmax.
    pub switch_margin: f32,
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
    /// Start from the rollouts earlier runs saved in these folders (none: run every stage):
    /// their `random.episodes` replace the random stage, their `greedy.episodes` (where there
    /// are any) join the greedy data, and the greedy rounds add `greedy_episodes` more (none
    /// to only retrain). With a script their `scripted.episodes` replace the scripted stage.
    /// Each stage joins the folders' episodes in the order of the folders; an episode seed
    /// that two of them hold is refused, since it would count one episode twice.
    pub reuse: Vec<PathBuf>,
    /// A hand-written sequence (`crate::episode::script`) and how many of its episodes join
    /// the random ones in the first data set: demonstrations of a way of probing, from which an
    /// off-policy learner can take the values of actions that random switching rarely carries
    /// through (decision 0020). `None` is the paper's scheme.
    pub script: Option<(Script, usize)>,
    /// A policy file (`NAME.onnx` with its golden file) whose network the training starts
    /// from instead of a freshly initialised one: more of the scheme's rounds for a network
    /// trained before, on the task as it is now. `None` is the paper's scheme.
    pub start_from: Option<PathBuf>,
}

/// What a training run did.
#[derive(Clone, Debug)]
pub struct TrainingReport {
    /// Success rate of the random episodes.
    pub random_success: f64,
    /// Success rate of the greedy episodes of each round.
    pub greedy_success: Vec<f64>,
    /// Success rate of the final network on the validation episodes, if any ran.
    pub validation_success: Option<f64>,
    /// Which network was exported when validation chose: the index of its round (the number
    /// of rounds for the final network).
    pub chosen: Option<usize>,
    /// Transitions in the random and in both sets.
    pub transitions: (usize, usize),
    /// Random and greedy episodes trained on (run or reused).
    pub episodes: (usize, usize),
    /// Of those, the random and greedy episodes reused from an earlier run's folder.
    pub reused: (usize, usize),
    /// Wall time of each part (s): random rollouts, first training, greedy rollouts (all
    /// rounds), training after them.
    pub wall_s: [f64; 4],
    /// Mean TD loss per window of gradient steps: (step, loss).
    pub curve: Vec<(f64, f64)>,
    /// Where the model was written.
    pub model: PathBuf,
    /// The scripted episodes, if the plan had a script.
    pub scripted: Option<ScriptedStage>,
}

/// What the scripted stage ran.
#[derive(Clone, Copy, Debug)]
pub struct ScriptedStage {
    /// Episodes (run or reused).
    pub episodes: usize,
    /// Their success rate.
    pub success: f64,
    /// Their wall time (s).
    pub wall_s: f64,
}

/// Extra cost of a failure's last transition: 50 actions, half the longest episode.
pub const FAILURE_PENALTY: f32 = 50.0;

/// The seed stream of the validation episodes (random 1, greedy 2).
const VALIDATION_SEED_STREAM: u64 = 3;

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
    /// The policy to start from cannot be used.
    #[error("the policy to start from: {0}")]
    StartFrom(#[from] PolicyError),
    /// Two reused folders hold the same episode (runs with the same seed share their seeds).
    #[error(
        "episode seed {seed} is in the {stage} episodes of both {} and {}: \
         reusing it twice would count that episode twice",
        first.display(),
        second.display()
    )]
    DuplicateEpisode {
        /// The episode's seed.
        seed: u64,
        /// The stage (`random`, `greedy`, `scripted`).
        stage: &'static str,
        /// The folder read first.
        first: PathBuf,
        /// The folder that has it again.
        second: PathBuf,
    },
    /// A lost truth's penalty was asked for on reused episodes that do not keep the distance.
    #[error(
        "{count} of the reused {stage} episodes keep no truth distances (saved before they \
         were kept): --lost-penalty needs rollouts saved by this version"
    )]
    NoTruthDistances {
        /// The stage (`random`, `greedy`, `scripted`).
        stage: &'static str,
        /// How many of its episodes lack them.
        count: usize,
    },
    /// Training diverged.
    #[error("training diverged after {steps} steps: {what}")]
    Diverged {
        /// Gradient steps taken.
        steps: i32,
        /// What shows it.
        what: String,
    },
}

/// The training report's line on the lost truth's penalty.
fn lost_note(costs: Costs) -> String {
    match costs.lost_penalty {
        0.0 => "none (the paper's costs)".to_string(),
        p => format!("{p} (beyond {} σ of every mode)", costs.lost_sigma),
    }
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
    let mut run = Run::new(task, plan, out)?;
    let (random, scripted) = run.random_stage()?;
    let mut greedy = run.reused_greedy()?;
    run.first_fit_on_reused(&random, &greedy)?;
    let reused_random = if !plan.reuse.is_empty() {
        random.len() - scripted.map_or(0, |s| s.episodes)
    } else {
        0
    };
    let reused = (reused_random, greedy.len());
    let (greedy_success, candidates) = run.greedy_rounds(&random, &mut greedy)?;
    let (network, chosen, validation) = run.choose(candidates)?;
    let all: Vec<Episode> = random.iter().chain(&greedy).cloned().collect();
    let both = TrainingData::new(&all, None);
    let both = both.transitions(plan.costs);
    let model = export(out, &plan.name, &network, &run.metadata, &both)?;
    plot_curve(out, &plan.name, &run.curve, plan.initial_steps)?;
    let report = TrainingReport {
        random_success: run.random_success,
        greedy_success,
        validation_success: validation,
        chosen,
        transitions: (run.random_transitions, both.len()),
        episodes: (random.len(), greedy.len()),
        reused,
        wall_s: run.wall_s,
        curve: run.curve,
        model,
        scripted,
    };
    Ok((network, report))
}

/// Networks the export may choose from, each with its measured success rate.
type Candidates = Vec<(f64, QNetwork)>;

/// One training run's state: the learner, its curve and the wall time of each part.
struct Run<'a> {
    task: &'a Task,
    plan: &'a TrainingPlan,
    out: &'a Path,
    /// (features, controllers).
    shape: (usize, usize),
    metadata: PolicyMetadata,
    mirror: Option<ComponentShape>,
    loss_bound: f64,
    rng: ChaCha8Rng,
    trainer: Trainer,
    curve: Vec<(f64, f64)>,
    /// Transitions in the first data set as it ran (the random and any scripted episodes).
    random_transitions: usize,
    /// Success rate of the random episodes.
    random_success: f64,
    /// See [`TrainingReport::wall_s`].
    wall_s: [f64; 4],
}

impl<'a> Run<'a> {
    fn new(task: &'a Task, plan: &'a TrainingPlan, out: &'a Path) -> Result<Self, TrainingError> {
        let runner = EpisodeRunner::new(task, plan.runner.clone())?;
        let shape = (runner.feature_len(), runner.n_controllers());
        let mut rng = ChaCha8Rng::seed_from_u64(plan.seed);
        let metadata = metadata(task, &runner, plan.observability);
        let trainer = match &plan.start_from {
            Some(path) => Trainer::from_network(load_network(path, &metadata)?, plan.dqn),
            None => Trainer::new(Architecture::paper(shape.0, shape.1), plan.dqn, &mut rng),
        };
        Ok(Self {
            task,
            plan,
            out,
            shape,
            metadata,
            mirror: mirror_shape(plan, &runner),
            loss_bound: loss_bound(&plan.dqn, plan.costs),
            rng,
            trainer,
            curve: Vec::new(),
            random_transitions: 0,
            random_success: 0.0,
            wall_s: [0.0; 4],
        })
    }

    /// Step 1: the random episodes (run or reused), the scripted ones if the plan has a
    /// script, and the first network trained on them. Returns the first data set, the random
    /// episodes first, and what the scripted stage ran.
    fn random_stage(&mut self) -> Result<(Vec<Episode>, Option<ScriptedStage>), TrainingError> {
        let clock = Instant::now();
        let spec = ChooserSpec::Random {
            seed: self.plan.seed,
            hold_max: self.plan.exploration_hold,
        };
        let mut first = stage_rollouts(
            self.task,
            self.plan,
            self.out,
            Stage::RANDOM,
            spec,
            self.shape,
        )?;
        self.wall_s[0] = clock.elapsed().as_secs_f64();
        self.random_success = success_rate(&first);
        let scripted = self.scripted_stage(&mut first)?;

        let clock = Instant::now();
        let data = TrainingData::new(&first, self.mirror);
        self.random_transitions = data.original_transitions(self.plan.costs);
        let set = data.transitions(self.plan.costs);
        let steps = self.plan.initial_steps;
        self.fit(&set, steps, "training on the first data set")?;
        self.wall_s[1] = clock.elapsed().as_secs_f64();
        Ok((first, scripted))
    }

    /// The plan's scripted episodes (run or reused), appended to `first`.
    fn scripted_stage(
        &mut self,
        first: &mut Vec<Episode>,
    ) -> Result<Option<ScriptedStage>, TrainingError> {
        let Some((script, count)) = &self.plan.script else {
            return Ok(None);
        };
        if *count == 0 {
            return Ok(None);
        }
        let clock = Instant::now();
        let resolved = ResolvedScript::new(script, self.task).map_err(EpisodeError::from)?;
        let spec = ChooserSpec::Scripted { script: &resolved };
        let episodes = stage_rollouts(
            self.task,
            self.plan,
            self.out,
            Stage::SCRIPTED,
            spec,
            self.shape,
        )?;
        let stage = ScriptedStage {
            episodes: episodes.len(),
            success: success_rate(&episodes),
            wall_s: clock.elapsed().as_secs_f64(),
        };
        first.extend(episodes);
        Ok(Some(stage))
    }

    /// With reused greedy episodes, the first network goes on to learn from them as well
    /// (the plan's initial steps again), so that the first new round acts on everything
    /// already known instead of on the random episodes alone.
    fn first_fit_on_reused(
        &mut self,
        random: &[Episode],
        greedy: &[Episode],
    ) -> Result<(), TrainingError> {
        if greedy.is_empty() {
            return Ok(());
        }
        let steps = self.plan.initial_steps;
        let label = "training on the reused greedy";
        self.wall_s[1] += self.fit_all(random, greedy, steps, label)?;
        Ok(())
    }

    /// The greedy episodes of the reused folders that have any.
    fn reused_greedy(&self) -> Result<Vec<Episode>, TrainingError> {
        let dirs = self
            .plan
            .reuse
            .iter()
            .filter(|dir| dir.join(Stage::GREEDY.file()).exists());
        load_joined(dirs, Stage::GREEDY.name, self.shape)
    }

    /// Step 2, in the plan's rounds: greedy episodes into `greedy`, then training on all so
    /// far. Returns each round's success rate, and the networks the rounds ran with it.
    fn greedy_rounds(
        &mut self,
        random: &[Episode],
        greedy: &mut Vec<Episode>,
    ) -> Result<(Vec<f64>, Candidates), TrainingError> {
        let rounds = greedy_rounds(self.plan, greedy.len());
        let (mut success, mut candidates) = (Vec::new(), Vec::new());
        for (round, seeds) in rounds.iter().enumerate() {
            let label = format!("round {}/{}", round + 1, rounds.len());
            if let Some(rate) = self.greedy_round(seeds, &label, greedy)? {
                success.push(rate);
                candidates.push((rate, self.trainer.online.clone()));
            }
            let steps = round_steps(self.plan.final_steps, rounds.len(), round);
            self.wall_s[3] +=
                self.fit_all(random, greedy, steps, &format!("training after {label}"))?;
        }
        Ok((success, candidates))
    }

    /// The network to export: the final one, or with validation episodes the best of it and
    /// the rounds' `candidates`. Returns it, the index chosen and the validation success.
    fn choose(
        &mut self,
        mut candidates: Candidates,
    ) -> Result<(QNetwork, Option<usize>, Option<f64>), TrainingError> {
        let validation = self.validate()?;
        let Some(success) = validation else {
            return Ok((self.trainer.online.clone(), None, None));
        };
        candidates.push((success, self.trainer.online.clone()));
        let (network, chosen) = best_of(candidates);
        Ok((network, chosen, validation))
    }

    /// Runs the greedy episodes on `seeds` (if any) into `greedy` and saves them all; returns
    /// their success rate.
    fn greedy_round(
        &mut self,
        seeds: &[u64],
        label: &str,
        greedy: &mut Vec<Episode>,
    ) -> Result<Option<f64>, TrainingError> {
        let clock = Instant::now();
        let mut success = None;
        if !seeds.is_empty() {
            let label = format!("greedy {label}");
            let online = &self.trainer.online;
            let episodes = greedy_episodes(self.task, self.plan, online, seeds, &label)?;
            success = Some(success_rate(&episodes));
            greedy.extend(episodes);
        }
        save(
            self.out,
            Stage::GREEDY.name,
            self.shape.0,
            self.shape.1,
            greedy,
        )?;
        self.wall_s[2] += clock.elapsed().as_secs_f64();
        Ok(success)
    }

    /// `steps` gradient steps on the random and greedy episodes together; returns the wall
    /// time it took (s).
    fn fit_all(
        &mut self,
        random: &[Episode],
        greedy: &[Episode],
        steps: u32,
        label: &str,
    ) -> Result<f64, TrainingError> {
        let clock = Instant::now();
        let all: Vec<Episode> = random.iter().chain(greedy).cloned().collect();
        let data = TrainingData::new(&all, self.mirror);
        self.fit(&data.transitions(self.plan.costs), steps, label)?;
        Ok(clock.elapsed().as_secs_f64())
    }

    fn fit(&mut self, set: &[Transition], steps: u32, label: &str) -> Result<(), TrainingError> {
        let (rng, curve) = (&mut self.rng, &mut self.curve);
        fit(
            &mut self.trainer,
            set,
            steps,
            rng,
            curve,
            label,
            self.loss_bound,
        )
    }

    /// The final network's success on the validation episodes, if the plan has any.
    fn validate(&mut self) -> Result<Option<f64>, TrainingError> {
        let clock = Instant::now();
        let success = validate(self.task, self.plan, &self.trainer.online)?;
        self.wall_s[2] += clock.elapsed().as_secs_f64();
        Ok(success)
    }
}

/// Episodes on `seeds` greedy in `network`, with the plan's exploration.
fn greedy_episodes(
    task: &Task,
    plan: &TrainingPlan,
    network: &QNetwork,
    seeds: &[u64],
    label: &str,
) -> Result<Vec<Episode>, TrainingError> {
    let spec = ChooserSpec::Greedy {
        network,
        epsilon: plan.greedy_epsilon,
        hold_max: plan.exploration_hold,
        switch_margin: plan.switch_margin,
        seed: plan.seed,
    };
    Ok(run_episodes(
        task,
        &plan.runner,
        seeds,
        spec,
        plan.threads,
        label,
    )?)
}

/// The success rate of the final network on the plan's validation episodes (training seeds
/// of their own, never the evaluation's), if it has any.
fn validate(
    task: &Task,
    plan: &TrainingPlan,
    network: &QNetwork,
) -> Result<Option<f64>, TrainingError> {
    if plan.validation_episodes == 0 {
        return Ok(None);
    }
    let seeds = training_seeds(plan.seed, VALIDATION_SEED_STREAM, plan.validation_episodes);
    let episodes = greedy_episodes(task, plan, network, &seeds, "validating the final network")?;
    Ok(Some(success_rate(&episodes)))
}

/// The network of the highest success rate (the later of equals), and its index among the
/// candidates: the networks of each greedy round, then the final one.
fn best_of(candidates: Candidates) -> (QNetwork, Option<usize>) {
    let mut best: Option<(usize, f64, QNetwork)> = None;
    for (i, (success, network)) in candidates.into_iter().enumerate() {
        if best.as_ref().is_none_or(|(_, s, _)| success >= *s) {
            best = Some((i, success, network));
        }
    }
    let (index, _, network) = best.expect("the final network is always a candidate");
    (network, Some(index))
}

/// The episodes trained on: as they ran, and in the other component order if mirrored.
struct TrainingData {
    episodes: Vec<Episode>,
    originals: usize,
}

impl TrainingData {
    fn new(episodes: &[Episode], mirror: Option<ComponentShape>) -> Self {
        let mut all = episodes.to_vec();
        if let Some(shape) = mirror {
            all.extend(episodes.iter().map(|e| shape.reversed(e)));
        }
        Self {
            episodes: all,
            originals: episodes.len(),
        }
    }

    fn transitions(&self, costs: Costs) -> Vec<Transition<'_>> {
        self.episodes
            .iter()
            .flat_map(|e| transitions(e, costs))
            .collect()
    }

    fn original_transitions(&self, costs: Costs) -> usize {
        self.episodes[..self.originals]
            .iter()
            .map(|e| transitions(e, costs).count())
            .sum()
    }
}

/// The component symmetry to train with, if the plan asks for it and the observation has
/// more than one component.
fn mirror_shape(plan: &TrainingPlan, runner: &EpisodeRunner) -> Option<ComponentShape> {
    let layout = runner.layout();
    let partial = plan.observability == Observability::Partial;
    (plan.mirror_components && partial && layout.n_components > 1).then(|| ComponentShape {
        n_components: layout.n_components,
        per_component: layout.per_component(),
        targets_per_component: runner.n_controllers() / layout.n_components,
    })
}

/// The seeds of each greedy round: the plan's greedy episodes, numbered on after the
/// `earlier` greedy episodes a reused folder holds. No new episodes is one round of training.
fn greedy_rounds(plan: &TrainingPlan, earlier: usize) -> Vec<Vec<u64>> {
    let count = earlier + plan.greedy_episodes;
    let seeds = training_seeds(plan.seed, Stage::GREEDY.seed_stream, count);
    split_rounds(&seeds[earlier..], plan.greedy_rounds)
}

/// `seeds` in `rounds` consecutive chunks of nearly equal size (at least one round, none
/// empty unless there are no seeds).
fn split_rounds(seeds: &[u64], rounds: usize) -> Vec<Vec<u64>> {
    let rounds = rounds.clamp(1, seeds.len().max(1));
    let (base, extra) = (seeds.len() / rounds, seeds.len() % rounds);
    let mut chunks = Vec::with_capacity(rounds);
    let mut start = 0;
    for round in 0..rounds {
        let len = base + usize::from(round < extra);
        chunks.push(seeds[start..start + len].to_vec());
        start += len;
    }
    chunks
}

/// Gradient steps after round `round` of `rounds`: `total` shared out, the remainder first.
fn round_steps(total: u32, rounds: usize, round: usize) -> u32 {
    let rounds = rounds.max(1) as u32;
    total / rounds + u32::from((round as u32) < total % rounds)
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
    /// The stage's file in an output folder.
    fn file(&self) -> String {
        format!("{}.episodes", self.name)
    }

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
    /// After the validation episodes' stream, 3.
    const SCRIPTED: Self = Self {
        name: "scripted",
        seed_stream: 4,
        label: "scripted episodes",
        count: |plan| plan.script.as_ref().map_or(0, |(_, n)| *n),
    };
}

/// The episodes of `stage`: loaded from the plan's `reuse` folders, or run with `spec`; saved
/// into `out` either way. `shape` is (features, controllers).
fn stage_rollouts(
    task: &Task,
    plan: &TrainingPlan,
    out: &Path,
    stage: Stage,
    spec: ChooserSpec,
    shape: (usize, usize),
) -> Result<Vec<Episode>, TrainingError> {
    let episodes = if plan.reuse.is_empty() {
        let seeds = training_seeds(plan.seed, stage.seed_stream, (stage.count)(plan));
        run_episodes(task, &plan.runner, &seeds, spec, plan.threads, stage.label)?
    } else {
        let episodes = load_joined(&plan.reuse, stage.name, shape)?;
        // An episode without the distances would train on the paper's costs.
        let count = episodes
            .iter()
            .filter(|e| !e.keeps_truth_distances())
            .count();
        if plan.costs.lost_penalty > 0.0 && count > 0 {
            return Err(TrainingError::NoTruthDistances {
                stage: stage.name,
                count,
            });
        }
        episodes
    };
    save(out, stage.name, shape.0, shape.1, &episodes)?;
    Ok(episodes)
}

/// The rollouts of `stage` saved in each of `dirs`, joined in their order; refuses an episode
/// seed that two folders hold. `shape` is (features, controllers).
fn load_joined<'a>(
    dirs: impl IntoIterator<Item = &'a PathBuf>,
    stage: &'static str,
    shape: (usize, usize),
) -> Result<Vec<Episode>, TrainingError> {
    let mut joined = Vec::new();
    let mut seen: HashMap<u64, &PathBuf> = HashMap::new();
    for dir in dirs {
        for episode in load(dir, stage, shape.0, shape.1)? {
            if let Some(first) = seen.insert(episode.seed, dir) {
                return Err(TrainingError::DuplicateEpisode {
                    seed: episode.seed,
                    stage,
                    first: first.clone(),
                    second: dir.clone(),
                });
            }
            joined.push(episode);
        }
    }
    Ok(joined)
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

/// `steps` gradient steps on batches drawn from `set`, recording the curve; stops with an
/// error once the loss shows divergence.
fn fit(
    trainer: &mut Trainer,
    set: &[Transition],
    steps: u32,
    rng: &mut ChaCha8Rng,
    curve: &mut Vec<(f64, f64)>,
    label: &str,
    loss_bound: f64,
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
            let mean = window / CURVE_WINDOW as f64;
            check_converging(trainer, mean, loss_bound)?;
            curve.push((trainer.steps() as f64, mean));
            progress.show(k as usize, &format!("TD loss {mean:.4}"));
            window = 0.0;
        }
    }
    let last = curve.last().map_or(f64::NAN, |p| p.1);
    progress.finish(steps as usize, &format!("TD loss {last:.4}"));
    Ok(())
}

/// The largest mean TD loss values within their bounds allow. With rewards of −1 per action
/// (−(1 + L) with a lost truth's penalty L), γ < 1 and a failure penalty P, every value lies in
/// [−((1 + L)/(1−γ) + P), 0], and so does every target; a mean TD error beyond twice that
/// span, as the loss of `dqn` counts it, means the values themselves have run away.
pub fn loss_bound(dqn: &DqnSettings, costs: Costs) -> f64 {
    let per_action = 1.0 + f64::from(costs.lost_penalty.max(0.0));
    let span = per_action / (1.0 - f64::from(dqn.gamma)) + f64::from(costs.failure_penalty);
    f64::from(crate::dqn::huber(2.0 * span as f32, dqn.huber_delta))
}

/// Fails if the parameters are no longer finite, or the mean TD loss is beyond `bound`.
fn check_converging(trainer: &Trainer, mean_loss: f64, bound: f64) -> Result<(), TrainingError> {
    let steps = trainer.steps();
    if !trainer.online.is_finite() {
        let what = "a parameter is no longer finite".to_string();
        return Err(TrainingError::Diverged { steps, what });
    }
    if mean_loss.is_nan() || mean_loss > bound {
        let what = format!("mean TD loss {mean_loss:.1} is beyond {bound:.1} (see loss_bound)");
        return Err(TrainingError::Diverged { steps, what });
    }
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
        y_label: format!("TD loss, mean of {CURVE_WINDOW} steps"),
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

/// The encoder noise the run had: the filter's sigma, and the simulated encoders' if it differs.
fn encoder_sigma_note(task: &Task, plan: &TrainingPlan) -> String {
    let assumed_deg = task.encoder.sigma_deg;
    match plan.runner.measurement_sigma_rad.map(f64::to_degrees) {
        None => format!("encoder sigma {assumed_deg:.1} deg"),
        Some(simulated_deg) => format!(
            "encoder sigma {assumed_deg:.1} deg assumed by the filter, {simulated_deg:.1} deg simulated"
        ),
    }
}

/// The settings row of the scripted episodes, if any ran.
fn script_setting(plan: &TrainingPlan, report: &TrainingReport) -> String {
    match (&plan.script, report.scripted) {
        (Some((script, _)), Some(stage)) => format!(
            "| scripted episodes, in the first data set (decision 0020) | {} of `{script}` |\n",
            stage.episodes
        ),
        _ => String::new(),
    }
}

/// Where reused rollouts came from, for the report: their wall time is not in this run's.
fn reuse_note(plan: &TrainingPlan, report: &TrainingReport) -> String {
    if plan.reuse.is_empty() {
        return String::new();
    }
    let dirs: Vec<String> = plan
        .reuse
        .iter()
        .map(|dir| format!("`{}`", dir.display()))
        .collect();
    let (random, greedy) = report.reused;
    let scripted = report
        .scripted
        .map_or(String::new(), |s| format!(", {} scripted", s.episodes));
    format!(
        " Reused from {}: {random} random{scripted} and {greedy} greedy episodes, whose \
         rollout time is not in the table below.",
        dirs.join(", ")
    )
}

/// Each greedy round's success rate, for the report; a run that only retrains plays none.
fn round_successes(report: &TrainingReport) -> String {
    if report.greedy_success.is_empty() {
        return "no rounds played".to_string();
    }
    let rates: Vec<String> = report
        .greedy_success
        .iter()
        .map(|s| format!("{:.1}%", 100.0 * s))
        .collect();
    format!("success by round {}", rates.join(", "))
}

/// The validation's result and choice, for the report.
fn validation_note(report: &TrainingReport) -> String {
    let (Some(success), Some(chosen)) = (report.validation_success, report.chosen) else {
        return String::new();
    };
    let rounds = report.greedy_success.len();
    let which = if chosen >= rounds {
        "the final network".to_string()
    } else {
        format!("the network of round {}", chosen + 1)
    };
    format!("; final network {:.1}%; exported: {which}", 100.0 * success)
}

/// The run as Markdown: settings, outcome, wall times and the loss at the end of each stage.
/// `task` is the task as trained on (its encoder sigma perhaps scaled by the caller), loaded
/// from `task_file`.
pub fn report_markdown(
    task_file: &Path,
    task: &Task,
    plan: &TrainingPlan,
    report: &TrainingReport,
) -> String {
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
        .filter(|_| plan.initial_steps > 0)
        .map_or("–".to_string(), |p| format!("{:.4}", p.1));
    let [random_s, first_s, greedy_s, final_s] = report.wall_s;
    let total_s: f64 =
        report.wall_s.iter().sum::<f64>() + report.scripted.map_or(0.0, |s| s.wall_s);
    let timeouts = if plan.costs.timeout_is_failure {
        " (timeouts count as failures)"
    } else {
        ""
    };
    let penalty = format!("{}{timeouts}", plan.costs.failure_penalty);
    // With reused greedy episodes the first network takes its steps twice: on the random
    // episodes, then on them and the reused greedy ones.
    let reused_greedy = report.reused.1;
    let first_steps = plan.initial_steps * if reused_greedy > 0 { 2 } else { 1 };
    let new_greedy = report.episodes.1 - reused_greedy;
    let greedy_count = if reused_greedy > 0 {
        format!("{reused_greedy} reused + {new_greedy}")
    } else {
        new_greedy.to_string()
    };
    format!(
        "# Training `{name}`\n\n\
         Task file `{task}`, observability {obs:?}, seed {seed}, {sigma}.{start}{reuse}\n\n\
         | setting | value |\n|---|---|\n\
         | random episodes | {re} |\n{script_setting}| greedy episodes (ε = {eps}) | {ge} in {rounds} round(s) |\n\
         | exploration: each random controller held for | 1..={hold} decisions |\n\
         | greedy choice's switch margin (Q) | {margin} |\n\
         | components mirrored | {mirror} |\n\
         | gradient steps (first, final) | {is}, {fs} |\n| batch | {batch} |\n\
         | γ | {gamma} |\n| Adam learning rate | {lr:e} |\n| L2 (coupled) | {l2} |\n\
         | target network copy every | {target} steps |\n| failure penalty | {penalty} |\n\
         | Monte-Carlo mix β | {beta} |\n\
         | bootstrapped at the next change of controller | {at_switch} |\n\
         | penalty for a decision after which the truth is lost | {lost} |\n\
         | particles in training | {particles} |\n\
         | filter solver substeps (worlds with the arm) | {substeps} |\n| rollout threads | {threads} |\n\n\
         | stage | wall time (s) | result |\n|---|---|---|\n\
         | random episodes | {random_s:.0} | success {rs:.1}% |\n{script_stage}\
         | first training | {first_s:.0} | TD loss {l0} → {l1} |\n\
         | greedy episodes | {greedy_s:.0} | {gs}{validation} |\n\
         | training after the rounds | {final_s:.0} | TD loss → {l2_loss} |\n\
         | **total** | **{total_s:.0}** | {tr} + {tg} transitions |\n\n\
         ![training curve]({name}.training.png)\n",
        name = plan.name,
        task = task_file.display(),
        sigma = encoder_sigma_note(task, plan),
        obs = plan.observability,
        seed = plan.seed,
        start = plan.start_from.as_ref().map_or(String::new(), |p| format!(
            " Started from the network of `{}`, not a freshly initialised one.",
            p.display()
        )),
        reuse = reuse_note(plan, report),
        re = report.episodes.0 - report.scripted.map_or(0, |s| s.episodes),
        script_setting = script_setting(plan, report),
        script_stage = report.scripted.map_or(String::new(), |s| format!(
            "| scripted episodes | {:.0} | success {:.1}% |\n",
            s.wall_s,
            100.0 * s.success
        )),
        ge = greedy_count,
        eps = plan.greedy_epsilon,
        hold = plan.exploration_hold,
        margin = plan.switch_margin,
        is = first_steps,
        fs = plan.final_steps,
        batch = plan.dqn.batch,
        gamma = plan.dqn.gamma,
        lr = plan.dqn.adam.learning_rate,
        l2 = plan.dqn.adam.l2,
        target = plan.dqn.target_update_steps,
        beta = plan.dqn.monte_carlo_mix,
        at_switch = plan.costs.bootstrap_at_switch,
        lost = lost_note(plan.costs),
        penalty = penalty,
        particles = plan.runner.estimator.particles,
        substeps = plan
            .runner
            .estimator
            .solver_iterations
            .map_or_else(|| "the task's".to_string(), |n| n.to_string()),
        threads = plan.threads,
        rs = 100.0 * report.random_success,
        gs = round_successes(report),
        rounds = report.greedy_success.len(),
        validation = validation_note(report),
        mirror = plan.mirror_components,
        l0 = first_loss,
        l1 = loss_at(first_steps as f64),
        l2_loss = loss_at(f64::INFINITY),
        tr = report.transitions.0,
        tg = report.transitions.1 - report.transitions.0,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounds_share_the_seeds_in_order_and_nearly_equally() {
        let seeds: Vec<u64> = (0..10).collect();
        let rounds = split_rounds(&seeds, 3);
        assert_eq!(rounds, vec![vec![0, 1, 2, 3], vec![4, 5, 6], vec![7, 8, 9]]);
        assert_eq!(split_rounds(&seeds, 1), vec![seeds.clone()]);
        // More rounds than seeds: one seed each.
        assert_eq!(split_rounds(&seeds[..2], 5), vec![vec![0], vec![1]]);
        assert_eq!(split_rounds(&[], 4), vec![Vec::<u64>::new()]);
    }

    #[test]
    fn the_best_candidate_is_exported_and_the_later_of_equals() {
        let net = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            QNetwork::new(Architecture::paper(3, 2), &mut rng)
        };
        let (chosen, index) = best_of(vec![(0.2, net(1)), (0.5, net(2)), (0.5, net(3))]);
        assert_eq!(index, Some(2));
        assert_eq!(
            chosen.q_values_one(&[0.1, 0.2, 0.3]),
            net(3).q_values_one(&[0.1, 0.2, 0.3])
        );
        assert_eq!(best_of(vec![(0.9, net(1)), (0.1, net(2))]).1, Some(0));
    }

    #[test]
    fn rounds_share_the_gradient_steps_exactly() {
        let steps: Vec<u32> = (0..3).map(|r| round_steps(10_001, 3, r)).collect();
        assert_eq!(steps, vec![3_334, 3_334, 3_333]);
        assert_eq!(steps.iter().sum::<u32>(), 10_001);
        assert_eq!(round_steps(500, 1, 0), 500);
    }

    #[test]
    fn the_loss_bound_is_the_loss_of_twice_the_span_of_the_values() {
        let costs = Costs::paper(50.0, false, 0.98);
        // 1 / (1 − 0.98) = 50 actions, plus the penalty of 50: an error of 200, squared by
        // default, linear beyond δ = 1.
        let mut dqn = DqnSettings::default();
        assert!((loss_bound(&dqn, costs) - 20_000.0).abs() < 1e-1);
        dqn.huber_delta = 1.0;
        assert!((loss_bound(&dqn, costs) - 199.5).abs() < 1e-3);
    }
}
