//! The safe controllers, analytic so that they work when the QP does not: joint by joint, inside
//! the same limit rows as every controller.

use model::JointVector;

use crate::qp::JointRows;
use crate::setpoint::Reference;

/// Hold: decelerate to rest as fast as the limits allow.
pub fn hold(reference: &Reference, dt_s: f64, rows: &[JointRows], dof: usize) -> JointVector {
    let mut qdd = JointVector::zeros();
    for i in 0..dof {
        qdd[i] = within(-reference.qd_rad_s[i] / dt_s, &rows[i]);
    }
    qdd
}

/// Yield: a critically damped move of the reference to the measured pose (ω = `omega`), so that
/// a contact pressing the arm beyond its load limit is relieved instead of held.
pub fn yield_to(
    reference: &Reference,
    q_measured: &JointVector,
    omega: f64,
    rows: &[JointRows],
) -> JointVector {
    let mut qdd = JointVector::zeros();
    for (i, row) in rows.iter().enumerate() {
        let (q, v) = (reference.q_rad[i], reference.qd_rad_s[i]);
        qdd[i] = within(omega * omega * (q_measured[i] - q) - 2.0 * omega * v, row);
    }
    qdd
}

/// Retract: a critically damped joint-space move to a safe pose, at a capped speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Retract {
    /// The safe pose.
    pub q_safe_rad: JointVector,
    /// ω of the move (rad/s).
    pub omega: f64,
    /// Speed cap per joint (rad/s).
    pub max_velocity_rad_s: f64,
}

impl Retract {
    /// This cycle's acceleration toward the safe pose.
    pub fn acceleration(
        &self,
        reference: &Reference,
        dt_s: f64,
        rows: &[JointRows],
        dof: usize,
    ) -> JointVector {
        let (omega, cap) = (self.omega, self.max_velocity_rad_s);
        let mut qdd = JointVector::zeros();
        for i in 0..dof {
            let (q, v) = (reference.q_rad[i], reference.qd_rad_s[i]);
            let pull = omega * omega * (self.q_safe_rad[i] - q) - 2.0 * omega * v;
            let capped = pull.clamp((-cap - v) / dt_s, ((cap - v) / dt_s).max((-cap - v) / dt_s));
            qdd[i] = within(capped, &rows[i]);
        }
        qdd
    }
}

/// `value` clamped into the rows; if the rows contradict each other (a corrupted reference),
/// into the acceleration bounds alone.
fn within(value: f64, rows: &JointRows) -> f64 {
    let (lower, upper) = rows.bounds();
    let (lower, upper) = if lower <= upper {
        (lower, upper)
    } else {
        rows.acceleration
    };
    let value = if value.is_finite() { value } else { 0.0 };
    value.clamp(lower, upper)
}
