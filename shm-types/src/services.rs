//! Service names of every channel, under a configurable prefix.
//!
//! A name is `<prefix>/<channel>`, for example `proprio/joint_state`. Two systems run side by side
//! on one host when they use different prefixes.

use core::fmt;

use crate::ProcessKind;

/// The prefix used when none is configured.
pub const DEFAULT_PREFIX: &str = "proprio";

/// Longest allowed prefix.
pub const MAX_PREFIX_LEN: usize = 32;

/// Capacity of a full service name.
pub const MAX_SERVICE_NAME_LEN: usize = 64;

/// A service name, stored without allocation.
pub type ServiceName = heapless::String<MAX_SERVICE_NAME_LEN>;

/// Every channel of the process graph.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// [`crate::JointState`], hardware role → rt-loop (and estimator, evaluation).
    JointState,
    /// Event notified by the hardware role after each `JointState`, to wake rt-loop.
    JointStateReady,
    /// [`crate::JointCommand`], rt-loop → hardware role.
    JointCommand,
    /// Event notified by rt-loop after each `JointCommand`, to wake a lockstep simulator.
    JointCommandReady,
    /// [`crate::StepRecord`], rt-loop → estimator.
    StepRecord,
    /// [`crate::Belief`], estimator → rt-loop and policy-host.
    Belief,
    /// [`crate::ControllerChoice`], policy-host → rt-loop.
    ControllerChoice,
    /// [`crate::GroundTruth`], simulator → evaluation. Never read by the estimator.
    GroundTruth,
    /// [`crate::SimControl`], evaluation → simulator.
    SimControl,
    /// [`crate::Health`] of one process.
    Health(ProcessKind),
}

impl Channel {
    /// The part of the name after the prefix.
    pub const fn suffix(self) -> &'static str {
        match self {
            Self::JointState => "joint_state",
            Self::JointStateReady => "joint_state/ready",
            Self::JointCommand => "joint_command",
            Self::JointCommandReady => "joint_command/ready",
            Self::StepRecord => "step_record",
            Self::Belief => "belief",
            Self::ControllerChoice => "controller_choice",
            Self::GroundTruth => "ground_truth",
            Self::SimControl => "sim/control",
            Self::Health(ProcessKind::Sim) => "health/sim",
            Self::Health(ProcessKind::FriBridge) => "health/fri_bridge",
            Self::Health(ProcessKind::RtLoop) => "health/rt_loop",
            Self::Health(ProcessKind::Estimator) => "health/estimator",
            Self::Health(ProcessKind::PolicyHost) => "health/policy_host",
        }
    }
}

/// Why a prefix was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ServiceNameError {
    /// The prefix is empty.
    Empty,
    /// The prefix is longer than [`MAX_PREFIX_LEN`].
    TooLong {
        /// Its length.
        len: usize,
    },
    /// The prefix holds a character other than ASCII letters, digits, `_` and `-`, or does not
    /// start with a letter or digit.
    BadCharacter {
        /// Byte index of the offending character.
        index: usize,
    },
}

impl fmt::Display for ServiceNameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Empty => write!(f, "service prefix is empty"),
            Self::TooLong { len } => write!(
                f,
                "service prefix has {len} characters, at most {MAX_PREFIX_LEN} are allowed"
            ),
            Self::BadCharacter { index } => write!(
                f,
                "service prefix has a bad character at byte {index}: use ASCII letters, digits, '_' and '-', starting with a letter or digit"
            ),
        }
    }
}

impl core::error::Error for ServiceNameError {}

/// Checks that `prefix` can name services.
pub fn validate_prefix(prefix: &str) -> Result<(), ServiceNameError> {
    if prefix.is_empty() {
        return Err(ServiceNameError::Empty);
    }
    if prefix.len() > MAX_PREFIX_LEN {
        return Err(ServiceNameError::TooLong { len: prefix.len() });
    }
    for (index, byte) in prefix.bytes().enumerate() {
        let ok = byte.is_ascii_alphanumeric() || (index > 0 && (byte == b'_' || byte == b'-'));
        if !ok {
            return Err(ServiceNameError::BadCharacter { index });
        }
    }
    Ok(())
}

/// The full service name of `channel` under `prefix`.
pub fn service_name(prefix: &str, channel: Channel) -> Result<ServiceName, ServiceNameError> {
    validate_prefix(prefix)?;
    let mut name = ServiceName::new();
    // Cannot overflow: the prefix has at most 32 bytes and the longest suffix 18, plus a slash.
    let fits = name.push_str(prefix).is_ok()
        && name.push_str("/").is_ok()
        && name.push_str(channel.suffix()).is_ok();
    debug_assert!(fits, "MAX_SERVICE_NAME_LEN too small");
    Ok(name)
}
