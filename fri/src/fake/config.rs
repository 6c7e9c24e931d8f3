//! The fake controller's configuration: the session script, the send period, the injected faults
//! and the supervision thresholds.

use std::net::SocketAddr;
use std::path::PathBuf;

use crate::bridge::FriVersion;
use crate::messages::{ClientCommandMode, Quality};

/// How many messages the controller spends in each state of one session. The sequence is
/// IDLE → MONITORING_WAIT → MONITORING_READY → COMMANDING_WAIT → COMMANDING_ACTIVE →
/// MONITORING_READY → IDLE, then the run ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Script {
    /// IDLE at the start.
    pub idle: u64,
    /// MONITORING_WAIT.
    pub monitoring_wait: u64,
    /// MONITORING_READY before commanding.
    pub monitoring_ready: u64,
    /// COMMANDING_WAIT.
    pub commanding_wait: u64,
    /// COMMANDING_ACTIVE; `None` until the run is stopped.
    pub commanding_active: Option<u64>,
    /// MONITORING_READY after commanding, then IDLE for as long again, then the end.
    pub after: u64,
}

impl Default for Script {
    fn default() -> Self {
        Self {
            idle: 5,
            monitoring_wait: 10,
            monitoring_ready: 20,
            commanding_wait: 10,
            commanding_active: Some(400),
            after: 10,
        }
    }
}

/// Faults the controller injects into its own datagrams. "Every n-th" counts monitoring
/// messages from 1, so the pattern is the same on every run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Faults {
    /// Drop every n-th message.
    pub drop_every: Option<u64>,
    /// Drop `len` messages in a row from message `at`.
    pub drop_burst: Option<(u64, u64)>,
    /// Hold every n-th message back by `ms` milliseconds.
    pub delay_every: Option<(u64, u64)>,
    /// Send every n-th message twice.
    pub duplicate_every: Option<u64>,
    /// Send every n-th message after the one that follows it.
    pub reorder_every: Option<u64>,
    /// Flip a byte of every n-th message.
    pub corrupt_every: Option<u64>,
    /// Cut every n-th message short.
    pub truncate_every: Option<u64>,
    /// Report this quality for `len` messages from message `at`.
    pub quality_drop: Option<(u64, u64, Quality)>,
    /// A safety stop at message `at`: the safety state changes and commanding ends.
    pub safety_stop_at: Option<u64>,
}

/// The controller's supervision: after how many consecutive missing or late replies in
/// COMMANDING_ACTIVE it aborts commanding (KUKA does not publish its thresholds).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Supervision {
    /// Consecutive messages without an on-time reply that abort commanding.
    pub max_missing_replies: u64,
}

impl Default for Supervision {
    fn default() -> Self {
        Self {
            max_missing_replies: 30,
        }
    }
}

/// Everything the fake controller needs.
#[derive(Clone, Debug, PartialEq)]
pub struct FakeConfig {
    /// Task file: the simulated robot and scene.
    pub task: PathBuf,
    /// The FRI client (bridge) address.
    pub client: SocketAddr,
    /// Own address.
    pub bind: SocketAddr,
    /// Protocol version: framing, and 1.x's `commandedJointPosition`.
    pub version: FriVersion,
    /// The command mode the "robot application" announces.
    pub mode: ClientCommandMode,
    /// Send period (ms), 1 to 10.
    pub send_period_ms: u32,
    /// The client answers every n-th message.
    pub receive_multiplier: u32,
    /// Session script.
    pub script: Script,
    /// Injected faults.
    pub faults: Faults,
    /// Supervision thresholds.
    pub supervision: Supervision,
    /// Seed of the world and the encoder noise.
    pub seed: u64,
    /// Encoder noise (deg); `None` takes the task's.
    pub encoder_sigma_deg: Option<f64>,
    /// Publish ground truth under this iceoryx2 prefix (for running the whole system against
    /// FRI).
    pub ground_truth_prefix: Option<String>,
    /// Pin to this core (the robot controller's clock should not be delayed by a load).
    pub cpu_core: Option<usize>,
    /// SCHED_FIFO priority, where the host allows.
    pub fifo_priority: Option<i32>,
}

impl FakeConfig {
    /// Defaults for a task and a client address.
    pub fn new(task: PathBuf, client: SocketAddr) -> Self {
        Self {
            task,
            client,
            bind: SocketAddr::from(([127, 0, 0, 1], 0)),
            version: FriVersion::V2_7,
            mode: ClientCommandMode::JointPosition,
            send_period_ms: 5,
            receive_multiplier: 1,
            script: Script::default(),
            faults: Faults::default(),
            supervision: Supervision::default(),
            seed: 1,
            encoder_sigma_deg: None,
            ground_truth_prefix: None,
            cpu_core: None,
            fifo_priority: None,
        }
    }

    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=10).contains(&self.send_period_ms) {
            return Err(format!(
                "send period {} ms: the fake controller sends every 1 to 10 ms",
                self.send_period_ms
            ));
        }
        if self.receive_multiplier == 0 {
            return Err("receive multiplier must be at least 1".to_string());
        }
        if !matches!(
            self.mode,
            ClientCommandMode::JointPosition | ClientCommandMode::Torque
        ) {
            return Err(format!("command mode {:?} is not simulated", self.mode));
        }
        Ok(())
    }
}
