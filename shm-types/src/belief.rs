//! The compressed belief: a Gaussian mixture over the configuration.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use crate::{
    MAX_GMM_COMPONENTS, MAX_JOINTS, MessageError, MessageKind, MsgHeader, check_count, check_finite,
};

/// Allowed deviation of a quaternion's norm from 1 and of the hefts' sum from 1.
pub const UNIT_TOLERANCE: f64 = 1e-6;

/// Bits of [`Belief::flags`]: the estimator's health.
pub struct BeliefFlags;

impl BeliefFlags {
    /// The effective sample size collapsed this step (particle starvation).
    pub const STARVATION: u32 = 1 << 0;
    /// All particle likelihoods were negligible: the measurement fits no particle.
    pub const LIKELIHOOD_DEGENERATE: u32 = 1 << 1;
    /// The estimator fell behind and skipped input steps to process the newest.
    pub const SKIPPED_INPUT: u32 = 1 << 2;
    /// The particle set was re-seeded (from the prior or around the measurement).
    pub const REINITIALISED: u32 = 1 << 3;
    /// The measurements have lately fitted the best particle worse than they used to (a
    /// lasting inconsistency, no single step degenerate): part of the set was drawn anew from
    /// the prior.
    pub const INCONSISTENT: u32 = 1 << 4;
    /// Every defined bit.
    pub const ALL: u32 = Self::STARVATION
        | Self::LIKELIHOOD_DEGENERATE
        | Self::SKIPPED_INPUT
        | Self::REINITIALISED
        | Self::INCONSISTENT;
}

/// One Gaussian component over the configuration [robot joints, object position, object
/// orientation]. Orientation is a unit quaternion mean, with its covariance in the 3-D tangent
/// space at that mean. Covariances are diagonal.
///
/// # Safety
///
/// `#[repr(C)]`, floats only, no implicit padding (see the crate-level contract).
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("proprio.GmmComponent.v1")]
#[repr(C)]
pub struct GmmComponent {
    /// Mixture weight h_i in [0, 1].
    pub heft: f64,
    /// Mean robot joint positions (rad or m).
    pub q_robot_rad: [f64; MAX_JOINTS],
    /// Mean object position in the world frame (m).
    pub position_m: [f64; 3],
    /// Mean object orientation in the world frame, unit quaternion (w, x, y, z).
    pub orientation_wxyz: [f64; 4],
    /// Variances of the robot joints (rad²).
    pub var_q_robot_rad2: [f64; MAX_JOINTS],
    /// Variances of the object position (m²).
    pub var_position_m2: [f64; 3],
    /// Variances of the object orientation in the tangent space at the mean (rad²).
    pub var_orientation_rad2: [f64; 3],
}

const _: () = assert!(core::mem::size_of::<GmmComponent>() == 8 * (1 + 2 * MAX_JOINTS + 13));

impl GmmComponent {
    /// An all-zero component.
    pub const fn zeroed() -> Self {
        Self {
            heft: 0.0,
            q_robot_rad: [0.0; MAX_JOINTS],
            position_m: [0.0; 3],
            orientation_wxyz: [0.0; 4],
            var_q_robot_rad2: [0.0; MAX_JOINTS],
            var_position_m2: [0.0; 3],
            var_orientation_rad2: [0.0; 3],
        }
    }

    fn validate(&self, n_joints: usize) -> Result<(), MessageError> {
        check_finite(&[self.heft], "heft")?;
        if !(0.0..=1.0).contains(&self.heft) {
            return Err(MessageError::OutOfRange {
                field: "heft",
                index: 0,
            });
        }
        check_finite(&self.q_robot_rad[..n_joints], "q_robot_rad")?;
        check_finite(&self.position_m, "position_m")?;
        check_finite(&self.orientation_wxyz, "orientation_wxyz")?;
        let norm2: f64 = self.orientation_wxyz.iter().map(|c| c * c).sum();
        if (norm2 - 1.0).abs() > 2.0 * UNIT_TOLERANCE {
            return Err(MessageError::OutOfRange {
                field: "orientation_wxyz",
                index: 0,
            });
        }
        check_variances(&self.var_q_robot_rad2[..n_joints], "var_q_robot_rad2")?;
        check_variances(&self.var_position_m2, "var_position_m2")?;
        check_variances(&self.var_orientation_rad2, "var_orientation_rad2")
    }
}

fn check_variances(values: &[f64], field: &'static str) -> Result<(), MessageError> {
    check_finite(values, field)?;
    match values.iter().position(|v| *v < 0.0) {
        None => Ok(()),
        Some(index) => Err(MessageError::OutOfRange { field, index }),
    }
}

/// The estimator's compressed belief, published for every filter step.
///
/// `header.stamp_ns` and `source_state_seq` identify the joint state the belief is conditioned on.
///
/// # Safety
///
/// `#[repr(C)]`, integers and floats only, no implicit padding (see the crate-level contract).
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("proprio.Belief.v1")]
#[repr(C)]
pub struct Belief {
    /// Common header; kind [`MessageKind::Belief`].
    pub header: MsgHeader,
    /// Sequence number of the [`crate::JointState`] this belief has incorporated.
    pub source_state_seq: u64,
    /// Number of valid components, at most [`MAX_GMM_COMPONENTS`].
    pub n_components: u32,
    /// Number of valid robot joints in each component.
    pub n_joints: u32,
    /// Number of particles behind the belief.
    pub n_particles: u32,
    /// [`BeliefFlags`] bits.
    pub flags: u32,
    /// Huber et al. (2008) upper bound on the mixture's differential entropy (nat).
    pub entropy_upper_bound_nat: f64,
    /// Effective sample size of the particle weights before resampling, in [0, n_particles].
    pub effective_sample_size: f64,
    /// The components; entries past `n_components` are zero.
    pub components: [GmmComponent; MAX_GMM_COMPONENTS],
}

const _: () = assert!(
    core::mem::size_of::<Belief>()
        == 24 + 8 + 16 + 16 + MAX_GMM_COMPONENTS * core::mem::size_of::<GmmComponent>()
);
const _: () = assert!(core::mem::align_of::<Belief>() == 8);

impl Belief {
    /// An all-zero belief, as in a never-written sample. It does not validate.
    pub const fn zeroed() -> Self {
        Self {
            header: MsgHeader::zeroed(),
            source_state_seq: 0,
            n_components: 0,
            n_joints: 0,
            n_particles: 0,
            flags: 0,
            entropy_upper_bound_nat: 0.0,
            effective_sample_size: 0.0,
            components: [GmmComponent::zeroed(); MAX_GMM_COMPONENTS],
        }
    }

    /// The valid components.
    pub fn components(&self) -> &[GmmComponent] {
        &self.components[..(self.n_components as usize).min(MAX_GMM_COMPONENTS)]
    }

    /// Checks version, kind, counts, flags, hefts (in [0, 1], summing to 1), unit quaternions,
    /// non-negative variances and finiteness.
    pub fn validate(&self) -> Result<(), MessageError> {
        self.header.check(MessageKind::Belief)?;
        let n_components = check_count(self.n_components, MAX_GMM_COMPONENTS, "n_components")?;
        let n_joints = check_count(self.n_joints, MAX_JOINTS, "n_joints")?;
        if n_components == 0 {
            return Err(MessageError::OutOfRange {
                field: "n_components",
                index: 0,
            });
        }
        if self.flags & !BeliefFlags::ALL != 0 {
            return Err(MessageError::UnknownCode {
                field: "flags",
                code: self.flags,
            });
        }
        check_finite(
            &[self.entropy_upper_bound_nat, self.effective_sample_size],
            "entropy_upper_bound_nat/effective_sample_size",
        )?;
        if self.effective_sample_size < 0.0
            || self.effective_sample_size > f64::from(self.n_particles) + UNIT_TOLERANCE
        {
            return Err(MessageError::OutOfRange {
                field: "effective_sample_size",
                index: 0,
            });
        }
        let mut heft_sum = 0.0;
        for component in &self.components[..n_components] {
            component.validate(n_joints)?;
            heft_sum += component.heft;
        }
        if (heft_sum - 1.0).abs() > UNIT_TOLERANCE {
            return Err(MessageError::Inconsistent {
                what: "component hefts do not sum to 1",
            });
        }
        Ok(())
    }
}
