//! iceoryx2 one-way latency across processes: `proprio ipc-probe` publishes a `JointState` every
//! 5 ms, stamped on CLOCK_MONOTONIC right before the send, and notifies; the benchmark process
//! wakes on the notification and records receipt − stamp. Both run under their own service
//! prefix, so they do not disturb the stack.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use hdrhistogram::Histogram;
use ipc::clock::{monotonic_ns, sleep_until_ns};
use ipc::rt_setup::{RtRequest, apply};
use ipc::{Ipc, IpcError};
use shm_types::{Channel, JointState};

/// Send period of the probe (ns): the hardware role's.
const PERIOD_NS: u64 = 5_000_000;

fn real_time(process: &'static str, core: usize, priority: i32) {
    // Refused steps only warn: the probe measures whatever the host gives.
    let _ = apply(&RtRequest {
        process,
        lock_memory: false,
        cpu_core: Some(core),
        fifo_priority: Some(priority),
        allow_non_rt: true,
    });
}

/// The publishing side (`proprio ipc-probe`): sends for `seconds`, pinned to `core` at
/// SCHED_FIFO `priority` where the host allows.
pub fn publish(prefix: &str, seconds: f64, core: usize, priority: i32) -> Result<u64, IpcError> {
    let ipc = Ipc::new("proprio-ipc-probe", prefix)?;
    let publisher = ipc.publisher::<JointState>(Channel::JointState)?;
    let notifier = ipc.notifier(Channel::JointStateReady)?;
    real_time("proprio-ipc-probe", core, priority);
    let q = [0.0; 7];
    let end_ns = monotonic_ns() + (seconds * 1e9) as u64;
    let mut deadline_ns = monotonic_ns();
    let mut seq = 0;
    while deadline_ns < end_ns && !ipc::signals::termination_requested() {
        deadline_ns += PERIOD_NS;
        sleep_until_ns(deadline_ns);
        seq += 1;
        let Ok(mut state) = JointState::new(seq, 0, 1, &q, None) else {
            continue;
        };
        state.header.stamp_ns = monotonic_ns();
        let _ = publisher.send_copy(state);
        let _ = notifier.notify();
    }
    Ok(seq)
}

/// The receiving side, in a thread of the benchmark process.
pub struct Receiver {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<Histogram<u64>, String>>>,
}

impl Receiver {
    /// Subscribes under `prefix` (before the publisher starts); pinned like the publisher.
    pub fn start(prefix: &str, core: usize, priority: i32) -> Result<Self, String> {
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let stop = Arc::new(AtomicBool::new(false));
        let stop_flag = stop.clone();
        let prefix = prefix.to_string();
        let thread = std::thread::spawn(move || {
            let open = || -> Result<_, IpcError> {
                let ipc = Ipc::new("proprio-bench-receiver", &prefix)?;
                let states = ipc.subscriber::<JointState>(Channel::JointState)?;
                let listener = ipc.listener(Channel::JointStateReady)?;
                Ok((ipc, states, listener))
            };
            let (_ipc, states, listener) = match open() {
                Ok(ports) => {
                    let _ = ready_tx.send(Ok(()));
                    ports
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e.to_string()));
                    return Err(e.to_string());
                }
            };
            real_time("proprio-bench-receiver", core, priority);
            let mut histogram = ipc::histogram::new_ns();
            while !stop_flag.load(Ordering::Relaxed) {
                let _ = listener.timed_wait_all(|_| {}, Duration::from_millis(50));
                while let Ok(Some(sample)) = states.receive() {
                    let latency = monotonic_ns().saturating_sub(sample.payload().header.stamp_ns);
                    ipc::histogram::record(&mut histogram, latency);
                }
            }
            Ok(histogram)
        });
        ready_rx
            .recv_timeout(Duration::from_secs(10))
            .map_err(|_| "the probe receiver did not start".to_string())??;
        Ok(Self {
            stop,
            thread: Some(thread),
        })
    }

    /// Stops and returns what was measured.
    pub fn finish(mut self) -> Result<Histogram<u64>, String> {
        self.stop.store(true, Ordering::Relaxed);
        self.thread
            .take()
            .expect("finished once")
            .join()
            .map_err(|_| "the receiver thread panicked".to_string())?
    }
}
