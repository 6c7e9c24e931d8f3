//! The joint limit rows, evaluated at the reference (q_d, q̇_d) as in eq. (7).
//!
//! Every row bounds one joint's acceleration:
//! * acceleration bounds ±a_max;
//! * velocity, first order: q̇_d + q̈ dt within ±v_max;
//! * position, critically damped: q̈ ≤ ω²(q_max − q_d) − 2ω q̇_d and the mirror for q_min, with
//!   q_min/q_max the URDF limits moved inwards by a margin;
//! * the next step's position: q_d + q̇_d dt + ½ q̈ dt² within the margin-shrunk limits.
//!
//! The position rows may ask for more deceleration than a_max allows; they are clipped at ∓a_max
//! so that the box is never empty (the guard catches what braking at a_max cannot avoid).

use model::{JointVector, RobotModel};

use crate::qp::JointRows;

/// Parameters of the limit rows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimitParams {
    /// Cycle time (s).
    pub dt_s: f64,
    /// ω of the critically damped position rows (rad/s).
    pub position_omega: f64,
    /// Distance kept from the URDF position limits (rad).
    pub margin_rad: f64,
}

/// The rows of every joint at the reference (q_d, q̇_d).
pub fn limit_rows(
    robot: &RobotModel,
    params: &LimitParams,
    q_d: &JointVector,
    qd_d: &JointVector,
    rows: &mut [JointRows],
) {
    let (dt, omega) = (params.dt_s, params.position_omega);
    for (i, joint) in robot.joints().iter().enumerate() {
        let l = &joint.limits;
        let (q, v, a) = (q_d[i], qd_d[i], l.acceleration);
        let (q_min, q_max) = (l.lower + params.margin_rad, l.upper - params.margin_rad);
        let damped = |bound: f64| omega * omega * (bound - q) - 2.0 * omega * v;
        let step = |bound: f64| 2.0 * (bound - q - v * dt) / (dt * dt);
        rows[i] = JointRows {
            acceleration: (-a, a),
            velocity: ((-l.velocity - v) / dt, (l.velocity - v) / dt),
            position: (damped(q_min).min(a), damped(q_max).max(-a)),
            step: (step(q_min).min(a), step(q_max).max(-a)),
        };
    }
}
