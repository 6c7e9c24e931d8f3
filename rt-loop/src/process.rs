//! The rt-loop process: the cycle over iceoryx2, with timing, health and dumps.
//!
//! Per state: wake ([`crate::wake`]), take the newest belief and choice, tick, send the command
//! and notify, send the step record, record the timings. Everything after the command is sent
//! is bookkeeping that allocates nothing either; writing files happens only on request
//! (SIGUSR1), at exit, or in the fault-dump writer thread.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

use ipc::clock::monotonic_ns;
use ipc::signals;
use shm_types::{Health, JointState, ProcessKind, ProcessState, StepRecord};

use crate::recorder::{DumpSlot, write_dump};
use crate::setup::RtPorts;
use crate::tick::{Cycle, Fallback, TickOutput};
use crate::timing::{self, Histograms};
use crate::wake::{Arrival, WakeParams, Waker};

/// What the process counted beyond the cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ProcessCounters {
    /// Commands sent later than the deadline after their state's stamp.
    pub deadline_misses: u64,
    /// Publications that failed.
    pub send_failures: u64,
    /// Fault dumps dropped because the writer was still busy.
    pub dumps_dropped: u64,
    /// Fault dumps handed to the writer.
    pub dumps_written: u64,
}

/// Settings of the process loop.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopParams {
    /// Wake-up.
    pub wake: WakeParams,
    /// Deadline from a state's stamp to its command (ns).
    pub deadline_ns: u64,
    /// Publish health every this many cycles.
    pub health_every_cycles: u64,
    /// Stop after this many cycles, if set.
    pub max_cycles: Option<u64>,
    /// Where histograms and dumps go.
    pub output_dir: PathBuf,
}

/// The running process.
pub struct RtProcess {
    cycle: Cycle,
    ports: RtPorts,
    waker: Waker,
    params: LoopParams,
    histograms: Histograms,
    counters: ProcessCounters,
    dump_slot: Arc<DumpSlot>,
    dump_writer: Option<JoinHandle<()>>,
    stop_dump_writer: Arc<AtomicBool>,
    health_seq: u64,
    heartbeat: ipc::systemd::Heartbeat,
    last_received_ns: Option<u64>,
}

impl RtProcess {
    /// Assembles the process from what setup built, and starts the dump writer thread.
    pub fn new(cycle: Cycle, ports: RtPorts, params: LoopParams) -> Self {
        let dump_slot = DumpSlot::new();
        let stop_dump_writer = Arc::new(AtomicBool::new(false));
        let dump_writer = Some(spawn_dump_writer(
            Arc::clone(&dump_slot),
            Arc::clone(&stop_dump_writer),
            params.output_dir.clone(),
        ));
        Self {
            waker: Waker::new(params.wake),
            cycle,
            ports,
            params,
            histograms: Histograms::new(),
            counters: ProcessCounters::default(),
            dump_slot,
            dump_writer,
            stop_dump_writer,
            health_seq: 0,
            heartbeat: ipc::systemd::Heartbeat::new(),
            last_received_ns: None,
        }
    }

    /// The cycle, for its counters.
    pub fn cycle(&self) -> &Cycle {
        &self.cycle
    }

    /// The histograms.
    pub fn histograms(&self) -> &Histograms {
        &self.histograms
    }

    /// What the process counted.
    pub fn counters(&self) -> &ProcessCounters {
        &self.counters
    }

    /// How its wake-ups happened.
    pub fn wake_counters(&self) -> &crate::wake::WakeCounters {
        self.waker.counters()
    }

    /// The heartbeat the loop bumps each cycle, for the systemd watchdog feeder.
    pub fn heartbeat(&self) -> ipc::systemd::Heartbeat {
        self.heartbeat.clone()
    }

    /// Runs until SIGINT/SIGTERM or the configured number of cycles.
    pub fn run(&mut self) {
        self.publish_health(ProcessState::Starting);
        while !self.finished() {
            self.heartbeat.beat();
            self.step_once();
            if signals::take_dump_request() {
                self.write_histograms("requested");
            }
        }
        self.publish_health(ProcessState::Stopping);
    }

    fn finished(&self) -> bool {
        signals::termination_requested()
            || self
                .params
                .max_cycles
                .is_some_and(|max| self.cycle.counters().cycles >= max)
    }

    /// Waits for the next state and runs one cycle on it; returns whether a state came.
    pub fn step_once(&mut self) -> bool {
        match self.waker.next_state(&self.ports) {
            Some(arrival) => {
                self.one_cycle(&arrival);
                true
            }
            None => false,
        }
    }

    /// One cycle: inputs, tick, outputs, bookkeeping.
    fn one_cycle(&mut self, arrival: &Arrival) {
        self.drain_inputs();
        let Some(output) = self.cycle.tick(&arrival.state) else {
            return;
        };
        self.send(&arrival.state, &output);
        let sent_ns = monotonic_ns();
        self.record_timing(arrival, &output, sent_ns);
        if output.fault_started {
            self.dump_fault(output.fallback);
        }
        let cycles = self.cycle.counters().cycles;
        if cycles.is_multiple_of(self.params.health_every_cycles) {
            let state = if output.fallback.is_some() {
                ProcessState::Degraded
            } else {
                ProcessState::Running
            };
            self.publish_health(state);
        }
    }

    fn drain_inputs(&mut self) {
        while let Ok(Some(sample)) = self.ports.belief.receive() {
            self.cycle.offer_belief(sample.payload());
        }
        while let Ok(Some(sample)) = self.ports.choice.receive() {
            self.cycle.offer_choice(sample.payload());
        }
    }

    fn send(&mut self, state: &JointState, output: &TickOutput) {
        let command_ok = self.ports.command.send_copy(output.command).is_ok();
        let notify_ok = self.ports.command_ready.notify().is_ok();
        let record_ok = match StepRecord::new(state, &output.command) {
            Ok(record) => self.ports.step_record.send_copy(record).is_ok(),
            // An invalid state cannot be paired; the estimator must not see it.
            Err(_) => true,
        };
        self.counters.send_failures +=
            u64::from(!command_ok) + u64::from(!notify_ok) + u64::from(!record_ok);
    }

    fn record_timing(&mut self, arrival: &Arrival, output: &TickOutput, sent_ns: u64) {
        let h = &mut self.histograms;
        let stamp = arrival.state.header.stamp_ns;
        // The stamp is comparable only when the hardware role stamps with this host's
        // monotonic clock (real time); a lockstep simulator stamps simulated time.
        if stamp <= sent_ns && sent_ns - stamp < 1_000_000_000 {
            let latency = sent_ns - stamp;
            timing::record(&mut h.state_to_command, latency);
            if latency > self.params.deadline_ns {
                self.counters.deadline_misses += 1;
            }
        }
        let compute = sent_ns.saturating_sub(arrival.received_ns);
        timing::record(&mut h.compute, compute);
        if let Some(last) = self.last_received_ns {
            let interval = arrival.received_ns.saturating_sub(last);
            timing::record(
                &mut h.period_jitter,
                interval.abs_diff(self.params.wake.period_ns),
            );
        }
        self.last_received_ns = Some(arrival.received_ns);
        if output.qp_ns > 0 {
            timing::record(&mut h.qp_solve, output.qp_ns);
        }
        if let Some(age) = output.belief_age_ns {
            timing::record(&mut h.belief_age, age);
        }
        if let Some(age) = output.choice_age_ns {
            timing::record(&mut h.choice_age, age);
        }
        if let Some(record) = self.cycle.recorder_mut().last_mut() {
            record.compute_ns = compute;
        }
    }

    fn dump_fault(&mut self, reason: Option<Fallback>) {
        if self.dump_slot.offer(self.cycle.recorder(), reason) {
            self.counters.dumps_written += 1;
        } else {
            self.counters.dumps_dropped += 1;
        }
    }

    /// rt-loop's health: `faults` counts faulted cycles, `stale_inputs` stale beliefs and
    /// choices; `detail` is [skipped states, guard replacements, refused inputs, load-limit
    /// cycles] (send failures are in the final summary). A supervisor ends an episode as failed
    /// when the load-limit count grows (as the lockstep runner does).
    fn publish_health(&mut self, state: ProcessState) {
        self.health_seq += 1;
        let c = self.cycle.counters();
        let mut health = Health::new(ProcessKind::RtLoop, state, self.health_seq, monotonic_ns());
        health.cycles = c.cycles;
        health.deadline_misses = self.counters.deadline_misses;
        health.faults = c.faulted_cycles();
        health.stale_inputs = c.fallbacks[Fallback::StaleBelief { age_ms: 0 }.kind()]
            + c.fallbacks[Fallback::StaleChoice { age_ms: 0 }.kind()];
        health.detail = [
            c.skipped_states,
            c.guard_replacements,
            c.refused_beliefs + c.refused_choices,
            c.fallbacks[Fallback::LoadLimit { joint: 0 }.kind()],
        ];
        if self.ports.health.send_copy(health).is_err() {
            self.counters.send_failures += 1;
        }
    }

    /// Writes every histogram to the output folder and prints their summaries.
    pub fn write_histograms(&self, why: &str) {
        match timing::write_all(&self.params.output_dir, "rt-loop-", &self.histograms) {
            Ok(paths) => eprintln!(
                "proprio-rt-loop: histograms written ({why}) to {}",
                paths
                    .first()
                    .and_then(|p| p.parent())
                    .map_or_else(String::new, |p| p.display().to_string())
            ),
            Err(e) => eprintln!("proprio-rt-loop: cannot write histograms: {e}"),
        }
        for (name, h) in self.histograms.named() {
            eprintln!("proprio-rt-loop: {}", timing::summary(name, h));
        }
    }

    /// The one-line summary printed at exit.
    pub fn summary(&self) -> String {
        let c = self.cycle.counters();
        let faults: Vec<String> = Fallback::KIND_NAMES
            .iter()
            .zip(c.fallbacks)
            .filter(|(_, n)| *n > 0)
            .map(|(name, n)| format!("{name} {n}"))
            .collect();
        let [p50, p99, p999, _, max] = timing::percentiles_us(&self.histograms.state_to_command);
        let w = self.waker.counters();
        format!(
            "cycles {}, deadline misses {}, skipped states {}, faulted cycles {} [{}], state→command p50 {p50:.1} µs p99 {p99:.1} µs p99.9 {p999:.1} µs max {max:.1} µs, woken by poll {} by event {} (poll windows missed {})",
            c.cycles,
            self.counters.deadline_misses,
            c.skipped_states,
            c.faulted_cycles(),
            faults.join(", "),
            w.by_poll,
            w.by_event,
            w.poll_windows_missed
        )
    }

    /// Stops the dump writer after it has written what is pending.
    pub fn shutdown(&mut self) {
        self.stop_dump_writer.store(true, Ordering::SeqCst);
        if let Some(writer) = self.dump_writer.take() {
            let _ = writer.join();
        }
    }
}

fn spawn_dump_writer(slot: Arc<DumpSlot>, stop: Arc<AtomicBool>, dir: PathBuf) -> JoinHandle<()> {
    std::thread::Builder::new()
        .name("fault-dump".to_string())
        .spawn(move || {
            loop {
                let stopping = stop.load(Ordering::SeqCst);
                if let Some((records, reason)) = slot.take() {
                    match write_dump(&dir, &records, reason) {
                        Ok(path) => eprintln!("proprio-rt-loop: fault {reason:?}: flight recorder written to {}", path.display()),
                        Err(e) => eprintln!("proprio-rt-loop: fault {reason:?}: cannot write the flight recorder: {e}"),
                    }
                }
                if stopping {
                    return;
                }
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
        })
        .expect("the dump writer thread starts")
}
