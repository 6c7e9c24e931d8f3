//! What a cycle reports: the controller that was active, why a safe controller took over, and
//! the counters of both.

use crate::qp::QpFailure;
use crate::setpoint::GuardViolation;

/// The controller that produced a set-point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Active {
    /// Cartesian controller a of the grid.
    Cartesian {
        /// Its index a.
        index: u32,
    },
    /// The hold controller.
    Hold,
    /// The retract controller.
    Retract,
    /// The yield controller: the reference gives way to the measured pose, relieving the load.
    Yield,
}

/// Why a safe controller took over. Every variant is a counted fault.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fallback {
    /// No belief has arrived yet.
    NoBelief,
    /// The latest belief is older than its limit.
    StaleBelief {
        /// Its age (ms).
        age_ms: u32,
    },
    /// The latest belief was refused (non-finite, wrong version, inconsistent).
    InvalidBelief,
    /// No controller choice has arrived yet.
    NoChoice,
    /// The latest choice is older than its limit.
    StaleChoice {
        /// Its age (ms).
        age_ms: u32,
    },
    /// The latest choice was refused.
    InvalidChoice,
    /// The chosen index names no controller of the current belief.
    ChoiceOutOfRange {
        /// The index.
        index: u32,
    },
    /// The QP failed.
    QpFailed(QpFailure),
    /// The controller's set-point failed the guard and was replaced.
    GuardRejected(GuardViolation),
    /// The tracking error's impedance torque exceeds the load limit.
    LoadLimit {
        /// The first joint over its limit.
        joint: u32,
    },
    /// The joint state was refused; the reference holds without it.
    InvalidState,
}

/// Number of [`Fallback`] kinds, for per-kind counters.
pub const FALLBACK_KINDS: usize = 11;

impl Fallback {
    /// A stable index per kind, for counters.
    pub fn kind(&self) -> usize {
        match self {
            Self::NoBelief => 0,
            Self::StaleBelief { .. } => 1,
            Self::InvalidBelief => 2,
            Self::NoChoice => 3,
            Self::StaleChoice { .. } => 4,
            Self::InvalidChoice => 5,
            Self::ChoiceOutOfRange { .. } => 6,
            Self::QpFailed(_) => 7,
            Self::GuardRejected(_) => 8,
            Self::LoadLimit { .. } => 9,
            Self::InvalidState => 10,
        }
    }

    /// Names of the kinds, in [`Fallback::kind`] order.
    pub const KIND_NAMES: [&'static str; FALLBACK_KINDS] = [
        "no_belief",
        "stale_belief",
        "invalid_belief",
        "no_choice",
        "stale_choice",
        "invalid_choice",
        "choice_out_of_range",
        "qp_failed",
        "guard_rejected",
        "load_limit",
        "invalid_state",
    ];
}

/// What the cycle counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Cycles run (states answered).
    pub cycles: u64,
    /// Cycles under a safe controller, per [`Fallback::kind`].
    pub fallbacks: [u64; FALLBACK_KINDS],
    /// States missing between consecutive sequence numbers.
    pub skipped_states: u64,
    /// Beliefs refused on arrival.
    pub refused_beliefs: u64,
    /// Choices refused on arrival.
    pub refused_choices: u64,
    /// Cycles whose set-point the guard replaced.
    pub guard_replacements: u64,
    /// Times even the hold set-point failed the guard and the emergency rest was sent.
    pub emergency_rests: u64,
}

impl Counters {
    /// Cycles under any safe controller.
    pub fn faulted_cycles(&self) -> u64 {
        self.fallbacks.iter().sum()
    }
}
