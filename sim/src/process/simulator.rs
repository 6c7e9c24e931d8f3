//! The simulator's loop.

use ipc::clock::{NS_PER_S, monotonic_ns, sleep_until_ns};
use ipc::{IpcError, signals};
use model::{JointVector, Task, TaskError};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use shm_types::{
    GroundTruth, Health, JointStateFlags, MessageError, ProcessKind, ProcessState, SimCommand,
};

use super::config::{Pacing, SimConfig};
use super::intake::{CommandIntake, Following};
use super::ports::SimPorts;
use crate::impedance::{ImpedanceTerms, Setpoint};
use crate::measure::{self, StateStamp};
use crate::prior::sample_object_pose;
use crate::world::World;

/// Why the simulator could not start or had to stop.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The task file is invalid.
    #[error(transparent)]
    Task(#[from] TaskError),
    /// A port could not be opened.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The signal handler could not be installed.
    #[error("cannot install the SIGINT/SIGTERM handler: {0}")]
    Signal(std::io::Error),
    /// The world produced a state that cannot be published (a physics blow-up).
    #[error("the simulated state is not valid ({0}); stopping")]
    State(MessageError),
}

/// What the simulator counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SimCounters {
    /// World steps taken.
    pub steps: u64,
    /// Episodes started (the first counts).
    pub episodes: u64,
    /// Commands refused as invalid.
    pub invalid_commands: u64,
    /// Steps that followed a command answering an older state than the newest.
    pub late_commands: u64,
    /// Steps spent holding because no recent command existed.
    pub holding_steps: u64,
    /// Real-time periods overrun.
    pub deadline_misses: u64,
    /// Lockstep waits that ended without the answering command.
    pub lockstep_timeouts: u64,
    /// Publications that failed.
    pub send_failures: u64,
}

/// Random streams, kept apart so that one does not shift another.
struct Streams {
    world: ChaCha8Rng,
    encoder: ChaCha8Rng,
}

impl Streams {
    fn new(seed: u64) -> Self {
        Self {
            world: ChaCha8Rng::seed_from_u64(seed),
            encoder: ChaCha8Rng::seed_from_u64(seed ^ 0x5EED_E4C0_DE00_0001),
        }
    }
}

/// The running simulator.
pub struct Simulator {
    config: SimConfig,
    task: Task,
    world: World,
    ports: SimPorts,
    intake: CommandIntake,
    streams: Streams,
    encoder_sigma_rad: f64,
    q_initial: JointVector,
    episode: u32,
    seq: u64,
    following: Following,
    /// The set-point and impedance terms of the last step, for the torque the robot reports.
    last_applied: Option<(Setpoint, ImpedanceTerms)>,
    counters: SimCounters,
    health_seq: u64,
    heartbeat: ipc::systemd::Heartbeat,
}

/// Health is published every this many steps (10 Hz at 5 ms).
const HEALTH_EVERY_STEPS: u64 = 20;

impl Simulator {
    /// Setup: loads the task, builds the world, opens the ports, starts the first episode.
    pub fn new(config: SimConfig) -> Result<Self, SimError> {
        signals::install_termination_handler().map_err(SimError::Signal)?;
        let task = Task::load(&config.task)?;
        let world = World::new(&task)?;
        eprintln!(
            "proprio-sim: task `{}` ({} joints, dt {} ms), pacing {:?}, prefix `{}`",
            task.name,
            world.robot().dof(),
            world.dt_s() * 1e3,
            config.pacing,
            config.prefix
        );
        let ports = SimPorts::open(&config.prefix)?;
        let q_initial = world.robot().joint_vector(&task.robot.q_initial_rad);
        let timeout_steps = (config.command_timeout_ms * 1e-3 / world.dt_s()).floor() as u64;
        let encoder_sigma_deg = config.encoder_sigma_deg.unwrap_or(task.encoder.sigma_deg);
        let mut simulator = Self {
            intake: CommandIntake::new(&q_initial, timeout_steps),
            streams: Streams::new(config.seed),
            encoder_sigma_rad: encoder_sigma_deg.to_radians(),
            q_initial,
            episode: 0,
            seq: 0,
            following: Following::Holding,
            last_applied: None,
            counters: SimCounters::default(),
            health_seq: 0,
            heartbeat: ipc::systemd::Heartbeat::new(),
            config,
            task,
            world,
            ports,
        };
        simulator.start_episode(simulator.config.seed);
        Ok(simulator)
    }

    /// The heartbeat the loop bumps each cycle, for the systemd watchdog feeder.
    pub fn heartbeat(&self) -> ipc::systemd::Heartbeat {
        self.heartbeat.clone()
    }

    /// Runs until the configured number of steps or a termination signal.
    pub fn run(&mut self) -> Result<SimCounters, SimError> {
        let period_ns = (self.world.dt_s() * NS_PER_S as f64).round() as u64;
        let mut deadline_ns = monotonic_ns();
        self.publish_state()?;
        while !self.finished() {
            self.heartbeat.beat();
            deadline_ns += period_ns;
            match self.config.pacing {
                Pacing::RealTime => self.await_deadline(&mut deadline_ns, period_ns),
                Pacing::Lockstep => self.await_answer(),
            }
            if !self.handle_control() {
                self.advance();
            }
            self.publish_state()?;
        }
        self.publish_health(ProcessState::Stopping);
        Ok(self.counters)
    }

    /// What the simulator has counted so far.
    pub fn counters(&self) -> SimCounters {
        self.counters
    }

    fn finished(&self) -> bool {
        signals::termination_requested()
            || self
                .config
                .max_steps
                .is_some_and(|max| self.counters.steps >= max)
    }

    /// The hardware clock. In real time: CLOCK_MONOTONIC when the state is published, as a
    /// hardware bridge stamps a reading when its packet arrives. In lockstep: simulated time.
    fn stamp_ns(&self) -> u64 {
        match self.config.pacing {
            Pacing::RealTime => monotonic_ns(),
            Pacing::Lockstep => (self.seq as f64 * self.world.dt_s() * NS_PER_S as f64) as u64,
        }
    }

    fn start_episode(&mut self, seed: u64) {
        self.streams = Streams::new(seed);
        let pose = sample_object_pose(&self.task.prior, &mut self.streams.world);
        self.world.reset(&pose, &mut self.streams.world);
        self.intake.reset(&self.q_initial);
        self.episode += 1;
        self.counters.episodes += 1;
        self.last_applied = None;
        eprintln!(
            "proprio-sim: episode {} (seed {seed}), object at {:.3?}",
            self.episode,
            pose.translation.vector.as_slice()
        );
    }

    /// Real time: sleep to the absolute deadline, then take what has arrived.
    fn await_deadline(&mut self, deadline_ns: &mut u64, period_ns: u64) {
        let now = monotonic_ns();
        if now > *deadline_ns + period_ns {
            self.counters.deadline_misses += 1;
            *deadline_ns = now;
        }
        sleep_until_ns(*deadline_ns);
        self.drain_commands();
    }

    /// Lockstep: wait until the command answering the newest state arrives, or give up.
    fn await_answer(&mut self) {
        let give_up_ns = monotonic_ns() + (self.config.lockstep_wait_ms * 1e6) as u64;
        loop {
            self.drain_commands();
            if self.intake.answers(self.seq) || signals::termination_requested() {
                return;
            }
            let now = monotonic_ns();
            if now >= give_up_ns {
                self.counters.lockstep_timeouts += 1;
                return;
            }
            // Any notification (or the timeout) ends the wait; the subscriber is drained next.
            // ppoll, not iceoryx2's `timed_wait_all`: that one's socket timeout is whole
            // jiffies (up to 4 ms), and it allocates whenever it blocks.
            let wait_ns = (give_up_ns - now).min(1_000_000);
            if ipc::poll::wait_notified(&self.ports.command_ready, wait_ns) {
                let _ = self.ports.command_ready.try_wait_all(|_| {});
            }
        }
    }

    fn drain_commands(&mut self) {
        loop {
            let command = match self.ports.commands.receive() {
                Ok(Some(sample)) => *sample.payload(),
                Ok(None) => return,
                Err(e) => {
                    eprintln!("proprio-sim: receiving commands failed: {e:?}");
                    return;
                }
            };
            if let Err(rejection) = self.intake.offer(&command, self.world.robot(), self.seq) {
                self.counters.invalid_commands += 1;
                if self.counters.invalid_commands <= 10 {
                    eprintln!(
                        "proprio-sim: refused command {}: {rejection:?}",
                        command.header.seq
                    );
                }
            }
        }
    }

    /// Handles reset requests; returns whether an episode was started.
    fn handle_control(&mut self) -> bool {
        let mut reset_seed = None;
        while let Ok(Some(sample)) = self.ports.control.receive() {
            match sample.payload().validate() {
                Ok(SimCommand::Reset) => reset_seed = Some(sample.payload().seed),
                Err(e) => eprintln!("proprio-sim: refused control request: {e}"),
            }
        }
        match reset_seed {
            Some(seed) => {
                self.start_episode(seed);
                true
            }
            None => false,
        }
    }

    /// One world step with the command being followed, or holding.
    fn advance(&mut self) {
        let (setpoint, following) = self.intake.setpoint(self.world.robot(), self.seq);
        match following {
            Following::Command { age_steps } if age_steps > 0 => self.counters.late_commands += 1,
            Following::Command { .. } => {}
            Following::Holding => self.counters.holding_steps += 1,
        }
        if following != self.following {
            self.announce(following);
        }
        self.following = following;
        let terms = self.world.step(&setpoint, &mut self.streams.world);
        self.last_applied = Some((setpoint, terms));
        self.counters.steps += 1;
    }

    fn announce(&self, following: Following) {
        match following {
            Following::Holding => eprintln!(
                "proprio-sim: no command for {} ms: holding the last set-point (state {})",
                self.config.command_timeout_ms, self.seq
            ),
            Following::Command { .. } => {
                eprintln!("proprio-sim: following commands (state {})", self.seq)
            }
        }
    }

    /// Publishes the state of the current step, its notification, and its ground truth. The
    /// stamp is taken last, right before the state is sent.
    fn publish_state(&mut self) -> Result<(), SimError> {
        self.seq += 1;
        let tau = self.measured_torque();
        let stamp = StateStamp {
            seq: self.seq,
            stamp_ns: 0,
            episode: self.episode,
        };
        let mut state = measure::joint_state(
            &self.world,
            stamp,
            self.encoder_sigma_rad,
            Some(&tau),
            &mut self.streams.encoder,
        )
        .map_err(SimError::State)?;
        if self.following == Following::Holding {
            state.flags |= JointStateFlags::HOLDING_NO_COMMAND;
        }
        let mut truth = self.ground_truth();
        truth.validate().map_err(SimError::State)?;
        let stamp_ns = self.stamp_ns();
        state.header.stamp_ns = stamp_ns;
        truth.header.stamp_ns = stamp_ns;
        self.send(|p| p.state.send_copy(state).map(drop));
        self.send(|p| p.state_ready.notify().map(drop));
        self.send(|p| p.truth.send_copy(truth).map(drop));
        if self.seq.is_multiple_of(HEALTH_EVERY_STEPS) {
            let state = match self.following {
                Following::Holding => ProcessState::Degraded,
                Following::Command { .. } => ProcessState::Running,
            };
            self.publish_health(state);
        }
        Ok(())
    }

    fn send<E: std::fmt::Debug>(&mut self, op: impl FnOnce(&SimPorts) -> Result<(), E>) {
        if let Err(e) = op(&self.ports) {
            self.counters.send_failures += 1;
            if self.counters.send_failures <= 10 {
                eprintln!("proprio-sim: publishing failed: {e:?}");
            }
        }
    }

    /// The joint torque the impedance controller applies, as a torque sensor would see it.
    fn measured_torque(&self) -> JointVector {
        let Some((setpoint, terms)) = &self.last_applied else {
            let robot = self.world.robot();
            return robot.gravity_torques(&robot.forward(&self.world.robot_q()));
        };
        terms
            .stiffness
            .component_mul(&(setpoint.q_rad - self.world.robot_q()))
            - terms.damping.component_mul(&self.world.robot_qd())
            + terms.feedforward_nm
    }

    fn ground_truth(&self) -> GroundTruth {
        measure::ground_truth(&self.world, self.seq, self.episode)
    }

    /// Health of the simulator. `faults` counts refused commands, `stale_inputs` steps spent
    /// holding; `detail` is [episode, late commands, lockstep timeouts, send failures].
    fn publish_health(&mut self, state: ProcessState) {
        self.health_seq += 1;
        let c = self.counters;
        let mut health = Health::new(ProcessKind::Sim, state, self.health_seq, monotonic_ns());
        health.cycles = c.steps;
        health.deadline_misses = c.deadline_misses;
        health.faults = c.invalid_commands;
        health.stale_inputs = c.holding_steps;
        health.detail = [
            u64::from(self.episode),
            c.late_commands,
            c.lockstep_timeouts,
            c.send_failures,
        ];
        self.send(|p| p.health.send_copy(health).map(drop));
    }
}
