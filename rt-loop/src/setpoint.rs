//! The set-point generator and the guard.
//!
//! The reference (q_d, q̇_d) is integrated from the controller's q̈_d, exactly for constant
//! acceleration over a cycle: q̇_d⁺ = q̇_d + q̈ dt, q_d⁺ = q_d + q̇_d dt + ½ q̈ dt². Controllers act
//! on this reference, never on the measured state (eq. (7)), so switching controllers changes
//! q̈_d only and q̇_d stays continuous.
//!
//! Every outgoing set-point passes [`check`]: finite, and within the position, velocity and
//! acceleration limits.

use model::{JointVector, RobotModel};

/// The reference trajectory point: what the next command carries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference {
    /// q_d (rad or m).
    pub q_rad: JointVector,
    /// q̇_d (rad/s or m/s).
    pub qd_rad_s: JointVector,
    /// q̈_d applied over the last cycle (rad/s² or m/s²).
    pub qdd_rad_s2: JointVector,
}

impl Reference {
    /// At rest at `q`.
    pub fn at_rest(q: &JointVector) -> Self {
        Self {
            q_rad: *q,
            qd_rad_s: JointVector::zeros(),
            qdd_rad_s2: JointVector::zeros(),
        }
    }

    /// The reference one cycle of `qdd` later.
    pub fn integrated(&self, qdd: &JointVector, dt_s: f64) -> Self {
        Self {
            q_rad: self.q_rad + self.qd_rad_s * dt_s + qdd * (0.5 * dt_s * dt_s),
            qd_rad_s: self.qd_rad_s + qdd * dt_s,
            qdd_rad_s2: *qdd,
        }
    }
}

/// What the guard found wrong with a set-point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GuardViolation {
    /// Joint index.
    pub joint: usize,
    /// Which check failed.
    pub what: Violation,
}

/// The checks of the guard.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Violation {
    /// NaN or infinite.
    NonFinite,
    /// Outside the position limits.
    Position,
    /// Faster than the velocity limit.
    Velocity,
    /// Beyond the acceleration limit.
    Acceleration,
}

/// Relative slack on the limits, for rounding.
const SLACK: f64 = 1e-9;

/// Checks `reference` against the robot's limits.
pub fn check(robot: &RobotModel, reference: &Reference) -> Result<(), GuardViolation> {
    for (joint, j) in robot.joints().iter().enumerate() {
        let (q, v, a) = (
            reference.q_rad[joint],
            reference.qd_rad_s[joint],
            reference.qdd_rad_s2[joint],
        );
        let l = &j.limits;
        let what = if !(q.is_finite() && v.is_finite() && a.is_finite()) {
            Some(Violation::NonFinite)
        } else if q < l.lower - SLACK || q > l.upper + SLACK {
            Some(Violation::Position)
        } else if v.abs() > l.velocity * (1.0 + SLACK) {
            Some(Violation::Velocity)
        } else if a.abs() > l.acceleration * (1.0 + SLACK) {
            Some(Violation::Acceleration)
        } else {
            None
        };
        if let Some(what) = what {
            return Err(GuardViolation { joint, what });
        }
    }
    Ok(())
}

/// The last resort when even the hold set-point fails the guard: rest at `q` clamped into the
/// position limits (or at the limits' midpoint if `q` is not finite). It may exceed the
/// acceleration bound, but it is finite and inside the position and velocity limits.
pub fn emergency_rest(robot: &RobotModel, q: &JointVector) -> Reference {
    let mut rest = JointVector::zeros();
    for (i, joint) in robot.joints().iter().enumerate() {
        let l = &joint.limits;
        rest[i] = if q[i].is_finite() {
            q[i].clamp(l.lower, l.upper)
        } else if l.lower.is_finite() && l.upper.is_finite() {
            0.5 * (l.lower + l.upper)
        } else {
            0.0
        };
    }
    Reference::at_rest(&rest)
}
