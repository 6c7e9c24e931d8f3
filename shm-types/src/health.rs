//! Health and telemetry that every process publishes about itself.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use crate::{MessageError, MessageKind, MsgHeader};

/// Which process a [`Health`] message describes. Travels as a `u32` code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum ProcessKind {
    /// The simulator (hardware role).
    Sim = 1,
    /// The FRI bridge (hardware role).
    FriBridge = 2,
    /// The 200 Hz controller.
    RtLoop = 3,
    /// The particle filter.
    Estimator = 4,
    /// The DQN policy.
    PolicyHost = 5,
}

impl ProcessKind {
    /// Every process kind.
    pub const ALL: [Self; 5] = [
        Self::Sim,
        Self::FriBridge,
        Self::RtLoop,
        Self::Estimator,
        Self::PolicyHost,
    ];

    /// Decodes a process code.
    pub fn from_code(code: u32) -> Result<Self, MessageError> {
        Self::ALL
            .into_iter()
            .find(|kind| *kind as u32 == code)
            .ok_or(MessageError::UnknownCode {
                field: "source",
                code,
            })
    }

    /// Short name, used in service names and logs.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Sim => "sim",
            Self::FriBridge => "fri_bridge",
            Self::RtLoop => "rt_loop",
            Self::Estimator => "estimator",
            Self::PolicyHost => "policy_host",
        }
    }
}

/// A process's coarse state. Travels as a `u32` code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum ProcessState {
    /// Setting up.
    Starting = 1,
    /// Running normally.
    Running = 2,
    /// Running, but an input is missing or stale, or a fallback is active.
    Degraded = 3,
    /// Stopped by a fault.
    Faulted = 4,
    /// Shutting down.
    Stopping = 5,
}

impl ProcessState {
    /// Decodes a state code.
    pub fn from_code(code: u32) -> Result<Self, MessageError> {
        match code {
            1 => Ok(Self::Starting),
            2 => Ok(Self::Running),
            3 => Ok(Self::Degraded),
            4 => Ok(Self::Faulted),
            5 => Ok(Self::Stopping),
            _ => Err(MessageError::UnknownCode {
                field: "state",
                code,
            }),
        }
    }
}

/// Health and counters of one process, published at a low rate (a few Hz) and on change.
///
/// # Safety
///
/// `#[repr(C)]`, integers only, no implicit padding (see the crate-level contract).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ZeroCopySend)]
#[type_name("proprio.Health.v1")]
#[repr(C)]
pub struct Health {
    /// Common header; kind [`MessageKind::Health`].
    pub header: MsgHeader,
    /// [`ProcessKind`] code of the publisher.
    pub source: u32,
    /// [`ProcessState`] code.
    pub state: u32,
    /// Process-specific code of the most recent fault, 0 if none.
    pub last_fault: u32,
    /// Process-specific status bits.
    pub flags: u32,
    /// Cycles (or steps) completed.
    pub cycles: u64,
    /// Deadline misses counted.
    pub deadline_misses: u64,
    /// Faults counted.
    pub faults: u64,
    /// Inputs found stale or missing.
    pub stale_inputs: u64,
    /// Process-specific counters, documented by each process.
    pub detail: [u64; 4],
}

const _: () = assert!(core::mem::size_of::<Health>() == 24 + 16 + 32 + 32);
const _: () = assert!(core::mem::align_of::<Health>() == 8);

impl Health {
    /// A health message of `source` in `state`, with all counters zero.
    pub const fn new(source: ProcessKind, state: ProcessState, seq: u64, stamp_ns: u64) -> Self {
        Self {
            header: MsgHeader::new(MessageKind::Health, seq, stamp_ns),
            source: source as u32,
            state: state as u32,
            last_fault: 0,
            flags: 0,
            cycles: 0,
            deadline_misses: 0,
            faults: 0,
            stale_inputs: 0,
            detail: [0; 4],
        }
    }

    /// Checks version, kind and the enumeration codes.
    pub fn validate(&self) -> Result<(), MessageError> {
        self.header.check(MessageKind::Health)?;
        ProcessKind::from_code(self.source)?;
        ProcessState::from_code(self.state)?;
        Ok(())
    }
}
