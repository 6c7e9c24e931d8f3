//! The estimator process: step records in, beliefs out, over iceoryx2.
//!
//! Every record it processes yields one belief, stamped with the record's sequence number. It
//! never queues without bound: the subscriber keeps the 16 newest records (older ones are
//! overwritten). When several wait, it propagates the particles through up to `max_catch_up`
//! of the older ones (their commands are needed to move the particles; their measurements are
//! not) and weighs and compresses with the newest only; records beyond that are dropped, the
//! particles' arms are re-anchored at the measurement, and the belief says so
//! (`SKIPPED_INPUT`, `REINITIALISED`).

use std::path::PathBuf;
use std::time::Duration;

use hdrhistogram::Histogram;
use ipc::clock::monotonic_ns;
use ipc::{Ipc, IpcError, Publisher, Subscriber, signals};
use shm_types::{Belief, BeliefFlags, Channel, Health, ProcessKind, ProcessState, StepRecord};

use crate::filter::{ParticleFilter, Rejection};

/// The estimator's ports.
pub struct EstimatorPorts {
    _ipc: Ipc,
    records: Subscriber<StepRecord>,
    belief: Publisher<Belief>,
    health: Publisher<Health>,
}

impl EstimatorPorts {
    /// Opens (or creates) the services under `prefix`.
    pub fn open(prefix: &str) -> Result<Self, IpcError> {
        let ipc = Ipc::new("proprio-estimator", prefix)?;
        Ok(Self {
            records: ipc.subscriber(Channel::StepRecord)?,
            belief: ipc.publisher(Channel::Belief)?,
            health: ipc.publisher(Channel::Health(ProcessKind::Estimator))?,
            _ipc: ipc,
        })
    }
}

/// What the process counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ProcessCounters {
    /// Beliefs published.
    pub beliefs: u64,
    /// Records refused by the filter.
    pub refused: u64,
    /// Records propagated through without their measurement, to catch up.
    pub caught_up: u64,
    /// Records dropped because the estimator was too far behind.
    pub dropped: u64,
    /// Publications that failed.
    pub send_failures: u64,
}

/// Settings of the loop.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopParams {
    /// Older records propagated one by one when behind.
    pub max_catch_up: usize,
    /// Stop after this many beliefs, if set.
    pub max_steps: Option<u64>,
    /// Where the histograms go.
    pub output_dir: PathBuf,
}

/// The running estimator.
pub struct EstimatorProcess {
    filter: ParticleFilter,
    ports: EstimatorPorts,
    params: LoopParams,
    counters: ProcessCounters,
    step_time: Histogram<u64>,
    pending: Vec<StepRecord>,
    health_seq: u64,
    heartbeat: ipc::systemd::Heartbeat,
}

/// How long to sleep when no record waits (the hardware period is 5 ms).
const IDLE_SLEEP: Duration = Duration::from_micros(200);

impl EstimatorProcess {
    /// Assembles the process.
    pub fn new(filter: ParticleFilter, ports: EstimatorPorts, params: LoopParams) -> Self {
        Self {
            step_time: ipc::histogram::new_ns(),
            filter,
            ports,
            params,
            counters: ProcessCounters::default(),
            pending: Vec::with_capacity(32),
            health_seq: 0,
            heartbeat: ipc::systemd::Heartbeat::new(),
        }
    }

    /// What the process counted.
    pub fn counters(&self) -> &ProcessCounters {
        &self.counters
    }

    /// The heartbeat the loop bumps each cycle, for the systemd watchdog feeder.
    pub fn heartbeat(&self) -> ipc::systemd::Heartbeat {
        self.heartbeat.clone()
    }

    /// Runs until SIGINT/SIGTERM or the configured number of beliefs.
    pub fn run(&mut self) {
        self.publish_health(ProcessState::Starting);
        while !self.finished() {
            self.heartbeat.beat();
            if !self.step_once() {
                std::thread::sleep(IDLE_SLEEP);
            }
        }
        self.publish_health(ProcessState::Stopping);
    }

    fn finished(&self) -> bool {
        signals::termination_requested()
            || self
                .params
                .max_steps
                .is_some_and(|max| self.counters.beliefs >= max)
    }

    /// Takes every waiting record and processes the newest; returns whether there was any.
    pub fn step_once(&mut self) -> bool {
        self.pending.clear();
        while let Ok(Some(sample)) = self.ports.records.receive() {
            self.pending.push(*sample.payload());
        }
        let Some(newest) = self.pending.pop() else {
            return false;
        };
        let start = monotonic_ns();
        let behind = self.catch_up();
        match self.filter.step(&newest) {
            Ok(report) => {
                let mut belief = report.belief;
                if behind {
                    belief.flags |= BeliefFlags::SKIPPED_INPUT;
                }
                self.publish(&belief);
            }
            Err(rejection) => self.refused(&newest, rejection),
        }
        ipc::histogram::record(&mut self.step_time, monotonic_ns().saturating_sub(start));
        true
    }

    /// Propagates through the older waiting records (at most `max_catch_up`, the newest of
    /// them); returns whether any record was not weighed.
    fn catch_up(&mut self) -> bool {
        let waiting = self.pending.len();
        if waiting == 0 {
            return false;
        }
        let dropped = waiting.saturating_sub(self.params.max_catch_up);
        self.counters.dropped += dropped as u64;
        for i in dropped..waiting {
            let record = self.pending[i];
            match self.filter.propagate_only(&record) {
                Ok(_) => self.counters.caught_up += 1,
                Err(rejection) => self.refused(&record, rejection),
            }
        }
        true
    }

    fn refused(&mut self, record: &StepRecord, rejection: Rejection) {
        self.counters.refused += 1;
        if self.counters.refused <= 10 {
            eprintln!(
                "proprio-estimator: refused record {}: {rejection:?}",
                record.header.seq
            );
        }
    }

    fn publish(&mut self, belief: &Belief) {
        if self.ports.belief.send_copy(*belief).is_err() {
            self.counters.send_failures += 1;
        }
        self.counters.beliefs += 1;
        if self.counters.beliefs.is_multiple_of(40) {
            let state = if belief.flags
                & (BeliefFlags::STARVATION
                    | BeliefFlags::LIKELIHOOD_DEGENERATE
                    | BeliefFlags::INCONSISTENT)
                != 0
            {
                ProcessState::Degraded
            } else {
                ProcessState::Running
            };
            self.publish_health(state);
        }
    }

    /// The estimator's health: `cycles` counts beliefs, `faults` refused records,
    /// `stale_inputs` dropped records; `detail` is [caught-up records, starved steps,
    /// degenerate steps, re-initialisations].
    fn publish_health(&mut self, state: ProcessState) {
        self.health_seq += 1;
        let f = self.filter.counters();
        let mut health = Health::new(
            ProcessKind::Estimator,
            state,
            self.health_seq,
            monotonic_ns(),
        );
        health.cycles = self.counters.beliefs;
        health.faults = self.counters.refused;
        health.stale_inputs = self.counters.dropped;
        health.detail = [
            self.counters.caught_up,
            f.starved_steps,
            f.degenerate_steps,
            f.reinitialisations,
        ];
        if self.ports.health.send_copy(health).is_err() {
            self.counters.send_failures += 1;
        }
    }

    /// One line of what happened, and the step-time histogram written as `.hgrm`.
    pub fn finish(&self) -> String {
        let dir = &self.params.output_dir;
        ipc::histogram::write_hgrm_or_report(
            "proprio-estimator",
            dir,
            "estimator-step_time.hgrm",
            &self.step_time,
        );
        let h = &self.step_time;
        let f = self.filter.counters();
        format!(
            "beliefs {}, refused {}, caught up {}, dropped {}, starved {}, degenerate {}, step time p50 {:.0} µs p99 {:.0} µs max {:.0} µs, copies roughened in contact {} (jitters turned down {})",
            self.counters.beliefs,
            self.counters.refused,
            self.counters.caught_up,
            self.counters.dropped,
            f.starved_steps,
            f.degenerate_steps,
            h.value_at_quantile(0.5) as f64 / 1e3,
            h.value_at_quantile(0.99) as f64 / 1e3,
            h.max() as f64 / 1e3,
            f.roughened_in_contact,
            f.refused_contact_jitters,
        )
    }
}
