//! A fake KUKA robot controller for tests and demos: the controller side of FRI over loopback
//! UDP, with the session sequence IDLE → MONITORING_WAIT → MONITORING_READY → COMMANDING_WAIT →
//! COMMANDING_ACTIVE → back, a robot moved by the simulator's world model, injected faults and
//! configurable supervision. It encodes and decodes with the prost schema, independently of the
//! bridge's own codec. It is a test double for absent hardware, not a model of KUKA's
//! controller: its supervision thresholds are the configured ones.

mod cli;
mod config;
mod controller;
mod report;
mod robot;
mod wire;

pub use cli::{USAGE, parse_args};
pub use config::{FakeConfig, Faults, Script, Supervision};
pub use controller::{FakeController, FakeError};
pub use report::FakeReport;
pub use robot::SimRobot;
