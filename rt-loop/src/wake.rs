//! Waking for each `JointState` within a bounded latency, without a WaitSet (it allocates on
//! every wake-up).
//!
//! * Event: sleep on the hardware role's `joint_state/ready` notification (a Unix datagram).
//!   Measured here at about 50 µs median and up to milliseconds in the tail.
//! * Poll: the hardware role's period is known, so sleep (absolute deadline) until `margin`
//!   before the next state is due, then poll the subscriber (under 1 µs per poll) until it
//!   arrives or `window` after it was due; then fall back to the event. This trades a little CPU
//!   (the margin, every cycle) for the poll's sub-microsecond wake-up.
//!
//! See docs/decisions/0006-wake-up.md for the measurements.

use std::time::Duration;

use ipc::clock::{monotonic_ns, sleep_until_ns};
use shm_types::JointState;

use crate::config::WakeMode;
use crate::setup::RtPorts;

/// How long one event wait lasts before the loop checks for termination.
const EVENT_TIMEOUT: Duration = Duration::from_millis(20);

/// Wake-up settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WakeParams {
    /// Event or poll.
    pub mode: WakeMode,
    /// Nominal period of the hardware role (ns).
    pub period_ns: u64,
    /// Poll: start this long before the state is due (ns).
    pub margin_ns: u64,
    /// Poll: give up this long after the state was due (ns).
    pub window_ns: u64,
}

/// A received state and when it was received.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arrival {
    /// The newest state in the buffer.
    pub state: JointState,
    /// CLOCK_MONOTONIC when it was taken (ns).
    pub received_ns: u64,
    /// Older states that were still queued and are skipped.
    pub skipped: u64,
}

/// Counts of how wake-ups happened.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WakeCounters {
    /// States found by polling.
    pub by_poll: u64,
    /// States found after an event wake-up.
    pub by_event: u64,
    /// Poll windows that passed without a state.
    pub poll_windows_missed: u64,
    /// Receive errors.
    pub receive_errors: u64,
}

/// Waits for states.
pub struct Waker {
    params: WakeParams,
    last_arrival_ns: Option<u64>,
    counters: WakeCounters,
}

impl Waker {
    /// A waker with no arrival seen yet.
    pub fn new(params: WakeParams) -> Self {
        Self {
            params,
            last_arrival_ns: None,
            counters: WakeCounters::default(),
        }
    }

    /// How wake-ups happened so far.
    pub fn counters(&self) -> &WakeCounters {
        &self.counters
    }

    /// Waits for the next state; `None` after an event timeout (the caller checks for
    /// termination and calls again).
    pub fn next_state(&mut self, ports: &RtPorts) -> Option<Arrival> {
        if let (WakeMode::Poll, Some(last)) = (self.params.mode, self.last_arrival_ns) {
            let due = last + self.params.period_ns;
            sleep_until_ns(due.saturating_sub(self.params.margin_ns));
            let give_up = due + self.params.window_ns;
            while monotonic_ns() < give_up {
                if let Some(arrival) = self.take_newest(ports) {
                    self.counters.by_poll += 1;
                    return Some(self.arrived(ports, arrival));
                }
                std::hint::spin_loop();
            }
            self.counters.poll_windows_missed += 1;
        }
        if let Some(arrival) = self.take_newest(ports) {
            return Some(self.arrived(ports, arrival));
        }
        let _ = ports.state_ready.timed_wait_all(|_| {}, EVENT_TIMEOUT);
        let arrival = self.take_newest(ports)?;
        self.counters.by_event += 1;
        Some(self.arrived(ports, arrival))
    }

    /// Anchors the next due time on the state's publication stamp when it is on this host's
    /// monotonic clock (real-time hardware roles), else on the time it was received.
    fn arrived(&mut self, ports: &RtPorts, arrival: Arrival) -> Arrival {
        // Consume the notifications of the states just taken, so they neither wake the next
        // wait early nor fill the event socket.
        let _ = ports.state_ready.try_wait_all(|_| {});
        let stamp = arrival.state.header.stamp_ns;
        let on_our_clock =
            stamp <= arrival.received_ns && arrival.received_ns - stamp < self.params.period_ns;
        self.last_arrival_ns = Some(if on_our_clock {
            stamp
        } else {
            arrival.received_ns
        });
        arrival
    }

    /// The newest state in the subscriber's buffer, if any.
    fn take_newest(&mut self, ports: &RtPorts) -> Option<Arrival> {
        let mut newest: Option<JointState> = None;
        let mut count = 0u64;
        loop {
            match ports.state.receive() {
                Ok(Some(sample)) => {
                    newest = Some(*sample.payload());
                    count += 1;
                }
                Ok(None) => break,
                Err(_) => {
                    self.counters.receive_errors += 1;
                    break;
                }
            }
        }
        newest.map(|state| Arrival {
            state,
            received_ns: monotonic_ns(),
            skipped: count.saturating_sub(1),
        })
    }
}
