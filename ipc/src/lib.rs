//! The iceoryx2 side of the wire contract, shared by every process.
//!
//! [`Ipc`] opens the publish-subscribe and event services of each [`shm_types::Channel`] under a
//! prefix, always with the same quality of service ([`qos`]), so that whichever process comes
//! first creates a service the others can open. [`clock`] reads the monotonic clock and sleeps to
//! absolute deadlines; [`signals`] turns SIGINT and SIGTERM into a flag the loops poll.
//!
//! [`options`] turns the one configuration file into each process's options.
//!
//! [`poll`] waits on a socket or a listener with a high-resolution timeout and no allocation.
//!
//! [`rt_setup`] locks memory, pins the core and sets SCHED_FIFO for the real-time processes.
//!
//! [`systemd`] tells systemd when a process is ready and feeds its watchdog from a thread of its
//! own.
//!
//! [`histogram`] keeps latencies and writes them as `.hgrm` files.
//!
//! `shm-types` stays `no_std`; everything that needs the operating system lives here.

pub mod clock;
pub mod histogram;
pub mod inventory;
pub mod options;
pub mod poll;
mod ports;
pub mod qos;
pub mod rt_setup;
pub mod signals;
pub mod systemd;

pub use ports::{Ipc, IpcError, Listener, Notifier, Publisher, Subscriber};
