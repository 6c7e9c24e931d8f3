//! The policy-host process: the latest belief in, a controller choice out, at 2 Hz.
//!
//! Each decision takes the newest valid `Belief`, turns it into features (the layout shared with
//! training, [`crate::features`]), runs the network under tract and publishes the arg-max (or,
//! with an exploration ε, now and then a random controller: [`Exploration`]) as a
//! `ControllerChoice` that carries the Q-values and the belief's sequence number. A belief that
//! says the estimator started afresh (a new episode, or a restart) is decided on at once, so the
//! first choice of an episode does not wait for the next period. A belief re-anchored after
//! skipped input is not a fresh start ([`starts_afresh`]): deciding early on those made the host
//! choose faster than 2 Hz whenever the estimator fell behind. Without a fresh belief nothing
//! is published: rt-loop keeps the last choice, and holds when that grows stale.
//!
//! With a handover (`--handover-script`, not the paper's method), a script chooses instead of
//! the network from a given decision of each episode on, counted from the belief that starts
//! the episode afresh; its choices carry no Q-values.
//!
//! tract allocates on every run; this process is not the real-time loop, so that is acceptable.
//! Its plan, the input tensor's buffer and the output vector are built once and reused.

use std::path::{Path, PathBuf};
use std::time::Duration;

use hdrhistogram::Histogram;
use ipc::clock::monotonic_ns;
use ipc::{Ipc, IpcError, Publisher, Subscriber, signals};
use shm_types::{
    Belief, BeliefFlags, Channel, ControllerChoice, Health, ProcessKind, ProcessState,
};

use crate::episode::chooser::{Decision, Exploration};
use crate::episode::script::{HandoverPlan, ScriptCursor};
use crate::features::{BELIEF_LAYOUT, FeatureLayout};
use crate::onnx::PolicyMetadata;
use crate::policy::{Policy, PolicyError};
use model::task::Task;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Loads a belief policy for `task` as the process runs it: the estimator's default number of
/// mixture components, and the controllers rt-loop builds from the task's target grid.
pub fn load_for_task(path: &Path, task: &Task) -> Result<(Policy, FeatureLayout), PolicyError> {
    let robot = task
        .robot_model()
        .map_err(|e| PolicyError::Task(e.to_string()))?;
    let components = estimator::EstimatorConfig::default().components;
    let cycle = rt_loop::setup::build_cycle(task, &rt_loop::config::RtConfig::default())
        .map_err(|e| PolicyError::Task(e.to_string()))?;
    let layout = FeatureLayout::of(task, robot.dof(), components);
    let expected = PolicyMetadata {
        task: task.name.clone(),
        layout: BELIEF_LAYOUT.into(),
        n_joints: layout.n_joints,
        n_components: layout.n_components,
        n_controllers: cycle.grid().n_controllers(components),
    };
    Ok((Policy::load(path, &expected)?, layout))
}

/// Whether a belief with `flags` comes from a filter that started afresh (a new episode or a
/// restart): re-initialised, but not merely re-anchored after skipped input.
pub fn starts_afresh(flags: u32) -> bool {
    flags & BeliefFlags::REINITIALISED != 0 && flags & BeliefFlags::SKIPPED_INPUT == 0
}

/// The process's ports.
pub struct HostPorts {
    _ipc: Ipc,
    belief: Subscriber<Belief>,
    choice: Publisher<ControllerChoice>,
    health: Publisher<Health>,
}

impl HostPorts {
    /// Opens (or creates) the services under `prefix`.
    pub fn open(prefix: &str) -> Result<Self, IpcError> {
        let ipc = Ipc::new("proprio-policy-host", prefix)?;
        Ok(Self {
            belief: ipc.subscriber(Channel::Belief)?,
            choice: ipc.publisher(Channel::ControllerChoice)?,
            health: ipc.publisher(Channel::Health(ProcessKind::PolicyHost))?,
            _ipc: ipc,
        })
    }
}

/// Settings of the loop.
#[derive(Clone, Debug, PartialEq)]
pub struct HostParams {
    /// Time between decisions (the paper: 0.5 s).
    pub period_ns: u64,
    /// Stop after this many choices, if set.
    pub max_choices: Option<u64>,
    /// Where the latency histogram goes.
    pub output_dir: PathBuf,
    /// Exploration ε: a random controller with this probability at a decision (0: greedy).
    pub epsilon: f64,
    /// Each random controller is kept for up to this many decisions (1: a new choice at each).
    pub exploration_hold: u32,
    /// The greedy choice keeps the controller before unless another's Q-value is higher by this
    /// much (0: the plain argmax; see [`Exploration::with_switch_margin`]).
    pub switch_margin: f32,
    /// Seed of the exploration.
    pub seed: u64,
    /// A script that chooses instead of the network from a decision of each episode on (not
    /// the paper's method; `docs/decisions/0022-scripted-handover.md`).
    pub handover: Option<HandoverPlan>,
}

/// What the process counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct HostCounters {
    /// Choices published.
    pub choices: u64,
    /// Beliefs that failed validation or feature extraction.
    pub rejected: u64,
    /// Decision times with no belief newer than the last one used.
    pub stale: u64,
    /// Inference failures.
    pub inference_failures: u64,
    /// Publications that failed.
    pub send_failures: u64,
}

/// The running policy host.
pub struct PolicyHost {
    policy: Policy,
    layout: FeatureLayout,
    ports: HostPorts,
    params: HostParams,
    counters: HostCounters,
    latency: Histogram<u64>,
    features: Vec<f32>,
    q: Vec<f32>,
    latest: Option<Belief>,
    used_seq: Option<u64>,
    next_due_ns: u64,
    health_seq: u64,
    heartbeat: ipc::systemd::Heartbeat,
    exploration: Exploration,
    rng: ChaCha8Rng,
    /// Choices published since the belief that started the episode afresh.
    episode_choices: u32,
    /// Where the handover's script is, with a handover.
    script_cursor: Option<ScriptCursor>,
}

/// The handover's script at its first step, with a handover.
fn script_start(params: &HostParams) -> Option<ScriptCursor> {
    params
        .handover
        .as_ref()
        .map(|h| ScriptCursor::start(&h.script))
}

/// How often the loop looks for a re-initialised belief between decisions.
const POLL: Duration = Duration::from_millis(5);

impl PolicyHost {
    /// Assembles the process; `policy` was checked against `layout` at load.
    pub fn new(
        policy: Policy,
        layout: FeatureLayout,
        ports: HostPorts,
        params: HostParams,
    ) -> Self {
        let n_controllers = policy.metadata().n_controllers;
        let seed = params.seed;
        let exploration = Exploration::new(params.epsilon, params.exploration_hold)
            .with_switch_margin(params.switch_margin);
        Self {
            features: vec![0.0; layout.belief_len()],
            q: vec![0.0; n_controllers],
            latency: ipc::histogram::new_ns(),
            policy,
            layout,
            ports,
            counters: HostCounters::default(),
            latest: None,
            used_seq: None,
            next_due_ns: 0,
            health_seq: 0,
            heartbeat: ipc::systemd::Heartbeat::new(),
            exploration,
            rng: ChaCha8Rng::seed_from_u64(seed),
            episode_choices: 0,
            script_cursor: script_start(&params),
            params,
        }
    }

    /// What the process counted.
    pub fn counters(&self) -> &HostCounters {
        &self.counters
    }

    /// The heartbeat the loop bumps each cycle, for the systemd watchdog feeder.
    pub fn heartbeat(&self) -> ipc::systemd::Heartbeat {
        self.heartbeat.clone()
    }

    /// Runs until SIGINT/SIGTERM or the configured number of choices.
    pub fn run(&mut self) {
        self.publish_health(ProcessState::Starting);
        while !self.finished() {
            self.heartbeat.beat();
            self.poll();
            std::thread::sleep(POLL);
        }
        self.publish_health(ProcessState::Stopping);
    }

    fn finished(&self) -> bool {
        signals::termination_requested()
            || self
                .params
                .max_choices
                .is_some_and(|max| self.counters.choices >= max)
    }

    /// Takes the waiting beliefs and decides if a decision is due; returns whether it decided.
    pub fn poll(&mut self) -> bool {
        let restarted = self.receive();
        if restarted {
            // A new episode (or a restarted estimator): a random controller held for the old
            // belief is not carried over, and a handover counts from here.
            self.exploration.drop_hold();
            self.episode_choices = 0;
            self.script_cursor = script_start(&self.params);
        }
        let now = monotonic_ns();
        // An early decision at most every fifth of a period: a filter that re-initialises often
        // (falling behind under load) must not turn the policy into a fast one.
        let early = restarted && now + self.params.period_ns * 4 / 5 >= self.next_due_ns;
        if !(early || now >= self.next_due_ns) {
            return false;
        }
        self.next_due_ns = now + self.params.period_ns;
        let decided = self.decide();
        if self.health_seq == 0 || (self.counters.choices + self.counters.stale).is_multiple_of(4) {
            let state = if decided {
                ProcessState::Running
            } else {
                ProcessState::Degraded
            };
            self.publish_health(state);
        }
        decided
    }

    /// Keeps the newest valid belief; returns whether one of the new ones re-initialised.
    fn receive(&mut self) -> bool {
        let mut restarted = false;
        while let Ok(Some(sample)) = self.ports.belief.receive() {
            let belief = *sample.payload();
            if belief.validate().is_err() {
                self.counters.rejected += 1;
                continue;
            }
            restarted |= starts_afresh(belief.flags);
            self.latest = Some(belief);
        }
        restarted
    }

    fn decide(&mut self) -> bool {
        let Some(belief) = self.latest else {
            self.counters.stale += 1;
            return false;
        };
        if self.used_seq == Some(belief.header.seq) {
            self.counters.stale += 1;
            return false;
        }
        self.used_seq = Some(belief.header.seq);
        let start = monotonic_ns();
        if self
            .layout
            .write_belief(&belief, &mut self.features)
            .is_err()
        {
            self.counters.rejected += 1;
            return false;
        }
        if self.policy.q_values(&self.features, &mut self.q).is_err() {
            self.counters.inference_failures += 1;
            return false;
        }
        let (index, q_values) = match self.handover_choice() {
            None => (
                self.exploration.choose(&self.q, &mut self.rng),
                Some(&self.q[..]),
            ),
            Some(Ok(index)) => (index, None),
            Some(Err(_)) => {
                self.counters.rejected += 1;
                return false;
            }
        };
        let choice = ControllerChoice::new(
            self.counters.choices + 1,
            monotonic_ns(),
            belief.header.seq,
            index as u32,
            self.q.len() as u32,
            q_values,
        );
        ipc::histogram::record(&mut self.latency, monotonic_ns().saturating_sub(start));
        match choice.map(|c| self.ports.choice.send_copy(c)) {
            Ok(Ok(_)) => {
                self.counters.choices += 1;
                self.episode_choices = self.episode_choices.saturating_add(1);
                true
            }
            _ => {
                self.counters.send_failures += 1;
                false
            }
        }
    }

    /// The script's controller for this decision once the episode's handover is due (no
    /// Q-values go with it), if the host has a handover.
    fn handover_choice(&mut self) -> Option<Result<usize, PolicyError>> {
        let plan = self.params.handover.as_ref()?;
        let cursor = self.script_cursor.as_mut()?;
        if self.episode_choices < plan.after_decisions {
            return None;
        }
        let decision = Decision {
            features: &self.features,
            n_controllers: self.q.len(),
        };
        Some(cursor.next(&plan.script, &decision))
    }

    /// The host's health: `cycles` counts choices, `faults` rejected beliefs and inference
    /// failures, `stale_inputs` decisions without a new belief; `detail` is [send failures,
    /// inference p50 (ns), inference p99 (ns), 0].
    fn publish_health(&mut self, state: ProcessState) {
        self.health_seq += 1;
        let mut health = Health::new(
            ProcessKind::PolicyHost,
            state,
            self.health_seq,
            monotonic_ns(),
        );
        health.cycles = self.counters.choices;
        health.faults = self.counters.rejected + self.counters.inference_failures;
        health.stale_inputs = self.counters.stale;
        health.detail = [
            self.counters.send_failures,
            self.latency.value_at_quantile(0.5),
            self.latency.value_at_quantile(0.99),
            0,
        ];
        if self.ports.health.send_copy(health).is_err() {
            self.counters.send_failures += 1;
        }
    }

    /// One line of what happened, and the latency histogram written as `.hgrm`.
    pub fn finish(&self) -> String {
        let dir = &self.params.output_dir;
        ipc::histogram::write_hgrm_or_report(
            "proprio-policy-host",
            dir,
            "policy-host-inference.hgrm",
            &self.latency,
        );
        let c = &self.counters;
        format!(
            "choices {}, rejected {}, stale {}, inference failures {}, send failures {}; {}",
            c.choices,
            c.rejected,
            c.stale,
            c.inference_failures,
            c.send_failures,
            ipc::histogram::summary("belief -> choice", &self.latency),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_fresh_start_is_decided_on_early() {
        assert!(starts_afresh(BeliefFlags::REINITIALISED));
        assert!(starts_afresh(
            BeliefFlags::REINITIALISED | BeliefFlags::STARVATION
        ));
        assert!(!starts_afresh(
            BeliefFlags::REINITIALISED | BeliefFlags::SKIPPED_INPUT
        ));
        assert!(!starts_afresh(BeliefFlags::SKIPPED_INPUT));
        assert!(!starts_afresh(0));
    }
}
