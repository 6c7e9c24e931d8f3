//! The bridge's iceoryx2 ports: the same as the simulator's hardware side, without ground truth.

use ipc::{Ipc, IpcError, Listener, Notifier, Publisher, Subscriber};
use shm_types::{Channel, Health, JointCommand, JointState, ProcessKind};

/// Every port the bridge uses.
pub struct BridgePorts {
    /// Keeps the node alive for the ports.
    pub ipc: Ipc,
    /// Measured joint state, every monitoring message.
    pub state: Publisher<JointState>,
    /// Wakes rt-loop after each state.
    pub state_ready: Notifier,
    /// Set-points from rt-loop.
    pub commands: Subscriber<JointCommand>,
    /// Woken by rt-loop after each command.
    pub command_ready: Listener,
    /// The bridge's health.
    pub health: Publisher<Health>,
}

impl BridgePorts {
    /// Opens (or creates) every service under `prefix`.
    pub fn open(prefix: &str) -> Result<Self, IpcError> {
        let ipc = Ipc::new("proprio-fri-bridge", prefix)?;
        Ok(Self {
            state: ipc.publisher(Channel::JointState)?,
            state_ready: ipc.notifier(Channel::JointStateReady)?,
            commands: ipc.subscriber(Channel::JointCommand)?,
            command_ready: ipc.listener(Channel::JointCommandReady)?,
            health: ipc.publisher(Channel::Health(ProcessKind::FriBridge))?,
            ipc,
        })
    }
}
