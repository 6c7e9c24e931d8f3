//! Requests to the simulator: reset to a new episode.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use crate::{MessageError, MessageKind, MsgHeader};

/// What a [`SimControl`] asks for. Travels as a `u32` code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum SimCommand {
    /// Start a new episode: draw the object from the task's prior with `seed` and put the robot
    /// at its initial configuration.
    Reset = 1,
}

/// A request to the simulator. The simulator acknowledges a reset by publishing the next
/// [`crate::JointState`] with an incremented `episode`.
///
/// # Safety
///
/// `#[repr(C)]`, integers only, no implicit padding (see the crate-level contract).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ZeroCopySend)]
#[type_name("proprio.SimControl.v1")]
#[repr(C)]
pub struct SimControl {
    /// Common header; kind [`MessageKind::SimControl`].
    pub header: MsgHeader,
    /// [`SimCommand`] code.
    pub command: u32,
    /// Reserved, zero.
    pub _reserved: u32,
    /// Seed of the episode's ground-truth draw.
    pub seed: u64,
}

const _: () = assert!(core::mem::size_of::<SimControl>() == 40);

impl SimControl {
    /// A reset request.
    pub const fn reset(seq: u64, stamp_ns: u64, seed: u64) -> Self {
        Self {
            header: MsgHeader::new(MessageKind::SimControl, seq, stamp_ns),
            command: SimCommand::Reset as u32,
            _reserved: 0,
            seed,
        }
    }

    /// Checks version and kind, and decodes the command.
    pub fn validate(&self) -> Result<SimCommand, MessageError> {
        self.header.check(MessageKind::SimControl)?;
        match self.command {
            1 => Ok(SimCommand::Reset),
            code => Err(MessageError::UnknownCode {
                field: "command",
                code,
            }),
        }
    }
}
