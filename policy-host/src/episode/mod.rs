//! One episode of a task in lockstep, in one process and as fast as the CPU allows: the
//! simulated world as ground truth, the rt-loop cycle, the particle filter and a chooser, the
//! same libraries the processes run (only the transport differs).
//!
//! Each 5 ms step: measure the world (with encoder noise), tick the cycle, step the world with
//! its command, hand the filter the state and the command, and offer the cycle the new belief.
//! Every `episode.action_period_s` the goal is checked and the chooser picks the next
//! controller. The episode ends when the goal is reached (success), after
//! `episode.max_actions` choices (timeout), when the load limit is exceeded or the object
//! leaves its leash (failure).
//!
//! Given the same task, settings, seed and chooser, an episode is the same bit for bit.

use model::task::{GoalSpec, Task};
use model::{RobotModel, TaskError};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rt_loop::config::RtConfig;
use rt_loop::{Active, Cycle, Fallback};
use shm_types::{Belief, ControllerChoice, JointCommand, JointState, StepRecord};
use sim::measure::{self, StateStamp};
use sim::{Setpoint, World};

use crate::features::FeatureLayout;

pub mod chooser;
pub mod goal;
mod observe;
pub mod script;
pub mod trace;
pub mod truth;

pub use chooser::{Chooser, Decision};
pub use observe::{FilterFit, Observability};
pub use trace::{DecisionTrace, ParticleTrace};
pub use truth::TruthModel;

/// Settings of the runner beyond the task.
#[derive(Clone, Debug)]
pub struct RunnerSettings {
    /// What the policy and the controllers see.
    pub observability: Observability,
    /// The estimator's settings (particle count, σ multiplier); its seed is the episode's.
    pub estimator: estimator::EstimatorConfig,
    /// The cycle's settings.
    pub rt: RtConfig,
    /// The noise of the simulated encoders (rad); `None` draws it with the task's encoder
    /// sigma, the same the filter assumes in its likelihood. The paper's σ_nom is the filter's
    /// assumption; real encoders are far more precise.
    pub measurement_sigma_rad: Option<f64>,
    /// How the simulated world departs from the task file the filter and the controllers use.
    pub truth: TruthModel,
    /// Record every particle at every decision in the traces (`DecisionTrace::particles`):
    /// for following the filter through one episode; it costs memory in long runs.
    pub trace_particles: bool,
}

/// How an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Outcome {
    /// The goal condition held at a decision.
    Success,
    /// No success within the task's action limit.
    Timeout,
    /// The impedance torque exceeded the load limit.
    LoadLimit,
    /// The object moved farther than the task's leash from where it started.
    ObjectLost,
}

impl Outcome {
    /// Whether the episode ended in a state the value function should treat as final.
    pub fn is_terminal(&self) -> bool {
        !matches!(self, Self::Timeout)
    }
}

/// A finished episode.
#[derive(Clone, Debug)]
pub struct Episode {
    /// Its seed.
    pub seed: u64,
    /// How it ended.
    pub outcome: Outcome,
    /// The observation at each decision, and the one at the end: `actions.len() + 1` of them.
    pub observations: Vec<Vec<f32>>,
    /// The controller run after each decision: the one chosen, or the one a search's hold kept
    /// (`hold_s` in the task's `search`), as the cycle's first step after the decision ran it.
    pub actions: Vec<u32>,
    /// Physics steps run.
    pub steps: u64,
    /// Filter steps whose belief was flagged as starved.
    pub starved_steps: u64,
    /// Cycles a safe controller ran (other than before the first choice).
    pub fallback_cycles: u64,
    /// The ground truth and the controllers' modes at each decision and at the end, one per
    /// observation (none for a failure before the first belief); empty for episodes read from
    /// disk, which keep only what training needs.
    pub trace: Vec<DecisionTrace>,
    /// For each observation, how far the true object position lay from the belief, in
    /// standard deviations of its nearest mode ([`DecisionTrace::truth_distance_sigma`]): what
    /// training's penalty for a lost truth reads (`Costs::lost_penalty`). Empty when it is not
    /// known: a failure before the first belief, or a file written before it was kept.
    pub truth_distance_sigma: Vec<f32>,
}

impl Episode {
    /// Simulated time (s).
    pub fn duration_s(&self, dt_s: f64) -> f64 {
        self.steps as f64 * dt_s
    }

    /// Whether it keeps the truth's distance at each of its observations, as every episode the
    /// runner writes does; one read from a file of the first version does not.
    pub fn keeps_truth_distances(&self) -> bool {
        self.truth_distance_sigma.len() == self.observations.len()
    }
}

/// Why an episode could not run.
#[derive(Debug, thiserror::Error)]
pub enum EpisodeError {
    /// The task is not a benchmark task or does not load.
    #[error("{0}")]
    Task(#[from] TaskError),
    /// The cycle could not be built.
    #[error("rt-loop setup: {0}")]
    Setup(#[from] rt_loop::setup::SetupError),
    /// The task has no goal.
    #[error("{file}: the task has no [goal]; only benchmark tasks run episodes")]
    NoGoal {
        /// The task file.
        file: std::path::PathBuf,
    },
    /// A chooser failed.
    #[error("chooser: {0}")]
    Chooser(#[from] crate::policy::PolicyError),
    /// A script does not fit the task.
    #[error("{0}")]
    Script(#[from] script::ScriptError),
    /// What the episodes were handed to (a trace file) failed; the run stopped.
    #[error("writing the episodes: {0}")]
    Output(String),
    /// A component refused what the runner gave it: a bug, not a result.
    #[error("internal: {0}")]
    Internal(String),
}

/// Runs episodes of one task.
pub struct EpisodeRunner {
    task: Task,
    goal: GoalSpec,
    settings: RunnerSettings,
    robot: RobotModel,
    world: World,
    cycle: Cycle,
    layout: FeatureLayout,
    episode_number: u32,
}

impl EpisodeRunner {
    /// A runner for `task`, which must have a goal.
    pub fn new(task: &Task, settings: RunnerSettings) -> Result<Self, EpisodeError> {
        let goal = task.goal.clone().ok_or_else(|| EpisodeError::NoGoal {
            file: task.source.clone(),
        })?;
        let robot = task.robot_model()?;
        let components = settings
            .observability
            .components(settings.estimator.components);
        Ok(Self {
            layout: FeatureLayout::of(task, robot.dof(), components),
            world: World::with_robot(&settings.truth.world_task(task), robot.clone()),
            cycle: rt_loop::setup::build_cycle(task, &settings.rt)?,
            task: task.clone(),
            goal,
            settings,
            robot,
            episode_number: 0,
        })
    }

    /// The task.
    pub fn task(&self) -> &Task {
        &self.task
    }

    /// Length of the observations this runner produces.
    pub fn feature_len(&self) -> usize {
        self.settings.observability.feature_len(&self.layout)
    }

    /// Controllers the chooser picks from.
    pub fn n_controllers(&self) -> usize {
        let components = self.layout.n_components;
        self.cycle.grid().n_controllers(components)
    }

    /// The feature layout.
    pub fn layout(&self) -> &FeatureLayout {
        &self.layout
    }

    /// Runs one episode: the object drawn from the prior with `seed`, `chooser` deciding.
    pub fn run(&mut self, seed: u64, chooser: &mut dyn Chooser) -> Result<Episode, EpisodeError> {
        self.episode_number += 1;
        let mut run = Run::start(self, seed)?;
        loop {
            if let Some(outcome) = run.step(self)? {
                return Ok(run.finish(self, outcome));
            }
            if run.decision_due(self)
                && let Some(outcome) = run.decide(self, chooser)?
            {
                return Ok(run.finish(self, outcome));
            }
        }
    }
}

/// The state of one running episode.
struct Run {
    seed: u64,
    rng_measure: ChaCha8Rng,
    rng_world: ChaCha8Rng,
    observer: observe::Observer,
    seq: u64,
    belief: Option<Belief>,
    pose_world_object_start: nalgebra::Isometry3<f64>,
    observations: Vec<Vec<f32>>,
    actions: Vec<u32>,
    /// The last action is still the choice: the next step records what the cycle ran.
    action_unconfirmed: bool,
    trace: Vec<DecisionTrace>,
    fallback_cycles: u64,
    starved_steps: u64,
}

/// Independent random streams of one episode.
fn stream(seed: u64, index: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(estimator::motion::mix(seed, index))
}

impl Run {
    fn start(runner: &mut EpisodeRunner, seed: u64) -> Result<Self, EpisodeError> {
        let mut rng_prior = stream(seed, 1);
        let truth = sim::prior::sample_object_pose(&runner.task.prior, &mut rng_prior);
        let mut rng_world = stream(seed, 2);
        runner.world.reset(&truth, &mut rng_world);
        let estimator = estimator::EstimatorConfig {
            seed,
            ..runner.settings.estimator.clone()
        };
        let observer = observe::Observer::new(
            &runner.task,
            runner.settings.observability,
            estimator,
            runner.layout,
        )?;
        Ok(Self {
            seed,
            rng_measure: stream(seed, 3),
            rng_world,
            observer,
            seq: 0,
            belief: None,
            pose_world_object_start: truth,
            observations: Vec::new(),
            actions: Vec::new(),
            action_unconfirmed: false,
            trace: Vec::new(),
            fallback_cycles: 0,
            starved_steps: 0,
        })
    }

    fn dt_ns(runner: &EpisodeRunner) -> u64 {
        (runner.world.dt_s() * 1e9).round() as u64
    }

    /// One physics step; an outcome if the episode fails in it.
    fn step(&mut self, runner: &mut EpisodeRunner) -> Result<Option<Outcome>, EpisodeError> {
        self.seq += 1;
        let state = self.measure(runner)?;
        let output = runner.cycle.tick(&state).ok_or_else(|| {
            EpisodeError::Internal(format!("the cycle refused state {}", self.seq))
        })?;
        if let Some(fallback) = output.fallback {
            if matches!(fallback, Fallback::LoadLimit { .. }) {
                return Ok(Some(Outcome::LoadLimit));
            }
            if !self.actions.is_empty() {
                self.fallback_cycles += 1;
            }
        }
        self.confirm_action(output.active);
        apply(
            &mut runner.world,
            &runner.robot,
            &output.command,
            &mut self.rng_world,
        );
        let record = StepRecord::new(&state, &output.command)
            .map_err(|e| EpisodeError::Internal(format!("step record: {e}")))?;
        let belief = self.observer.observe(&record, &runner.world)?;
        if belief.flags & shm_types::BeliefFlags::STARVATION != 0 {
            self.starved_steps += 1;
        }
        runner
            .cycle
            .offer_belief(&self.observer.controller_belief(&belief));
        self.belief = Some(belief);
        if let Some(leash) = runner.task.episode.object_leash_m {
            let moved = runner.world.object_pose().translation.vector
                - self.pose_world_object_start.translation.vector;
            if moved.norm() > leash {
                return Ok(Some(Outcome::ObjectLost));
            }
        }
        Ok(None)
    }

    /// Records the controller the cycle ran in the first step after a decision as its action:
    /// a search's hold may have kept another than the one chosen. A safe controller leaves the
    /// choice recorded.
    fn confirm_action(&mut self, active: Active) {
        if std::mem::take(&mut self.action_unconfirmed)
            && let Active::Cartesian { index } = active
            && let Some(action) = self.actions.last_mut()
        {
            *action = index;
        }
    }

    fn measure(&mut self, runner: &EpisodeRunner) -> Result<JointState, EpisodeError> {
        let stamp = StateStamp {
            seq: self.seq,
            stamp_ns: self.seq * Self::dt_ns(runner),
            episode: runner.episode_number,
        };
        let sigma = runner
            .settings
            .measurement_sigma_rad
            .unwrap_or_else(|| runner.task.encoder.sigma_rad());
        measure::joint_state(&runner.world, stamp, sigma, None, &mut self.rng_measure)
            .map_err(|e| EpisodeError::Internal(format!("measurement: {e}")))
    }

    /// Decisions fall on the first step (the first belief) and every action period after.
    fn decision_due(&self, runner: &EpisodeRunner) -> bool {
        let period = runner.task.episode.steps_per_action(runner.world.dt_s());
        (self.seq - 1).is_multiple_of(period)
    }

    /// Checks the goal and the limit, then lets `chooser` pick.
    fn decide(
        &mut self,
        runner: &mut EpisodeRunner,
        chooser: &mut dyn Chooser,
    ) -> Result<Option<Outcome>, EpisodeError> {
        let belief = self
            .belief
            .ok_or_else(|| EpisodeError::Internal("no belief".into()))?;
        let features = self.observer.features(&belief)?;
        let inputs = goal::GoalInputs {
            belief: &belief,
            pose_world_tcp: &runner.robot.forward(&runner.world.robot_q()).pose_world_tcp,
            pose_world_object: &runner.world.object_pose(),
        };
        self.observations.push(features);
        let trace = self.trace_now(runner, &belief);
        self.trace.push(trace);
        if goal::goal_margin(&runner.goal, &inputs) < 0.0 {
            return Ok(Some(Outcome::Success));
        }
        if self.actions.len() >= runner.task.episode.max_actions as usize {
            return Ok(Some(Outcome::Timeout));
        }
        let n_controllers = runner.n_controllers();
        let features = self.observations.last().expect("just pushed");
        let action = chooser.choose(&Decision {
            features,
            n_controllers,
        })?;
        if let (Some(q), Some(trace)) = (chooser.last_q_values(), self.trace.last_mut()) {
            trace.q_values = q.to_vec();
        }
        self.actions.push(action as u32);
        self.action_unconfirmed = true;
        let stamp_ns = self.seq * Self::dt_ns(runner);
        let choice = ControllerChoice::new(
            self.actions.len() as u64,
            stamp_ns,
            belief.header.seq,
            action as u32,
            n_controllers as u32,
            None,
        )
        .map_err(|e| EpisodeError::Internal(format!("choice: {e}")))?;
        runner.cycle.offer_choice(&choice);
        Ok(None)
    }

    /// The ground truth and the controllers' modes now, and the filter's fit since the last
    /// decision.
    fn trace_now(&mut self, runner: &EpisodeRunner, belief: &Belief) -> DecisionTrace {
        let mut trace = DecisionTrace::new(
            self.seq as f64 * runner.world.dt_s(),
            &runner.world.object_pose(),
            &runner.robot.forward(&runner.world.robot_q()).pose_world_tcp,
            &self.observer.controller_belief(belief),
        );
        trace.filter_fit = self.observer.take_fit();
        if runner.settings.trace_particles {
            trace.particles = self.observer.particles();
        }
        trace
    }

    fn finish(mut self, runner: &EpisodeRunner, outcome: Outcome) -> Episode {
        // A failure between decisions still ends in an observation.
        if self.observations.len() == self.actions.len() {
            let last = self
                .belief
                .and_then(|b| self.observer.features(&b).ok())
                .unwrap_or_else(|| vec![0.0; runner.feature_len()]);
            self.observations.push(last);
            if let Some(belief) = self.belief {
                let trace = self.trace_now(runner, &belief);
                self.trace.push(trace);
            }
        }
        let truth_distance_sigma = truth_distances(&self.trace, self.observations.len());
        Episode {
            seed: self.seed,
            outcome,
            observations: self.observations,
            actions: self.actions,
            truth_distance_sigma,
            trace: self.trace,
            steps: self.seq,
            starved_steps: self.starved_steps,
            fallback_cycles: self.fallback_cycles,
        }
    }
}

/// The truth's distance from the belief at each of `observations`, if every one has a trace
/// with modes; empty otherwise.
fn truth_distances(trace: &[DecisionTrace], observations: usize) -> Vec<f32> {
    let distances: Option<Vec<f32>> = trace
        .iter()
        .map(|t| t.truth_distance_sigma().map(|d| d as f32))
        .collect();
    distances
        .filter(|d| d.len() == observations)
        .unwrap_or_default()
}

/// Steps `world` with `command`'s set-point.
fn apply(world: &mut World, robot: &RobotModel, command: &JointCommand, rng: &mut ChaCha8Rng) {
    let dof = robot.dof();
    let setpoint = Setpoint {
        q_rad: robot.joint_vector(&command.q_d_rad[..dof]),
        qd_rad_s: robot.joint_vector(&command.qd_d_rad_s[..dof]),
        qdd_rad_s2: robot.joint_vector(&command.qdd_d_rad_s2[..dof]),
    };
    world.step(&setpoint, rng);
}
