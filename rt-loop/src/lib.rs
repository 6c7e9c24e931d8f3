//! rt-loop: the allocation-free 200 Hz controller process.
//!
//! * [`setup`]: everything that allocates, opens or configures, before the first cycle.
//! * [`tick`]: the cycle itself: no allocation, no lock, no system call beyond the clock.
//! * [`controllers`]: the Cartesian motion controllers of eqs. (6)–(7), their limit rows, the
//!   target grid from the belief, and the safe controllers.
//! * [`qp`]: the QP and its solvers.
//! * [`setpoint`]: the set-point integrator and the guard.
//! * [`process`], [`wake`], [`timing`], [`recorder`]: the process around the cycle:
//!   iceoryx2 transport, wake-up, histograms, the flight recorder. The real-time setup
//!   (mlockall, pinning, SCHED_FIFO) is `ipc::rt_setup`, shared with the FRI bridge.
//!
//! The same [`tick::Cycle`] runs in-process against the simulated world for lockstep rollouts;
//! only the transport differs.

pub mod cli;
pub mod config;
pub mod controllers;
pub mod faults;
pub mod process;
pub mod qp;
pub mod recorder;
pub mod setpoint;
pub mod setup;
pub mod tick;
pub mod timing;
pub mod wake;

pub use tick::{Active, Cycle, Fallback, TickOutput};
