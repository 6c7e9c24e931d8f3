//! The header every message starts with.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use crate::{LAYOUT_VERSION, MessageError};

/// Which message type a header belongs to. Travels as a `u16` code in [`MsgHeader::kind`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u16)]
pub enum MessageKind {
    /// [`crate::JointState`].
    JointState = 1,
    /// [`crate::JointCommand`].
    JointCommand = 2,
    /// [`crate::StepRecord`].
    StepRecord = 3,
    /// [`crate::Belief`].
    Belief = 4,
    /// [`crate::ControllerChoice`].
    ControllerChoice = 5,
    /// [`crate::GroundTruth`].
    GroundTruth = 6,
    /// [`crate::Health`].
    Health = 7,
    /// [`crate::SimControl`].
    SimControl = 8,
}

/// The first field of every message.
///
/// # Safety
///
/// Plain integers only, `#[repr(C)]`, 24 bytes with no implicit padding: every bit pattern is a
/// valid value, and [`MsgHeader::check`] decides whether it is meaningful.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ZeroCopySend)]
#[type_name("proprio.MsgHeader.v1")]
#[repr(C)]
pub struct MsgHeader {
    /// [`LAYOUT_VERSION`] of the sender.
    pub layout_version: u16,
    /// [`MessageKind`] code.
    pub kind: u16,
    /// Reserved, zero.
    pub _reserved: u32,
    /// Sequence number of this message on its channel, starting at 1. 0 means "never written".
    pub seq: u64,
    /// Monotonic time in ns of the encoder reading this message derives from, on the hardware
    /// role's clock (CLOCK_MONOTONIC in real time; simulated time in lockstep).
    pub stamp_ns: u64,
}

const _: () = assert!(core::mem::size_of::<MsgHeader>() == 24);
const _: () = assert!(core::mem::align_of::<MsgHeader>() == 8);

impl MsgHeader {
    /// A header of this build's layout version.
    pub const fn new(kind: MessageKind, seq: u64, stamp_ns: u64) -> Self {
        Self {
            layout_version: LAYOUT_VERSION,
            kind: kind as u16,
            _reserved: 0,
            seq,
            stamp_ns,
        }
    }

    /// An all-zero header, as in a never-written sample.
    pub const fn zeroed() -> Self {
        Self {
            layout_version: 0,
            kind: 0,
            _reserved: 0,
            seq: 0,
            stamp_ns: 0,
        }
    }

    /// Checks the layout version and the kind.
    pub fn check(&self, expected: MessageKind) -> Result<(), MessageError> {
        if self.layout_version != LAYOUT_VERSION {
            return Err(MessageError::LayoutVersion {
                found: self.layout_version,
                expected: LAYOUT_VERSION,
            });
        }
        if self.kind != expected as u16 {
            return Err(MessageError::WrongKind {
                found: self.kind,
                expected: expected as u16,
            });
        }
        Ok(())
    }
}
