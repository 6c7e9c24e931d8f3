//! The `proprio` command. `proprio demo` is the main job: the whole system in simulation as
//! separate processes over iceoryx2, running a task's episodes with the shipped policy.
//!
//! - [`children`]: starting and stopping the process binaries;
//! - [`supervisor`]: starting episodes and judging their outcomes from the ground truth;
//! - [`demo`]: the main job itself; [`cli`]: its command line;
//! - [`doctor`]: `proprio doctor`, what a host lacks for a deployment;
//! - [`bench`]: `proprio bench`, the latency benchmark suite.

pub mod bench;
pub mod children;
pub mod cli;
pub mod demo;
pub mod doctor;
pub mod supervisor;
