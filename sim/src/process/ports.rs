//! The simulator's iceoryx2 ports.

use ipc::{Ipc, IpcError, Listener, Notifier, Publisher, Subscriber};
use shm_types::{Channel, GroundTruth, Health, JointCommand, JointState, ProcessKind, SimControl};

/// Every port the simulator uses.
pub struct SimPorts {
    /// Keeps the node alive for the ports.
    pub ipc: Ipc,
    /// Measured joint state, every step.
    pub state: Publisher<JointState>,
    /// Wakes subscribers after each state.
    pub state_ready: Notifier,
    /// True object pose and robot state, every step.
    pub truth: Publisher<GroundTruth>,
    /// Set-points from rt-loop.
    pub commands: Subscriber<JointCommand>,
    /// Woken by rt-loop after each command (used in lockstep).
    pub command_ready: Listener,
    /// Reset requests.
    pub control: Subscriber<SimControl>,
    /// The simulator's health.
    pub health: Publisher<Health>,
}

impl SimPorts {
    /// Opens (or creates) every service under `prefix`.
    pub fn open(prefix: &str) -> Result<Self, IpcError> {
        let ipc = Ipc::new("proprio-sim", prefix)?;
        Ok(Self {
            state: ipc.publisher(Channel::JointState)?,
            state_ready: ipc.notifier(Channel::JointStateReady)?,
            truth: ipc.publisher(Channel::GroundTruth)?,
            commands: ipc.subscriber(Channel::JointCommand)?,
            command_ready: ipc.listener(Channel::JointCommandReady)?,
            control: ipc.subscriber(Channel::SimControl)?,
            health: ipc.publisher(Channel::Health(ProcessKind::Sim))?,
            ipc,
        })
    }
}
