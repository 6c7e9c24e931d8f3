//! The episode supervisor of the simulated system: it starts each episode by asking the
//! simulator for a reset with the episode's seed, watches the ground truth, the belief and
//! rt-loop's health over iceoryx2, and ends the episode with the lockstep runner's outcomes:
//!
//! - success when the task's goal holds at a check (one per action period, as the runner checks
//!   at each decision);
//! - load limit when rt-loop's count of load-limit cycles grows;
//! - object lost when the object leaves its leash;
//! - timeout after the task's action limit times its action period of simulated time.
//!
//! It only observes: nothing it reads reaches the estimator or the policy.

use std::time::{Duration, Instant};

use ipc::{Ipc, IpcError, Publisher, Subscriber};
use model::RobotModel;
use model::task::{GoalSpec, Task};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use policy_host::episode::Outcome;
use policy_host::episode::goal::{GoalInputs, goal_margin};
use shm_types::{Belief, Channel, ControllerChoice, GroundTruth, Health, ProcessKind, SimControl};

/// Why supervision failed.
#[derive(Debug, thiserror::Error)]
pub enum SupervisorError {
    /// A port could not be opened.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The task cannot be supervised.
    #[error("the task: {0}")]
    Task(String),
    /// Something expected did not arrive in time.
    #[error("timed out after {after_s:.0} s waiting for {what}")]
    Timeout {
        /// What was awaited.
        what: String,
        /// How long.
        after_s: f64,
    },
    /// A request could not be sent.
    #[error("cannot send the reset request")]
    Send,
}

/// How an episode starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    /// The simulator resets the world with the episode's seed.
    Reset,
    /// The world goes on as it is (a robot behind FRI cannot be reset).
    AsIs,
}

/// How one supervised episode went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeReport {
    /// The seed the object was drawn with.
    pub seed: u64,
    /// How it ended.
    pub outcome: Outcome,
    /// Simulated time from the reset to the end (s).
    pub duration_s: f64,
    /// Controller choices the policy published during it.
    pub choices: u64,
    /// Beliefs the estimator published during it.
    pub beliefs: u64,
}

struct Ports {
    _ipc: Ipc,
    control: Publisher<SimControl>,
    truth: Subscriber<GroundTruth>,
    belief: Subscriber<Belief>,
    choice: Subscriber<ControllerChoice>,
    health: [Subscriber<Health>; 3],
}

/// The processes whose health says they are up.
const WATCHED: [ProcessKind; 3] = [
    ProcessKind::RtLoop,
    ProcessKind::Estimator,
    ProcessKind::PolicyHost,
];

/// The supervisor.
pub struct Supervisor {
    task: Task,
    goal: GoalSpec,
    robot: RobotModel,
    ports: Ports,
    truth: Option<GroundTruth>,
    belief: Option<Belief>,
    load_limit_cycles: u64,
    seen: [bool; 3],
    choices: u64,
    beliefs: u64,
    resets: u64,
}

/// Time between looks at the channels.
const POLL: Duration = Duration::from_millis(5);

impl Supervisor {
    /// Opens the ports under `prefix` for `task`, which must have a goal.
    pub fn new(task: &Task, prefix: &str) -> Result<Self, SupervisorError> {
        let goal = task.goal.clone().ok_or_else(|| {
            SupervisorError::Task(format!("{} has no [goal]", task.source.display()))
        })?;
        let robot = task
            .robot_model()
            .map_err(|e| SupervisorError::Task(e.to_string()))?;
        let ipc = Ipc::new("proprio-supervisor", prefix)?;
        let health = |kind| ipc.subscriber(Channel::Health(kind));
        let ports = Ports {
            control: ipc.publisher(Channel::SimControl)?,
            truth: ipc.subscriber(Channel::GroundTruth)?,
            belief: ipc.subscriber(Channel::Belief)?,
            choice: ipc.subscriber(Channel::ControllerChoice)?,
            health: [
                health(WATCHED[0])?,
                health(WATCHED[1])?,
                health(WATCHED[2])?,
            ],
            _ipc: ipc,
        };
        Ok(Self {
            task: task.clone(),
            goal,
            robot,
            ports,
            truth: None,
            belief: None,
            load_limit_cycles: 0,
            seen: [false; 3],
            choices: 0,
            beliefs: 0,
            resets: 0,
        })
    }

    /// Waits until the simulator publishes and rt-loop, the estimator and the policy host
    /// report health; `alive` is asked between looks and may abort the wait.
    pub fn wait_ready(
        &mut self,
        timeout: Duration,
        with_truth: bool,
        mut alive: impl FnMut() -> Result<(), String>,
    ) -> Result<(), String> {
        let start = Instant::now();
        while !((self.truth.is_some() || !with_truth) && self.seen.iter().all(|s| *s)) {
            alive()?;
            if start.elapsed() > timeout {
                let missing: Vec<String> = WATCHED
                    .iter()
                    .zip(self.seen)
                    .filter(|(_, s)| !s)
                    .map(|(k, _)| format!("{k:?}"))
                    .chain((with_truth && self.truth.is_none()).then(|| "Sim".to_string()))
                    .collect();
                return Err(SupervisorError::Timeout {
                    what: format!("{} to come up", missing.join(", ")),
                    after_s: timeout.as_secs_f64(),
                }
                .to_string());
            }
            self.drain();
            std::thread::sleep(POLL);
        }
        Ok(())
    }

    /// Takes everything waiting on the channels.
    fn drain(&mut self) {
        while let Ok(Some(s)) = self.ports.truth.receive() {
            if s.payload().validate().is_ok() {
                self.truth = Some(*s.payload());
            }
        }
        while let Ok(Some(s)) = self.ports.belief.receive() {
            if s.payload().validate().is_ok() {
                self.belief = Some(*s.payload());
                self.beliefs += 1;
            }
        }
        while let Ok(Some(s)) = self.ports.choice.receive() {
            if s.payload().validate().is_ok() {
                self.choices += 1;
            }
        }
        for (i, port) in self.ports.health.iter().enumerate() {
            while let Ok(Some(s)) = port.receive() {
                let health = s.payload();
                if health.validate().is_err() {
                    continue;
                }
                self.seen[i] = true;
                if WATCHED[i] == ProcessKind::RtLoop {
                    self.load_limit_cycles = health.detail[3];
                }
            }
        }
    }

    /// Runs one episode with `seed`; `alive` is asked between looks and may abort it.
    pub fn run_episode(
        &mut self,
        seed: u64,
        start: Start,
        mut alive: impl FnMut() -> Result<(), String>,
    ) -> Result<EpisodeReport, String> {
        let (first_seq, episode) = match start {
            Start::Reset => self.reset(seed, &mut alive)?,
            Start::AsIs => self.first_truth(&mut alive)?,
        };
        let start_truth = self.truth.expect("reset waits for the truth");
        let dt_s = self.task.physics.dt_s;
        let period_s = self.task.episode.action_period_s;
        let limit_s = f64::from(self.task.episode.max_actions) * period_s;
        let (load_limit_start, choices_start, beliefs_start) =
            (self.load_limit_cycles, self.choices, self.beliefs);
        let mut next_check_s = period_s;
        loop {
            alive()?;
            std::thread::sleep(POLL);
            self.drain();
            let truth = self.truth.expect("kept once received");
            if truth.episode != episode {
                return Err(format!("the simulator left episode {episode} on its own"));
            }
            let t_s = (truth.header.seq - first_seq) as f64 * dt_s;
            let check_due = t_s >= next_check_s;
            if check_due {
                next_check_s += period_s;
            }
            let outcome = if self.load_limit_cycles > load_limit_start {
                Some(Outcome::LoadLimit)
            } else if self.object_lost(&start_truth, &truth) {
                Some(Outcome::ObjectLost)
            } else if check_due && self.goal_reached(&truth, first_seq) {
                Some(Outcome::Success)
            } else if t_s >= limit_s {
                Some(Outcome::Timeout)
            } else {
                None
            };
            if let Some(outcome) = outcome {
                return Ok(EpisodeReport {
                    seed,
                    outcome,
                    duration_s: t_s,
                    choices: self.choices - choices_start,
                    beliefs: self.beliefs - beliefs_start,
                });
            }
        }
    }

    /// Waits for the first ground truth of a world that is not reset (the fake FRI robot).
    fn first_truth(
        &mut self,
        alive: &mut impl FnMut() -> Result<(), String>,
    ) -> Result<(u64, u32), String> {
        let start = Instant::now();
        loop {
            alive()?;
            self.drain();
            if let Some(t) = self.truth {
                return Ok((t.header.seq, t.episode));
            }
            if start.elapsed() > Duration::from_secs(10) {
                return Err(SupervisorError::Timeout {
                    what: "the robot's first ground truth".to_string(),
                    after_s: 10.0,
                }
                .to_string());
            }
            std::thread::sleep(POLL);
        }
    }

    /// Asks for a new episode and waits for its first ground truth; returns that step's
    /// sequence number and the episode number.
    fn reset(
        &mut self,
        seed: u64,
        alive: &mut impl FnMut() -> Result<(), String>,
    ) -> Result<(u64, u32), String> {
        let before = self.truth.map_or(0, |t| t.episode);
        self.resets += 1;
        let request = SimControl::reset(self.resets, ipc::clock::monotonic_ns(), seed);
        self.ports
            .control
            .send_copy(request)
            .map_err(|_| SupervisorError::Send.to_string())?;
        let start = Instant::now();
        loop {
            alive()?;
            self.drain();
            if let Some(t) = self.truth
                && t.episode != before
            {
                return Ok((t.header.seq, t.episode));
            }
            if start.elapsed() > Duration::from_secs(10) {
                return Err(SupervisorError::Timeout {
                    what: format!("the simulator to start the episode of seed {seed}"),
                    after_s: 10.0,
                }
                .to_string());
            }
            std::thread::sleep(POLL);
        }
    }

    fn object_lost(&self, start: &GroundTruth, now: &GroundTruth) -> bool {
        let Some(leash) = self.task.episode.object_leash_m else {
            return false;
        };
        let moved = Vector3::from(now.object_position_m) - Vector3::from(start.object_position_m);
        moved.norm() > leash
    }

    /// The goal check of the lockstep runner, on the true state and the newest belief of this
    /// episode (a goal on the belief is not reached before the episode's first belief).
    fn goal_reached(&self, truth: &GroundTruth, first_seq: u64) -> bool {
        let Some(belief) = self.belief.filter(|b| b.source_state_seq >= first_seq) else {
            return false;
        };
        let dof = self.robot.dof();
        let q = self.robot.joint_vector(&truth.q_true_rad[..dof]);
        let [w, i, j, k] = truth.object_orientation_wxyz;
        let pose_world_object = Isometry3::from_parts(
            Translation3::from(Vector3::from(truth.object_position_m)),
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, i, j, k)),
        );
        let inputs = GoalInputs {
            belief: &belief,
            pose_world_tcp: &self.robot.forward(&q).pose_world_tcp,
            pose_world_object: &pose_world_object,
        };
        goal_margin(&self.goal, &inputs) < 0.0
    }
}
