//! What rt-loop hands the estimator each cycle.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use crate::{JointCommand, JointState, MessageError, MessageKind, MsgHeader};

/// One cycle of rt-loop: the joint state it received and the command it actually sent in answer.
/// The estimator propagates its particles with `command` and weights them with `state`.
///
/// `header.seq` equals `state.header.seq`.
///
/// # Safety
///
/// `#[repr(C)]`, made of other contract types only, no implicit padding (see the crate-level
/// contract).
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("proprio.StepRecord.v1")]
#[repr(C)]
pub struct StepRecord {
    /// Common header; kind [`MessageKind::StepRecord`].
    pub header: MsgHeader,
    /// The state received.
    pub state: JointState,
    /// The command sent in answer to `state`.
    pub command: JointCommand,
}

const _: () = assert!(
    core::mem::size_of::<StepRecord>()
        == 24 + core::mem::size_of::<JointState>() + core::mem::size_of::<JointCommand>()
);

impl StepRecord {
    /// Pairs a state with the command that answered it.
    pub fn new(state: &JointState, command: &JointCommand) -> Result<Self, MessageError> {
        if command.answers_seq != state.header.seq {
            return Err(MessageError::Inconsistent {
                what: "command does not answer this state",
            });
        }
        let record = Self {
            header: MsgHeader::new(
                MessageKind::StepRecord,
                state.header.seq,
                state.header.stamp_ns,
            ),
            state: *state,
            command: *command,
        };
        record.validate()?;
        Ok(record)
    }

    /// Checks the header and both parts, and that they belong together.
    pub fn validate(&self) -> Result<(), MessageError> {
        self.header.check(MessageKind::StepRecord)?;
        self.state.validate()?;
        self.command.validate()?;
        if self.command.answers_seq != self.state.header.seq
            || self.header.seq != self.state.header.seq
        {
            return Err(MessageError::Inconsistent {
                what: "command does not answer this state",
            });
        }
        if self.command.n_joints != self.state.n_joints {
            return Err(MessageError::Inconsistent {
                what: "state and command joint counts differ",
            });
        }
        Ok(())
    }
}
