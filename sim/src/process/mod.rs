//! The simulator process: a drop-in replacement for the hardware process.
//!
//! Every step it publishes the measured `JointState` (true joint positions plus encoder noise)
//! and the `GroundTruth`, notifies `JointStateReady`, collects the `JointCommand` that answers the
//! state, and steps the [`World`](crate::World) with it. Real-time pacing keeps absolute 5 ms
//! deadlines; lockstep pacing steps as soon as the answering command arrives. When commands
//! stop, the robot holds its last set-point at rest, and the simulator says so (a log line, the
//! `HOLDING_NO_COMMAND` flag on every state, and its health).

mod config;
mod intake;
mod ports;
mod simulator;

pub use config::{Pacing, SimConfig, USAGE};
pub use intake::{CommandIntake, Following, Rejection};
pub use ports::SimPorts;
pub use simulator::{SimCounters, SimError, Simulator};
