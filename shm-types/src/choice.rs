//! The high-level controller's choice of the active motion controller.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use crate::{MAX_CONTROLLERS, MessageError, MessageKind, MsgHeader, check_count};

/// The index of the motion controller that should be active, published by policy-host at 2 Hz.
///
/// `header.stamp_ns` repeats the stamp of the belief's source state.
///
/// # Safety
///
/// `#[repr(C)]`, integers and floats only, no implicit padding (see the crate-level contract).
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("proprio.ControllerChoice.v1")]
#[repr(C)]
pub struct ControllerChoice {
    /// Common header; kind [`MessageKind::ControllerChoice`].
    pub header: MsgHeader,
    /// Sequence number of the [`crate::Belief`] the choice was made from.
    pub source_belief_seq: u64,
    /// The chosen controller a* in [0, n_controllers).
    pub controller_index: u32,
    /// Number of controllers N_C the policy chooses among, at most [`MAX_CONTROLLERS`].
    pub n_controllers: u32,
    /// 1 when `q_values` holds the policy's Q-values, 0 otherwise.
    pub q_values_valid: u32,
    /// Reserved, zero.
    pub _reserved: u32,
    /// Q-value of each controller when `q_values_valid` is 1.
    pub q_values: [f32; MAX_CONTROLLERS],
}

const _: () =
    assert!(core::mem::size_of::<ControllerChoice>() == 24 + 8 + 16 + 4 * MAX_CONTROLLERS);
const _: () = assert!(core::mem::align_of::<ControllerChoice>() == 8);

impl ControllerChoice {
    /// An all-zero choice, as in a never-written sample. It does not validate.
    pub const fn zeroed() -> Self {
        Self {
            header: MsgHeader::zeroed(),
            source_belief_seq: 0,
            controller_index: 0,
            n_controllers: 0,
            q_values_valid: 0,
            _reserved: 0,
            q_values: [0.0; MAX_CONTROLLERS],
        }
    }

    /// Builds a choice, with Q-values if given (one per controller).
    pub fn new(
        seq: u64,
        stamp_ns: u64,
        source_belief_seq: u64,
        controller_index: u32,
        n_controllers: u32,
        q_values: Option<&[f32]>,
    ) -> Result<Self, MessageError> {
        let mut choice = Self::zeroed();
        choice.header = MsgHeader::new(MessageKind::ControllerChoice, seq, stamp_ns);
        choice.source_belief_seq = source_belief_seq;
        choice.controller_index = controller_index;
        choice.n_controllers = n_controllers;
        if let Some(values) = q_values {
            if values.len() != n_controllers as usize {
                return Err(MessageError::Inconsistent {
                    what: "q_values length differs from n_controllers",
                });
            }
            check_count(n_controllers, MAX_CONTROLLERS, "n_controllers")?;
            choice.q_values[..values.len()].copy_from_slice(values);
            choice.q_values_valid = 1;
        }
        choice.validate()?;
        Ok(choice)
    }

    /// Checks version, kind, counts, that the index is in range and that Q-values are finite.
    pub fn validate(&self) -> Result<(), MessageError> {
        self.header.check(MessageKind::ControllerChoice)?;
        let n = check_count(self.n_controllers, MAX_CONTROLLERS, "n_controllers")?;
        if self.controller_index as usize >= n {
            return Err(MessageError::OutOfRange {
                field: "controller_index",
                index: self.controller_index as usize,
            });
        }
        match self.q_values_valid {
            0 => Ok(()),
            1 => match self.q_values[..n].iter().position(|v| !v.is_finite()) {
                None => Ok(()),
                Some(index) => Err(MessageError::NonFinite {
                    field: "q_values",
                    index,
                }),
            },
            code => Err(MessageError::UnknownCode {
                field: "q_values_valid",
                code,
            }),
        }
    }
}
