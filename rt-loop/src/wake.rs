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
//! The due time follows the hardware role's schedule, not its last arrival: an early arrival
//! moves the schedule earlier at once, a late one only by a sixteenth of its lateness. One state
//! delayed by a hiccup then does not make the waker sleep through the next, punctual one.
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
    next_due_ns: Option<u64>,
    counters: WakeCounters,
}

impl Waker {
    /// A waker with no arrival seen yet.
    pub fn new(params: WakeParams) -> Self {
        Self {
            params,
            next_due_ns: None,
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
        if let (WakeMode::Poll, Some(due)) = (self.params.mode, self.next_due_ns) {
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
        // ppoll on the listener's descriptor: iceoryx2's `timed_wait_all` allocates whenever it
        // really blocks (measured in the FRI bridge's allocation test). The notification is
        // consumed at once, so that one without a state cannot make the next wait return early.
        if ipc::poll::wait_notified(&ports.state_ready, EVENT_TIMEOUT.as_nanos() as u64) {
            let _ = ports.state_ready.try_wait_all(|_| {});
        }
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
        let at = if on_our_clock {
            stamp
        } else {
            arrival.received_ns
        };
        self.next_due_ns = Some(next_due(self.next_due_ns, at, self.params.period_ns));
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

/// The next due time after an arrival `at`, given the previous due time.
fn next_due(previous_due: Option<u64>, at: u64, period: u64) -> u64 {
    match previous_due {
        Some(due) if at >= due && at - due < period => due + period + (at - due) / 16,
        // Early (the schedule is earlier than thought), far behind, or the first arrival.
        _ => at + period,
    }
}

#[cfg(test)]
mod tests {
    use super::next_due;

    #[test]
    fn a_late_arrival_barely_moves_the_schedule() {
        let period = 5_000_000;
        let due = next_due(None, 1_000_000, period);
        assert_eq!(due, 6_000_000);
        // 2 ms late: the next state is still expected on the old schedule, plus 125 µs.
        assert_eq!(next_due(Some(due), 8_000_000, period), 11_125_000);
        // Early: the schedule moves to it.
        assert_eq!(next_due(Some(due), 5_900_000, period), 10_900_000);
        // Missed states (more than a period late): start over from the arrival.
        assert_eq!(next_due(Some(due), 20_000_000, period), 25_000_000);
    }
}
