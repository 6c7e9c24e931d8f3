//! Ground truth from the simulator, for evaluation only.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use crate::{MAX_JOINTS, MessageError, MessageKind, MsgHeader, check_count, check_finite};

/// The simulator's true object pose and robot state, published on its own service for
/// evaluation. The estimator never subscribes to it.
///
/// `header.seq` and `header.stamp_ns` equal those of the [`crate::JointState`] of the same step.
///
/// # Safety
///
/// `#[repr(C)]`, integers and floats only, no implicit padding (see the crate-level contract).
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("proprio.GroundTruth.v1")]
#[repr(C)]
pub struct GroundTruth {
    /// Common header; kind [`MessageKind::GroundTruth`].
    pub header: MsgHeader,
    /// Episode number, as in [`crate::JointState::episode`].
    pub episode: u32,
    /// Number of valid joints.
    pub n_joints: u32,
    /// Object position in the world frame (m).
    pub object_position_m: [f64; 3],
    /// Object orientation in the world frame, unit quaternion (w, x, y, z).
    pub object_orientation_wxyz: [f64; 4],
    /// Object linear velocity in the world frame (m/s).
    pub object_linvel_m_s: [f64; 3],
    /// Object angular velocity in the world frame (rad/s).
    pub object_angvel_rad_s: [f64; 3],
    /// True joint positions, without encoder noise (rad or m).
    pub q_true_rad: [f64; MAX_JOINTS],
    /// True joint velocities (rad/s or m/s).
    pub qd_true_rad_s: [f64; MAX_JOINTS],
}

const _: () = assert!(core::mem::size_of::<GroundTruth>() == 24 + 8 + 8 * 13 + 16 * MAX_JOINTS);
const _: () = assert!(core::mem::align_of::<GroundTruth>() == 8);

impl GroundTruth {
    /// An all-zero sample. It does not validate.
    pub const fn zeroed() -> Self {
        Self {
            header: MsgHeader::zeroed(),
            episode: 0,
            n_joints: 0,
            object_position_m: [0.0; 3],
            object_orientation_wxyz: [0.0; 4],
            object_linvel_m_s: [0.0; 3],
            object_angvel_rad_s: [0.0; 3],
            q_true_rad: [0.0; MAX_JOINTS],
            qd_true_rad_s: [0.0; MAX_JOINTS],
        }
    }

    /// Checks version, kind, count and finiteness.
    pub fn validate(&self) -> Result<(), MessageError> {
        self.header.check(MessageKind::GroundTruth)?;
        let n = check_count(self.n_joints, MAX_JOINTS, "n_joints")?;
        check_finite(&self.object_position_m, "object_position_m")?;
        check_finite(&self.object_orientation_wxyz, "object_orientation_wxyz")?;
        check_finite(&self.object_linvel_m_s, "object_linvel_m_s")?;
        check_finite(&self.object_angvel_rad_s, "object_angvel_rad_s")?;
        check_finite(&self.q_true_rad[..n], "q_true_rad")?;
        check_finite(&self.qd_true_rad_s[..n], "qd_true_rad_s")
    }
}
