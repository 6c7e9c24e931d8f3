//! proprio's wire contract.
//!
//! Every channel of the process graph (see the README) is an iceoryx2 publish-subscribe service
//! whose payload is one of the `#[repr(C)]`, fixed-size types defined here. This crate is
//! `#![no_std]` and allocates nothing: the same definitions are used by the allocation-free RT
//! loop, by the simulator and by the FRI bridge.
//!
//! # The shared contract
//!
//! * Each message starts with a [`MsgHeader`]: the [`LAYOUT_VERSION`] of this contract, the
//!   message kind, a sequence number and the monotonic timestamp (ns) of the encoder reading the
//!   message derives from.
//! * Capacities are constants ([`MAX_JOINTS`], [`MAX_GMM_COMPONENTS`], [`MAX_CONTROLLERS`]).
//!   Unused trailing entries of a fixed array are zero.
//! * Every field is an integer or a float, so every bit pattern is a valid value of the type.
//!   Reading a sample that a peer wrote can therefore never be undefined behaviour; whether it
//!   *means* something is checked by each type's `validate()`, which rejects wrong versions,
//!   out-of-range counts and non-finite values with a [`MessageError`].
//! * Each type derives iceoryx2's `ZeroCopySend` and pins its cross-process identity with a
//!   `type_name` that includes the layout version, so a peer built from another version of this
//!   crate fails to open the service instead of misreading it.
//!
//! # Safety
//!
//! The `unsafe impl ZeroCopySend` generated for each type relies on these invariants, which this
//! crate keeps and its tests check:
//!
//! 1. the type is `#[repr(C)]` and contains no pointers, references, handles or heap data, so it
//!    means the same in every process that maps it;
//! 2. it has no padding whose content could leak or vary: every gap is an explicit `_reserved`
//!    field, and `const` assertions pin each size and alignment;
//! 3. it is `Copy` and has no `Drop`, so a sample can be released by any process;
//! 4. all fields are plain integers or floats (enumerations travel as `u32` codes with checked
//!    conversions), so any bit pattern is a valid value.
//!
//! Changing a layout requires bumping [`LAYOUT_VERSION`].

#![no_std]
#![deny(missing_docs)]

mod belief;
mod choice;
mod error;
mod header;
mod health;
mod joint;
mod services;
mod sim_control;
mod step_record;
mod truth;

pub use belief::{Belief, BeliefFlags, GmmComponent};
pub use choice::ControllerChoice;
pub use error::MessageError;
pub use header::{MessageKind, MsgHeader};
pub use health::{Health, ProcessKind, ProcessState};
pub use joint::{AuxCommand, CommandMode, JointCommand, JointState, JointStateFlags};
pub use services::{
    Channel, DEFAULT_PREFIX, MAX_PREFIX_LEN, MAX_SERVICE_NAME_LEN, ServiceName, ServiceNameError,
    service_name, validate_prefix,
};
pub use sim_control::{SimCommand, SimControl};
pub use step_record::StepRecord;
pub use truth::GroundTruth;

/// Version of every layout in this crate. Bump it whenever any message layout changes.
pub const LAYOUT_VERSION: u16 = 1;

/// Maximum number of joints a message carries: 7 arm joints, a linear axis and a gripper, which
/// covers the paper's tasks (iiwa, iiwa on a linear axis, PR2 arm with gripper).
pub const MAX_JOINTS: usize = 9;

/// Maximum number of Gaussian components in a [`Belief`]. The paper uses N_G = 2.
pub const MAX_GMM_COMPONENTS: usize = 4;

/// Maximum number of motion controllers N_C = n · N_G a [`ControllerChoice`] can index.
pub const MAX_CONTROLLERS: usize = 64;

/// Returns `Ok(())` when every value of `values` is finite, else names the field.
pub(crate) fn check_finite(values: &[f64], field: &'static str) -> Result<(), MessageError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(MessageError::NonFinite { field, index }),
    }
}

/// Copies `src` into the front of `dst` after checking that it fits and is finite.
pub(crate) fn fill_finite(
    dst: &mut [f64],
    src: &[f64],
    field: &'static str,
) -> Result<(), MessageError> {
    if src.len() > dst.len() {
        return Err(MessageError::TooLong {
            field,
            len: src.len() as u32,
            capacity: dst.len() as u32,
        });
    }
    check_finite(src, field)?;
    dst[..src.len()].copy_from_slice(src);
    Ok(())
}

/// Checks a count field against its capacity.
pub(crate) fn check_count(
    count: u32,
    capacity: usize,
    field: &'static str,
) -> Result<usize, MessageError> {
    if count as usize > capacity {
        return Err(MessageError::TooLong {
            field,
            len: count,
            capacity: capacity as u32,
        });
    }
    Ok(count as usize)
}
